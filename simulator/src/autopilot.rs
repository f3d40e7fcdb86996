//! The velocity control system of the paper: inputs u_cmd (body-heading forward), v_cmd
//! (right), h_cmd (altitude) and r_cmd (turn rate), at 100 Hz.
//!
//! Structure: cascaded SISO loops as in xcell-model.md section 2.2 (velocities resolved in
//! the heading frame, PI velocity loops commanding roll and pitch, proportional attitude
//! loops without rate feedback, a climb-rate PI under an altitude P loop, a yaw-rate PI on
//! the Euler heading rate), made fast by feed-forward rather than by feedback gain
//! (issue 10: the section 2.2 loop took 4.2 s from hover to 3 m/s and 2.5 s into the
//! 1.2 rad/s turn):
//! - command shaping ([`Shaper`]): u, v and r follow their commands through jerk-limited
//!   references (ArduPilot's `shape_vel_accel` idea): 4 m/s^2 and 10 m/s^3 for the
//!   velocities (a 22 deg tilt at most, inside the 0.5 rad pitch limit; 10 m/s^3 keeps
//!   the reference's pitch rate near 1 rad/s, where 20 m/s^3 overshot the pitch to 40 deg), 12 1/s for the turn rate with its acceleration limited to g p_max / |u|
//!   (p_max = 1 rad/s: the roll rate a coordinated turn entry may ask);
//! - trim feed-forward at the *reference* (u, v, r) from a table of trims of the model
//!   ([`TrimTable`]), plus the tilt that gives the reference's acceleration
//!   (pitch -atan(du/dt / g), roll atan(dv/dt / g));
//! - attitude-rate feed-forward: the flapping rotor answers cyclic with a body rate of about
//!   B_delta / tau_e = 4.2 / 0.12 = 35 rad/s per rad (HB 15.17-15.18 at steady flapping), so
//!   the reference attitude's rate is fed forward as cyclic with [`Gains::k_att_ff`]
//!   = 0.028 rad per rad/s (1/35); the yaw loop gets the turn-rate reference's acceleration
//!   through [`Gains::k_yaw_ff`], and the collective's departure from its trim value through
//!   [`Gains::k_col2yaw`] (ArduPilot's H_COL2YAW: the main-rotor torque follows the
//!   collective, and the 4 m/s^2 accelerations ask for more of it than the trim);
//! - engine-torque feed-forward ([`Gains::k_qe2yaw`], stop 22): the airframe feels the
//!   engine's reaction Q_e (HB 15.1), not the rotor's torque, and the governor (HB 15.31)
//!   lags behind a collective change by about a second (after the pitch-back that ends an
//!   acceleration to 10 m/s, Q_e stayed 1.7 N m above the rotor's torque for 0.5 s and the
//!   yaw integrator unwound it over 1.5 s, a 4 deg heading error, 0.45 m/s of side
//!   velocity at 10 m/s). The tail gets (Q_e - Q_e,trim) / (dN_tr/d delta_r), Q_e from the
//!   governor's throttle and the rotor-speed sensor ([`Estimate::engine_torque_nm`]), the
//!   derivative from the model at each trim; the side force of that extra tail thrust is
//!   balanced by roll ([`Gains::k_tail2roll`], Y_tr = -N_tr / l_tr, HB 15.42);
//! - the feedback loops close on the reference, not the raw command, so a step does not
//!   wind the integrators up; the velocity error and its integral are formed in NED and
//!   rotated into the heading frame (in the heading frame the integral of an error that
//!   rotates with the turn acts as a cross-coupling); the velocity integrators run only
//!   below [`INTEGRATE_BELOW_M_S`] of error; the heading waits [`Gains::yaw_lag_s`] for the
//!   bank (the flight path bends only as the bank builds up).
//!
//! Margins, checked with the servo dynamics (HB 15.5) and the default sensors (20 ms lag,
//! Gauss-Markov errors) in the loop, over short characterization campaigns
//! (`cargo run --release -p simulator --example tune`, and the test
//! `loops_keep_settling_with_doubled_gains_and_extra_lag` in `simulator/tests/physics.rs`):
//! every primitive of the catalogue still settles with each loop's feedback gains doubled
//! (attitude, velocity, yaw, climb: gain margin above 6 dB) and with 40 ms of extra sensor
//! lag (60 ms in all). The limits, found the same way: at 2.25x the attitude gains or 2.5x
//! the yaw gains, or with 60 ms of extra lag, some runs no longer settle within 25 s (the
//! same with the envelope catalogue). Responses (100-run campaigns, means;
//! `cost-tables/library/xcell-vs-paper.md`, `xcell-envelope.md`): hover to 3 m/s 1.38 s and
//! 2.4 m (before the engine-torque feed-forward 2.3 s, 5.2 m; the paper 3.2 s, 3.8 m), stop
//! from 3 m/s 1.34 s, hover to 10 m/s 4.2 s and 27.8 m (5.2 s, 37.6 m), 7 to 10 m/s 2.2 s
//! (3.7 s), stop from 10 m/s 3.3 s and 14.4 m (4.8 s); entry into the 1.2 rad/s turn at
//! 3 m/s 1.14 s left / 1.23 s right, exits 0.89 / 0.93 s. What limits the turn entries:
//! the turn rate reaches its band in about 0.5-0.7 s (bank 21 deg at 1 rad/s of roll
//! rate), and the settle rule's centred 1-s average (`automaton::steady`) needs another
//! 0.4-0.5 s to forget the ramp.
//!
//! The loops read the [`Estimate`] (noisy, lagged), never the true state.

