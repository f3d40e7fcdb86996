//! The X-Cell 60 equations of motion (HB section 15.3) and the fixed-step RK4 integrator.
//!
//! Frames, stated once for the crate: inertial NED (x north, y east, z down, flat earth),
//! body FRD (x forward, y right, z down) at the c.g.; the attitude quaternion rotates body
//! vectors into NED. Heading is measured clockwise from north.
//!
//! Step size: HB integrates with RK4 at dt = 0.01 s. The fastest modes of the model are the
//! servo poles (swashplate 36 rad/s with its 33 rad/s lag pole, tail 44 rad/s at zeta 0.6) and
//! the rotor-body modes near -4.2 +/- 19.7j; with dt = 0.01 s the largest |lambda dt| is 0.44,
//! far inside RK4's stability region (2.78 on the real axis, 2.83 on the imaginary axis), and
//! the inflow is quasi-steady (solved inside every stage), so nothing faster is integrated.

use crate::airframe;
use crate::params::{Controls, Params, G_M_S2};
use crate::rotor::{self, TailDerivatives};
use crate::servo;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// HB integrates at 0.01 s (see the module doc for why it is enough).
pub const DT_S: f64 = 0.01;

/// Number of state variables: 17 core states + 11 servo states.
pub const NX: usize = 28;

/// Indices into [`State`].
pub mod ix {
    pub const POS: usize = 0; // 0..3 north, east, down (m)
    pub const QUAT: usize = 3; // 3..7 w, x, y, z
    pub const VEL: usize = 7; // 7..10 u, v, w body (m/s)
    pub const RATE: usize = 10; // 10..13 p, q, r body (rad/s)
    pub const A1: usize = 13; // longitudinal flap, + tilted back (rad)
    pub const B1: usize = 14; // lateral flap, + tilted right (rad)
    pub const OMEGA: usize = 15; // main-rotor speed relative to the airframe (rad/s)
    pub const GOV_I: usize = 16; // governor integral (rad)
    pub const SERVO_LAT: usize = 17; // 17..20
    pub const SERVO_LON: usize = 20; // 20..23
    pub const SERVO_COL: usize = 23; // 23..26
    pub const SERVO_TAIL: usize = 26; // 26..28
}

/// The full state vector. Plain array so the integrator and the Jacobian can treat it
/// uniformly; accessors name the parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State(pub [f64; NX]);

impl State {
    /// Level at rest on a given heading, rotor stopped, servos centred.
    pub fn at_rest(pos_ned_m: [f64; 3], heading_rad: f64) -> Self {
        let mut s = State([0.0; NX]);
        s.set_pos(pos_ned_m);
        s.set_attitude(0.0, 0.0, heading_rad);
        s
    }

