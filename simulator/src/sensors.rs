//! What the autopilot and the telemetry see: the true state through a navigation-filter
//! model with noise and lag.
//!
//! A real helicopter flies on an EKF fusing GPS, IMU and baro; its errors are slow and
//! correlated, not white. We model each estimated quantity as truth plus first-order
//! Gauss-Markov error (standard deviation sigma, correlation time tau), and the whole
//! estimate as delayed by a fixed lag. Defaults are those of an RTK-grade GPS/INS on a small
//! helicopter (2 cm, 1 cm/s, 0.05 deg) with a 20 ms lag; the gyro rates get white noise of
//! 0.002 rad/s. With a plain GPS (5 cm, 2 cm/s, 0.1-0.2 deg) the velocity loops still
//! settle, but the true velocity wanders by up to about 0.1 m/s around the command. All
//! seeded.

use crate::model::{Aux, State};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Sensor and estimator error model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorConfig {
    pub pos_sigma_m: f64,
    pub pos_tau_s: f64,
    pub vel_sigma_m_s: f64,
    pub vel_tau_s: f64,
    pub att_sigma_rad: f64,
    pub att_tau_s: f64,
    /// White noise on the body rates.
    pub rate_sigma_rad_s: f64,
    /// Estimator lag, in simulation steps of 0.01 s.
    pub lag_steps: usize,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            pos_sigma_m: 0.02,
            pos_tau_s: 2.0,
            vel_sigma_m_s: 0.01,
            vel_tau_s: 1.0,
            att_sigma_rad: 0.05_f64.to_radians(),
            att_tau_s: 2.0,
            rate_sigma_rad_s: 0.002,
            lag_steps: 2,
        }
    }
}

impl SensorConfig {
    /// Perfect, immediate sensing (for the physics checks).
    pub fn perfect() -> Self {
        Self {
            pos_sigma_m: 0.0,
            pos_tau_s: 1.0,
            vel_sigma_m_s: 0.0,
            vel_tau_s: 1.0,
            att_sigma_rad: 0.0,
            att_tau_s: 1.0,
            rate_sigma_rad_s: 0.0,
            lag_steps: 0,
        }
    }
}

/// The navigation solution.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    pub pos_ned_m: Vector3<f64>,
    pub vel_ned_m_s: Vector3<f64>,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    /// Heading, clockwise from north, in (-pi, pi].
    pub yaw_rad: f64,
    /// Body rates p, q, r.
    pub rates_rad_s: Vector3<f64>,
    /// Engine torque, N m, from the governor's throttle and the rotor-speed sensor
    /// (Q_e = P_max throttle / Omega, HB 15.28); 0 before the first physics step.
    pub engine_torque_nm: f64,
}

impl Estimate {
    /// The exact estimate of a state.
    pub fn of(s: &State) -> Self {
        let (roll, pitch, yaw) = s.euler();
        Self {
            pos_ned_m: s.pos(),
            vel_ned_m_s: s.vel_ned(),
            roll_rad: roll,
            pitch_rad: pitch,
            yaw_rad: yaw,
            rates_rad_s: s.rates(),
            engine_torque_nm: 0.0,
        }
    }

    /// Euler heading rate (q sin phi + r cos phi)/cos theta.
    pub fn heading_rate(&self) -> f64 {
        let w = self.rates_rad_s;
        (w[1] * self.roll_rad.sin() + w[2] * self.roll_rad.cos()) / self.pitch_rad.cos()
    }

    /// Velocity in the heading frame: (forward along the heading, right), m/s.
    pub fn vel_heading(&self) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        let (vn, ve) = (self.vel_ned_m_s[0], self.vel_ned_m_s[1]);
        (c * vn + s * ve, -s * vn + c * ve)
    }

    /// Altitude above the NED origin, m (up positive).
    pub fn altitude_m(&self) -> f64 {
        -self.pos_ned_m[2]
    }
}

const MAX_LAG: usize = 16;

/// Sensor model state: Gauss-Markov errors, the lag line and the random stream.
#[derive(Clone, Debug)]
pub struct Sensors {
    cfg: SensorConfig,
    rng: Pcg64Mcg,
    err_pos: Vector3<f64>,
    err_vel: Vector3<f64>,
    err_att: Vector3<f64>,
    lag: [Estimate; MAX_LAG],
    head: usize,
    filled: usize,
}

impl Sensors {
    pub fn new(cfg: SensorConfig, seed: u64) -> Self {
        Self {
            cfg: SensorConfig {
                lag_steps: cfg.lag_steps.min(MAX_LAG - 1),
                ..cfg
            },
            rng: Pcg64Mcg::seed_from_u64(seed ^ 0x7365_6e73),
            err_pos: Vector3::zeros(),
            err_vel: Vector3::zeros(),
            err_att: Vector3::zeros(),
            lag: [Estimate::default(); MAX_LAG],
            head: 0,
            filled: 0,
        }
    }

    fn gm(rng: &mut Pcg64Mcg, e: &mut Vector3<f64>, sigma: f64, tau: f64, dt: f64) {
        if sigma <= 0.0 {
            *e = Vector3::zeros();
            return;
        }
        let a = (-dt / tau).exp();
        for x in e.iter_mut() {
            let n: f64 = StandardNormal.sample(rng);
            *x = a * *x + sigma * (1.0 - a * a).sqrt() * n;
        }
    }

    /// Sample the true state after a step of `dt` (and the engine torque of that step,
    /// `aux`); returns the (lagged, noisy) estimate.
    pub fn measure(&mut self, s: &State, aux: &Aux, dt: f64) -> Estimate {
        let c = self.cfg;
        Self::gm(
            &mut self.rng,
            &mut self.err_pos,
            c.pos_sigma_m,
            c.pos_tau_s,
            dt,
        );
        Self::gm(
            &mut self.rng,
            &mut self.err_vel,
            c.vel_sigma_m_s,
            c.vel_tau_s,
            dt,
        );
        Self::gm(
            &mut self.rng,
            &mut self.err_att,
            c.att_sigma_rad,
            c.att_tau_s,
            dt,
        );
        let mut e = Estimate::of(s);
        e.engine_torque_nm = aux.q_engine_nm;
        e.pos_ned_m += self.err_pos;
        e.vel_ned_m_s += self.err_vel;
        e.roll_rad += self.err_att[0];
        e.pitch_rad += self.err_att[1];
        e.yaw_rad = automaton::frame::wrap_pi(e.yaw_rad + self.err_att[2]);
        if c.rate_sigma_rad_s > 0.0 {
            for w in e.rates_rad_s.iter_mut() {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                *w += c.rate_sigma_rad_s * n;
            }
        }
        self.lag[self.head] = e;
        self.head = (self.head + 1) % MAX_LAG;
        self.filled = (self.filled + 1).min(MAX_LAG);
        let back = c.lag_steps.min(self.filled - 1);
        self.lag[(self.head + MAX_LAG - 1 - back) % MAX_LAG]
    }

    /// Forget the lag line (after a reset of the state).
    pub fn reset(&mut self) {
        self.filled = 0;
    }
}