use crate::model::Model;
use crate::params::{Controls, Params, G_M_S2};
use crate::sensors::Estimate;
use crate::trim::{trim_from, Trim, TrimSpec};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The velocity integrators run only when the velocity error is below this (conditional
/// integration): with the trim feed-forward they only trim out small model errors, and
/// integrating through a 1-3 m/s step made a 25 % overshoot.
pub const INTEGRATE_BELOW_M_S: f64 = 0.3;

/// Gains of the velocity control system (units in the names).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Attitude P, cyclic rad per rad of pitch / roll error.
    pub k_theta: f64,
    pub k_phi: f64,
    /// Attitude-rate feed-forward, cyclic rad per rad/s of the reference's attitude rate.
    pub k_att_ff: f64,
    /// Forward/lateral velocity P, rad/(m/s), and I, rad/m.
    pub k_u: f64,
    pub k_ui: f64,
    /// Velocity reference: approach gain 1/s, acceleration m/s^2 and jerk m/s^3 limits.
    pub ref_k_1_s: f64,
    pub ref_accel_m_s2: f64,
    pub ref_jerk_m_s3: f64,
    /// Turn-rate reference: approach gain 1/s, rad/s^2 and rad/s^3 limits.
    pub ref_yaw_k_1_s: f64,
    pub ref_yaw_accel_rad_s2: f64,
    pub ref_yaw_jerk_rad_s3: f64,
    /// Roll rate the turn-rate reference may ask of a coordinated turn, rad/s: at forward
    /// speed u the bank of a turn at r is about atan(u r / g), so the turn-rate
    /// acceleration is also limited to g p / |u|.
    pub ref_roll_rate_rad_s: f64,
    /// First-order lag of the turn-rate reference seen by the yaw loop, s: the bank (and
    /// with it the flight path) follows its reference through the attitude loop's lag, so
    /// the heading waits as long.
    pub yaw_lag_s: f64,
    /// Yaw-acceleration feed-forward, tail rad per rad/s^2 of the turn-rate reference.
    pub k_yaw_ff: f64,
    /// Collective-to-yaw feed-forward, tail rad per rad of collective away from the trim
    /// feed-forward (ArduPilot's H_COL2YAW): the main-rotor torque follows the collective.
    #[serde(default)]
    pub k_col2yaw: f64,
    /// Engine-torque feed-forward, as a fraction of the tail pitch that balances the
    /// engine torque's departure from the trim's (the airframe feels the engine's
    /// reaction, HB 15.1, which the governor lags behind the rotor's torque).
    #[serde(default)]
    pub k_qe2yaw: f64,
    /// Roll feed-forward of the tail feed-forward's side force, as a fraction of the roll
    /// that balances it (the tail rotor's thrust is a side force, HB 15.42).
    #[serde(default)]
    pub k_tail2roll: f64,
    /// Altitude to climb-rate, 1/s, and the climb-rate limit, m/s.
    pub k_h: f64,
    pub climb_limit_m_s: f64,
    /// Climb-rate P, rad/(m/s), and I, rad/m.
    pub k_w: f64,
    pub k_wi: f64,
    /// Yaw-rate P, rad/(rad/s), and I, rad/rad.
    pub k_r: f64,
    pub k_ri: f64,
    /// Attitude command limits, rad.
    pub max_pitch_rad: f64,
    pub max_roll_rad: f64,
}