    pub fn pos(&self) -> Vector3<f64> {
        Vector3::new(self.0[0], self.0[1], self.0[2])
    }
    pub fn set_pos(&mut self, p: [f64; 3]) {
        self.0[ix::POS..ix::POS + 3].copy_from_slice(&p);
    }
    pub fn vel_body(&self) -> Vector3<f64> {
        Vector3::new(self.0[7], self.0[8], self.0[9])
    }
    pub fn set_vel_body(&mut self, v: Vector3<f64>) {
        self.0[ix::VEL..ix::VEL + 3].copy_from_slice(v.as_slice());
    }
    pub fn rates(&self) -> Vector3<f64> {
        Vector3::new(self.0[10], self.0[11], self.0[12])
    }
    pub fn set_rates(&mut self, w: Vector3<f64>) {
        self.0[ix::RATE..ix::RATE + 3].copy_from_slice(w.as_slice());
    }
    pub fn quat(&self) -> UnitQuaternion<f64> {
        let q = Quaternion::new(self.0[3], self.0[4], self.0[5], self.0[6]);
        UnitQuaternion::from_quaternion(q)
    }
    pub fn set_quat(&mut self, q: UnitQuaternion<f64>) {
        let c = q.quaternion().coords; // (x, y, z, w)
        self.0[3] = c[3];
        self.0[4] = c[0];
        self.0[5] = c[1];
        self.0[6] = c[2];
    }
    /// Set the attitude from roll, pitch, heading (aerospace 3-2-1 Euler angles).
    pub fn set_attitude(&mut self, roll: f64, pitch: f64, yaw: f64) {
        self.set_quat(UnitQuaternion::from_euler_angles(roll, pitch, yaw));
    }
    /// (roll, pitch, yaw) in rad, yaw in (-pi, pi].
    pub fn euler(&self) -> (f64, f64, f64) {
        self.quat().euler_angles()
    }
    /// Velocity in NED, m/s.
    pub fn vel_ned(&self) -> Vector3<f64> {
        self.quat() * self.vel_body()
    }
    pub fn omega(&self) -> f64 {
        self.0[ix::OMEGA]
    }
    /// Blade pitches the servos currently produce (what the rotor sees).
    pub fn servo_outputs(&self) -> Controls {
        Controls {
            lat_rad: self.0[ix::SERVO_LAT + 1],
            lon_rad: self.0[ix::SERVO_LON + 1],
            col_rad: self.0[ix::SERVO_COL + 1],
            tail_rad: self.0[ix::SERVO_TAIL],
        }
    }
    /// Put every servo at rest at `c` (steady state of the servo models).
    pub fn set_servos_steady(&mut self, c: Controls) {
        for (base, v) in [
            (ix::SERVO_LAT, c.lat_rad),
            (ix::SERVO_LON, c.lon_rad),
            (ix::SERVO_COL, c.col_rad),
        ] {
            self.0[base] = v;
            self.0[base + 1] = v;
            self.0[base + 2] = 0.0;
        }
        self.0[ix::SERVO_TAIL] = c.tail_rad;
        self.0[ix::SERVO_TAIL + 1] = 0.0;
    }
    /// Euler heading rate psi_dot = (q sin(phi) + r cos(phi)) / cos(theta): the "turn rate"
    /// the yaw loop tracks (xcell-model.md 2.2).
    pub fn heading_rate(&self) -> f64 {
        let (phi, theta, _) = self.euler();
        let w = self.rates();
        (w[1] * phi.sin() + w[2] * phi.cos()) / theta.cos()
    }

    fn axpy(&self, k: f64, d: &State) -> State {
        let mut out = *self;
        for (o, di) in out.0.iter_mut().zip(d.0.iter()) {
            *o += k * di;
        }
        out
    }
}

/// What drives the model besides its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// Commands into the servos (clamped to the HB limits by the caller or by [`Model`]).
    pub controls: Controls,
    /// Governor rotor-speed command, rad/s (167 nominal).
    pub omega_cmd_rad_s: f64,
    /// Engine running (false: no power, the rotor winds down on its own drag).
    pub engine_on: bool,
}

impl Inputs {
    pub fn hover(controls: Controls) -> Self {
        Self {
            controls,
            omega_cmd_rad_s: Params::XCELL_60.omega_nom_rad_s,
            engine_on: true,
        }
    }
}

/// Quantities computed along the way that telemetry, the trim and tests want.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Aux {
    pub thrust_n: f64,
    pub q_mr_nm: f64,
    pub q_tr_nm: f64,
    pub q_engine_nm: f64,
    pub throttle: f64,
    pub lambda0: f64,
    pub v_imr_m_s: f64,
    pub y_tr_n: f64,
    /// Total force on the airframe in body axes, without gravity, N.
    pub force_body_n: [f64; 3],
}

/// The model: parameters plus what is precomputed from them.
#[derive(Clone, Debug)]
pub struct Model {
    pub params: Params,
    tail: TailDerivatives,
}

impl Default for Model {
    fn default() -> Self {
        Self::new(Params::XCELL_60)
    }
}

impl Model {
    pub fn new(params: Params) -> Self {
        let tail = TailDerivatives::new(&params);
        Self { params, tail }
    }

    /// Governor throttle (HB 15.31-15.33), 0 when the engine is off. Returns (throttle,
    /// saturated-in-the-direction-of-the-error) for the anti-windup.
    fn throttle(&self, s: &State, inp: &Inputs) -> (f64, bool) {
        if !inp.engine_on {
            return (0.0, true);
        }
        let p = &self.params;
        let err = inp.omega_cmd_rad_s - s.omega();
        let raw = p.gov_kp_s_rad * err + p.gov_ki_1_rad * s.0[ix::GOV_I];
        let saturated = (raw >= 1.0 && err > 0.0) || (raw <= 0.0 && err < 0.0);
        (raw.clamp(0.0, 1.0), saturated)
    }