impl Default for Gains {
    /// Tuned on the nominal model with the servo dynamics and the default sensors (20 ms
    /// lag) in the loop; see the module doc for the margins checked.
    fn default() -> Self {
        Self {
            k_theta: 0.08,
            k_phi: 0.08,
            k_att_ff: 0.028,
            k_u: 0.15,
            k_ui: 0.05,
            ref_k_1_s: 2.5,
            ref_accel_m_s2: 4.0,
            ref_jerk_m_s3: 10.0,
            ref_yaw_k_1_s: 12.0,
            ref_yaw_accel_rad_s2: 3.0,
            ref_yaw_jerk_rad_s3: 40.0,
            ref_roll_rate_rad_s: 1.0,
            yaw_lag_s: 0.02,
            k_yaw_ff: 0.008,
            k_col2yaw: 1.0,
            k_qe2yaw: 1.0,
            k_tail2roll: 1.0,
            k_h: 1.0,
            climb_limit_m_s: 2.0,
            k_w: 0.05,
            k_wi: 0.05,
            k_r: 0.1,
            k_ri: 0.7,
            max_pitch_rad: 0.5,
            max_roll_rad: 0.6,
        }
    }
}

/// The feedback loops, for margin checks ([`Gains::scaled`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loop {
    Attitude,
    Velocity,
    Yaw,
    Climb,
}

impl Gains {
    /// These gains with one loop's feedback gains (P and I, not the feed-forwards)
    /// multiplied by `factor`: a loop that still settles at 2x has a gain margin above 6 dB.
    pub fn scaled(mut self, which: Loop, factor: f64) -> Gains {
        match which {
            Loop::Attitude => {
                self.k_theta *= factor;
                self.k_phi *= factor;
            }
            Loop::Velocity => {
                self.k_u *= factor;
                self.k_ui *= factor;
            }
            Loop::Yaw => {
                self.k_r *= factor;
                self.k_ri *= factor;
            }
            Loop::Climb => {
                self.k_w *= factor;
                self.k_wi *= factor;
            }
        }
        self
    }
}

/// The four set-points of the velocity control system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityCommand {
    /// Forward speed along the heading, m/s.
    pub u_m_s: f64,
    /// Speed to the right of the heading, m/s.
    pub v_m_s: f64,
    /// Altitude above the NED origin (up), m.
    pub h_m: f64,
    /// Turn rate (Euler heading rate), rad/s, positive clockwise seen from above.
    pub r_rad_s: f64,
}

/// Trim feed-forward values at one (u, v, r).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrimFeedForward {
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub controls: Controls,
    /// The trim's engine torque, N m (P_max throttle / Omega, HB 15.28).
    pub engine_torque_nm: f64,
    /// Yaw moment of the tail rotor per radian of tail pitch at the trim, N m/rad.
    pub tail_moment_nm_rad: f64,
}