    /// State derivative (HB 15.1 rigid body, 15.3-15.51 forces and moments). `wind_ned_m_s`
    /// is the air velocity in NED; `inflow_guess` warm-starts the inflow iteration (converged
    /// to 1e-11, so the result does not depend on it).
    pub fn derivative(
        &self,
        s: &State,
        inp: &Inputs,
        wind_ned_m_s: Vector3<f64>,
        inflow_guess: f64,
    ) -> (State, Aux) {
        let p = &self.params;
        let q = s.quat();
        let rot: Matrix3<f64> = *q.to_rotation_matrix().matrix();
        let vel = s.vel_body();
        let w = s.rates();
        let wind_b = rot.transpose() * wind_ned_m_s;
        let va = vel - wind_b;
        let (ua, va_, wa) = (va[0], va[1], va[2]);
        let (pr, qr, rr) = (w[0], w[1], w[2]);
        let a1 = s.0[ix::A1];
        let b1 = s.0[ix::B1];
        let omega = s.omega();
        let ctl = s.servo_outputs();

        // Main rotor: thrust perpendicular to the tip-path plane (HB 15.19-15.20).
        let mr = rotor::main_rotor(p, omega, [ua, va_, wa], ctl.col_rad, inflow_guess);
        let t = mr.thrust_n;
        let x_mr = -t * a1;
        let y_mr = t * b1;
        let z_mr = -t;
        let hub = p.k_beta_nm_rad + t * p.h_mr_m;
        let l_mr = hub * b1;
        let m_mr = hub * a1;
        let fd = rotor::flap_derivatives(p, ctl.col_rad, mr.lambda0, mr.mu, ua);
        let (a1_dot, b1_dot) = rotor::flap_rates(
            p,
            omega,
            [pr, qr, rr],
            [ua, va_, wa],
            a1,
            b1,
            ctl.lat_rad,
            ctl.lon_rad,
            fd,
        );

        // Wake factor and the tail surfaces (HB 15.35-15.51).
        let v_imr = mr.v_induced_m_s;
        let k_l = rotor::wake_factor(p, ua, wa, v_imr);
        let w_tr = wa + p.l_tr_m * qr - k_l * v_imr;
        let v_tr = va_ - p.l_tr_m * rr + p.h_tr_m * pr;
        let delta_r = ctl.tail_rad + p.delta_r_trim_rad;
        let tr = rotor::tail_rotor(p, &self.tail, omega, ua, w_tr, v_tr, delta_r);
        let y_tr = tr.force_y_n;
        let n_tr = -y_tr * p.l_tr_m;
        let l_tr = y_tr * p.h_tr_m;

        let v_inf_tr = (ua * ua + w_tr * w_tr).sqrt();
        let v_vf = va_ - p.eps_vf_tr * tr.v_induced_m_s - p.l_tr_m * rr;
        let y_vf = airframe::fin_force(p, v_vf, v_inf_tr);
        let n_vf = -y_vf * p.l_tr_m;
        let l_vf = y_vf * p.h_tr_m;

        let w_ht = wa + p.l_ht_m * qr - k_l * v_imr;
        let z_ht = airframe::stabilizer_force(p, ua, w_ht);
        let m_ht = z_ht * p.l_ht_m;

        let [x_f, y_f, z_f] = airframe::fuselage_force(p, [ua, va_, wa], v_imr);

        // Engine and governor (HB 15.28-15.34).
        let (throttle, saturated) = self.throttle(s, inp);
        let q_e = p.p_eng_max_w * throttle / omega.max(rotor::OMEGA_AERO_MIN_RAD_S);
        let gov_i_dot = if saturated {
            0.0
        } else {
            inp.omega_cmd_rad_s - omega
        };

        // Rigid body (HB 15.1), gravity as R^T [0, 0, g].
        let g_b = rot.transpose() * Vector3::new(0.0, 0.0, G_M_S2);
        let m = p.mass_kg;
        let fx = x_mr + x_f;
        let fy = y_mr + y_f + y_tr + y_vf;
        let fz = z_mr + z_f + z_ht;
        let u_dot = vel[1] * rr - vel[2] * qr + g_b[0] + fx / m;
        let v_dot = vel[2] * pr - vel[0] * rr + g_b[1] + fy / m;
        let w_dot = vel[0] * qr - vel[1] * pr + g_b[2] + fz / m;
        let p_dot = qr * rr * (p.iyy_kg_m2 - p.izz_kg_m2) / p.ixx_kg_m2
            + (l_mr + l_vf + l_tr) / p.ixx_kg_m2;
        let q_dot =
            pr * rr * (p.izz_kg_m2 - p.ixx_kg_m2) / p.iyy_kg_m2 + (m_mr + m_ht) / p.iyy_kg_m2;
        // Yaw: the airframe feels the engine's reaction -Q_e (HB 15.1).
        let r_dot = pr * qr * (p.ixx_kg_m2 - p.iyy_kg_m2) / p.izz_kg_m2
            + (-q_e + n_vf + n_tr) / p.izz_kg_m2;

        // Rotor speed. HB prints +r_dot; Omega is measured relative to the airframe, so the
        // angular-momentum balance of the rotor (absolute speed Omega + r) gives -r_dot. We
        // use the physical -r_dot (xcell-model.md 1.8 leaves the choice to us).
        let omega_dot = -r_dot + (q_e - mr.torque_nm - p.n_tr * tr.torque_nm) / p.i_rot_kg_m2;

        // Kinematics.
        let pos_dot = rot * vel;
        let qq = q.quaternion();
        let quat_dot = qq * Quaternion::new(0.0, pr, qr, rr) * 0.5;

        let mut d = State([0.0; NX]);
        d.0[0..3].copy_from_slice(pos_dot.as_slice());
        d.0[3] = quat_dot.w;
        d.0[4] = quat_dot.i;
        d.0[5] = quat_dot.j;
        d.0[6] = quat_dot.k;
        d.0[7] = u_dot;
        d.0[8] = v_dot;
        d.0[9] = w_dot;
        d.0[10] = p_dot;
        d.0[11] = q_dot;
        d.0[12] = r_dot;
        d.0[ix::A1] = a1_dot;
        d.0[ix::B1] = b1_dot;
        d.0[ix::OMEGA] = omega_dot;
        d.0[ix::GOV_I] = gov_i_dot;
        let c = inp.controls.clamped(p);
        let sl = servo::swash_derivative(servo3(s, ix::SERVO_LAT), c.lat_rad);
        let so = servo::swash_derivative(servo3(s, ix::SERVO_LON), c.lon_rad);
        let sc = servo::swash_derivative(servo3(s, ix::SERVO_COL), c.col_rad);
        let st = servo::tail_derivative([s.0[ix::SERVO_TAIL], s.0[ix::SERVO_TAIL + 1]], c.tail_rad);
        d.0[ix::SERVO_LAT..ix::SERVO_LAT + 3].copy_from_slice(&sl);
        d.0[ix::SERVO_LON..ix::SERVO_LON + 3].copy_from_slice(&so);
        d.0[ix::SERVO_COL..ix::SERVO_COL + 3].copy_from_slice(&sc);
        d.0[ix::SERVO_TAIL..ix::SERVO_TAIL + 2].copy_from_slice(&st);

        let aux = Aux {
            thrust_n: t,
            q_mr_nm: mr.torque_nm,
            q_tr_nm: tr.torque_nm,
            q_engine_nm: q_e,
            throttle,
            lambda0: mr.lambda0,
            v_imr_m_s: v_imr,
            y_tr_n: y_tr,
            force_body_n: [fx, fy, fz],
        };
        (d, aux)
    }