/// Trims of the nominal model on a (u, v, r) grid, interpolated trilinearly and clamped to
/// the grid. Where a trim does not exist inside the actuator limits (very fast turns at
/// speed) the node keeps the trim of its neighbour toward r = 0.
#[derive(Clone, Debug)]
pub struct TrimTable {
    u0: f64,
    du: f64,
    nu: usize,
    v0: f64,
    dv: f64,
    nv: usize,
    r0: f64,
    dr: f64,
    nr: usize,
    nodes: Vec<TrimFeedForward>,
}

impl TrimTable {
    /// u from -4 to 10 m/s, v from -3 to 3 m/s (1 m/s steps), r from -1.5 to 1.5 rad/s
    /// (0.25 rad/s steps): 1365 trims, about a second to build.
    pub fn build(model: &Model) -> Self {
        let (u0, du, nu) = (-4.0, 1.0, 15);
        let (v0, dv, nv) = (-3.0, 1.0, 7);
        let (r0, dr, nr) = (-1.5, 0.25, 13);
        let mut trims: Vec<Option<Trim>> = vec![None; nu * nv * nr];
        let idx = |i: usize, j: usize, k: usize| (i * nv + j) * nr + k;
        let outward = |n: usize, zero: usize| -> Vec<usize> {
            let mut o = vec![zero];
            for d in 1..n {
                if zero + d < n {
                    o.push(zero + d);
                }
                if d <= zero {
                    o.push(zero - d);
                }
            }
            o
        };
        let (iu0, jv0, kr0) = (4usize, 3usize, 6usize);
        let spec = |i: usize, j: usize, k: usize| TrimSpec {
            u_m_s: u0 + du * i as f64,
            v_m_s: v0 + dv * j as f64,
            r_rad_s: r0 + dr * k as f64,
        };
        // Continuation: along u at v = 0, r = 0; then along v; then along r.
        for &i in &outward(nu, iu0) {
            for &j in &outward(nv, jv0) {
                for &k in &outward(nr, kr0) {
                    let near = if k != kr0 {
                        let kk = if k > kr0 { k - 1 } else { k + 1 };
                        trims[idx(i, j, kk)]
                    } else if j != jv0 {
                        let jj = if j > jv0 { j - 1 } else { j + 1 };
                        trims[idx(i, jj, k)]
                    } else if i != iu0 {
                        let ii = if i > iu0 { i - 1 } else { i + 1 };
                        trims[idx(ii, j, k)]
                    } else {
                        None
                    };
                    let t = trim_from(model, spec(i, j, k), near.as_ref()).ok().or(near);
                    trims[idx(i, j, k)] = t;
                }
            }
        }
        let nodes = trims
            .iter()
            .map(|t| {
                let t = t.expect("the hover-row trims exist for the X-Cell parameters");
                TrimFeedForward {
                    roll_rad: t.roll_rad,
                    pitch_rad: t.pitch_rad,
                    controls: t.controls,
                    engine_torque_nm: model.params.p_eng_max_w * t.throttle / t.state.omega(),
                    tail_moment_nm_rad: tail_moment_nm_rad(model, &t),
                }
            })
            .collect();
        Self {
            u0,
            du,
            nu,
            v0,
            dv,
            nv,
            r0,
            dr,
            nr,
            nodes,
        }
    }

    /// The table for the nominal X-Cell 60 parameters, built once per process.
    pub fn nominal() -> &'static TrimTable {
        static TABLE: OnceLock<TrimTable> = OnceLock::new();
        TABLE.get_or_init(|| TrimTable::build(&Model::new(Params::XCELL_60)))
    }

    /// Interpolated feed-forward at (u, v, r), clamped to the grid.
    pub fn at(&self, u: f64, v: f64, r: f64) -> TrimFeedForward {
        let loc = |x: f64, x0: f64, dx: f64, n: usize| {
            let f = ((x - x0) / dx).clamp(0.0, (n - 1) as f64 - 1e-9);
            let i = f as usize;
            (i, f - i as f64)
        };
        let (i, fu) = loc(u, self.u0, self.du, self.nu);
        let (j, fv) = loc(v, self.v0, self.dv, self.nv);
        let (k, fr) = loc(r, self.r0, self.dr, self.nr);
        let mut out = TrimFeedForward::default();
        for (di, wu) in [(0, 1.0 - fu), (1, fu)] {
            for (dj, wv) in [(0, 1.0 - fv), (1, fv)] {
                for (dk, wr) in [(0, 1.0 - fr), (1, fr)] {
                    let w = wu * wv * wr;
                    if w == 0.0 {
                        continue;
                    }
                    let n = &self.nodes[((i + di) * self.nv + j + dj) * self.nr + k + dk];
                    out.roll_rad += w * n.roll_rad;
                    out.pitch_rad += w * n.pitch_rad;
                    out.controls.lat_rad += w * n.controls.lat_rad;
                    out.controls.lon_rad += w * n.controls.lon_rad;
                    out.controls.col_rad += w * n.controls.col_rad;
                    out.controls.tail_rad += w * n.controls.tail_rad;
                    out.engine_torque_nm += w * n.engine_torque_nm;
                    out.tail_moment_nm_rad += w * n.tail_moment_nm_rad;
                }
            }
        }
        out
    }
}

/// Yaw moment of the tail rotor per radian of tail pitch at a trim, N m/rad: I_zz times
/// the central difference of the yaw acceleration (HB 15.1) in the tail servo's output.
fn tail_moment_nm_rad(model: &Model, t: &Trim) -> f64 {
    use crate::model::{ix, Inputs};
    let h = 1e-4;
    let inputs = Inputs::hover(t.controls);
    let r_dot = |d: f64| {
        let mut s = t.state;
        s.0[ix::SERVO_TAIL] += d;
        let (ds, _) = model.derivative(&s, &inputs, nalgebra::Vector3::zeros(), 0.035);
        ds.0[ix::RATE + 2]
    };
    model.params.izz_kg_m2 * (r_dot(h) - r_dot(-h)) / (2.0 * h)
}

/// A jerk-limited reference for one axis (ArduPilot's `shape_vel_accel` in spirit): the
/// acceleration heads for `k (command - x)`, clamped to +/- `accel_max`, at no more than
/// `jerk_max`; x integrates it. With `jerk_max >= k accel_max` the approach does not
/// overshoot. The reference, not the raw step, is what the loops track and feed forward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shaper {
    pub x: f64,
    pub rate: f64,
}

impl Shaper {
    pub fn step(&mut self, command: f64, k: f64, accel_max: f64, jerk_max: f64, dt: f64) {
        let target = (k * (command - self.x)).clamp(-accel_max, accel_max);
        self.rate += (target - self.rate).clamp(-jerk_max * dt, jerk_max * dt);
        self.x += self.rate * dt;
    }
}

/// The shaped commands: forward and lateral speed (heading frame) and turn rate, and the
/// attitude feed-forward of the previous update (to differentiate it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Reference {
    u: Shaper,
    v: Shaper,
    r: Shaper,
    pitch_ff_rad: f64,
    roll_ff_rad: f64,
    /// The turn rate for the yaw loop: `r` through [`Gains::yaw_lag_s`].
    r_yaw: f64,
    /// The previous update's tail feed-forward beyond the trim's (collective and engine
    /// torque), rad: its side force is balanced by roll.
    tail_ff_rad: f64,
}

/// Integrator states, the command references and the trim table reference.
#[derive(Clone, Debug)]
pub struct VelocityController {
    pub gains: Gains,
    limits: Controls,
    table: &'static TrimTable,
    int_u: f64,
    int_v: f64,
    int_w: f64,
    int_r: f64,
    /// None until the first update, which starts it at the measured state.
    reference: Option<Reference>,
}