    /// One classical RK4 step of `dt` with the inputs and wind held (zero-order hold).
    /// Renormalises the quaternion. Returns the new state and the Aux of the first stage.
    pub fn rk4_step(
        &self,
        s: &State,
        inp: &Inputs,
        wind_ned_m_s: Vector3<f64>,
        inflow_guess: f64,
        dt: f64,
    ) -> (State, Aux) {
        let (k1, aux) = self.derivative(s, inp, wind_ned_m_s, inflow_guess);
        let g = aux.lambda0;
        let (k2, _) = self.derivative(&s.axpy(dt / 2.0, &k1), inp, wind_ned_m_s, g);
        let (k3, _) = self.derivative(&s.axpy(dt / 2.0, &k2), inp, wind_ned_m_s, g);
        let (k4, _) = self.derivative(&s.axpy(dt, &k3), inp, wind_ned_m_s, g);
        let mut out = *s;
        for i in 0..NX {
            out.0[i] += dt / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
        }
        let n = (out.0[3..7].iter().map(|x| x * x).sum::<f64>()).sqrt();
        for v in &mut out.0[3..7] {
            *v /= n;
        }
        (out, aux)
    }
}

fn servo3(s: &State, base: usize) -> [f64; 3] {
    [s.0[base], s.0[base + 1], s.0[base + 2]]
}