impl VelocityController {
    pub fn new(gains: Gains) -> Self {
        let p = Params::XCELL_60;
        Self {
            gains,
            limits: Controls {
                lat_rad: p.lim_lat_rad,
                lon_rad: p.lim_lon_rad,
                col_rad: p.lim_col_rad,
                tail_rad: p.lim_tail_rad,
            },
            table: TrimTable::nominal(),
            int_u: 0.0,
            int_v: 0.0,
            int_w: 0.0,
            int_r: 0.0,
            reference: None,
        }
    }

    /// Zero the integrators and the references (on the ground, before a take-off).
    pub fn reset(&mut self) {
        self.int_u = 0.0;
        self.int_v = 0.0;
        self.int_w = 0.0;
        self.int_r = 0.0;
        self.reference = None;
    }

    /// Rotate the NED velocity integrators by `angle_rad` about the vertical, for a vehicle
    /// whose state is rotated the same way (the heading symmetry). The references are in
    /// the heading frame and need no rotation.
    pub fn rotate_integrators(&mut self, angle_rad: f64) {
        let (s, c) = angle_rad.sin_cos();
        let (n, e) = (self.int_u, self.int_v);
        self.int_u = c * n - s * e;
        self.int_v = s * n + c * e;
    }

    /// One control update of `dt` seconds (see the module doc).
    pub fn update(&mut self, est: &Estimate, cmd: &VelocityCommand, dt: f64) -> Controls {
        let g = self.gains;
        let psi_dot = est.heading_rate();
        let (u_now, v_now) = est.vel_heading();

        // 1. Shape the commands (jerk-limited references), then the trim at the reference
        //    plus the tilt that gives the reference's acceleration.
        let first = self.reference.is_none();
        let rf = self.reference.get_or_insert_with(|| Reference {
            u: Shaper {
                x: u_now,
                rate: 0.0,
            },
            v: Shaper {
                x: v_now,
                rate: 0.0,
            },
            r: Shaper {
                x: psi_dot,
                rate: 0.0,
            },
            r_yaw: psi_dot,
            ..Reference::default()
        });
        rf.u.step(
            cmd.u_m_s,
            g.ref_k_1_s,
            g.ref_accel_m_s2,
            g.ref_jerk_m_s3,
            dt,
        );
        rf.v.step(
            cmd.v_m_s,
            g.ref_k_1_s,
            g.ref_accel_m_s2,
            g.ref_jerk_m_s3,
            dt,
        );
        let yaw_accel = g
            .ref_yaw_accel_rad_s2
            .min(G_M_S2 * g.ref_roll_rate_rad_s / rf.u.x.abs().max(1e-3));
        rf.r.step(
            cmd.r_rad_s,
            g.ref_yaw_k_1_s,
            yaw_accel,
            g.ref_yaw_jerk_rad_s3,
            dt,
        );
        let ff = self.table.at(rf.u.x, rf.v.x, rf.r.x);
        let pitch_ff = ff.pitch_rad - (rf.u.rate / G_M_S2).atan();
        let side_n = rf.tail_ff_rad * ff.tail_moment_nm_rad / Params::XCELL_60.l_tr_m;
        let roll_ff = ff.roll_rad
            + (rf.v.rate / G_M_S2).atan()
            + g.k_tail2roll * side_n / (Params::XCELL_60.mass_kg * G_M_S2);
        let (pitch_rate_ff, roll_rate_ff) = if first {
            (0.0, 0.0)
        } else {
            (
                (pitch_ff - rf.pitch_ff_rad) / dt,
                (roll_ff - rf.roll_ff_rad) / dt,
            )
        };
        rf.pitch_ff_rad = pitch_ff;
        rf.roll_ff_rad = roll_ff;
        let r_yaw_prev = rf.r_yaw;
        rf.r_yaw += (rf.r.x - rf.r_yaw) * (dt / g.yaw_lag_s.max(dt)).min(1.0);
        let r_accel_ff = (rf.r_yaw - r_yaw_prev) / dt;
        let (u_ref, v_ref, r_ref) = (rf.u.x, rf.v.x, rf.r_yaw);

        // 2. Velocity error against the reference, and its integral, in NED (see the module
        //    doc), expressed in the heading frame for the attitude commands.
        let (sy, cy) = est.yaw_rad.sin_cos();
        let ref_n = cy * u_ref - sy * v_ref;
        let ref_e = sy * u_ref + cy * v_ref;
        let e_n = ref_n - est.vel_ned_m_s[0];
        let e_e = ref_e - est.vel_ned_m_s[1];
        let to_heading = |n: f64, e: f64| (cy * n + sy * e, -sy * n + cy * e);
        let (e_u, e_v) = to_heading(e_n, e_e);
        let (i_u, i_v) = to_heading(self.int_u, self.int_v);

        // Velocity loops -> attitude commands (nose down accelerates; roll right goes right).
        let theta_c_raw = pitch_ff - g.k_u * e_u - g.k_ui * i_u;
        let phi_c_raw = roll_ff + g.k_u * e_v + g.k_ui * i_v;
        let theta_c = theta_c_raw.clamp(-g.max_pitch_rad, g.max_pitch_rad);
        let phi_c = phi_c_raw.clamp(-g.max_roll_rad, g.max_roll_rad);
        // Anti-windup: integrate only while the attitude commands are not saturated.
        if theta_c == theta_c_raw && phi_c == phi_c_raw && e_n.hypot(e_e) < INTEGRATE_BELOW_M_S {
            self.int_u += e_n * dt;
            self.int_v += e_e * dt;
        }

        // 3. Attitude loops, with the reference's attitude rate fed forward (the flapping
        //    rotor answers cyclic with a body rate of about B / tau_e per radian).
        let lon_raw = ff.controls.lon_rad
            + g.k_theta * (theta_c - est.pitch_rad)
            + g.k_att_ff * pitch_rate_ff;
        let lat_raw =
            ff.controls.lat_rad + g.k_phi * (phi_c - est.roll_rad) + g.k_att_ff * roll_rate_ff;

        // Altitude -> climb rate -> collective (more collective climbs).
        let climb_c =
            (g.k_h * (cmd.h_m - est.altitude_m())).clamp(-g.climb_limit_m_s, g.climb_limit_m_s);
        let e_w = est.vel_ned_m_s[2] - (-climb_c);
        let col_raw = ff.controls.col_rad + g.k_w * e_w + g.k_wi * self.int_w;
        let col = col_raw.clamp(-self.limits.col_rad, self.limits.col_rad);
        if col == col_raw {
            self.int_w += e_w * dt;
        }

        // Yaw rate -> tail pitch, on the shaped turn rate: it rises with the bank (both
        // come from the same reference), so the heading turns with the flight path.
        let e_r = r_ref - psi_dot;
        let engine_torque_ff = if est.engine_torque_nm > 0.0 && ff.tail_moment_nm_rad.abs() > 1e-6 {
            (est.engine_torque_nm - ff.engine_torque_nm) / ff.tail_moment_nm_rad
        } else {
            0.0
        };
        let tail_ff = g.k_col2yaw * (col - ff.controls.col_rad) + g.k_qe2yaw * engine_torque_ff;
        rf.tail_ff_rad = tail_ff;
        let tail_raw = ff.controls.tail_rad
            + g.k_r * e_r
            + g.k_ri * self.int_r
            + g.k_yaw_ff * r_accel_ff
            + tail_ff;
        let tail = tail_raw.clamp(-self.limits.tail_rad, self.limits.tail_rad);
        if tail == tail_raw {
            self.int_r += e_r * dt;
        }

        Controls {
            lat_rad: lat_raw.clamp(-self.limits.lat_rad, self.limits.lat_rad),
            lon_rad: lon_raw.clamp(-self.limits.lon_rad, self.limits.lon_rad),
            col_rad: col,
            tail_rad: tail,
        }
    }
}
