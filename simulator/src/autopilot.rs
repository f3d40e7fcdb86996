//! The velocity control system of the paper: inputs u_cmd (body-heading forward), v_cmd
//! (right), h_cmd (altitude) and r_cmd (turn rate), at 100 Hz.
//!
//! Structure and gains: xcell-model.md section 2.2, which checked them on this model with the
//! servo dynamics included: cascaded SISO loops, velocities resolved in the heading frame,
//! PI velocity loops commanding roll and pitch, proportional attitude loops (no rate
//! feedback: it destabilises the rotor-body modes without a notch), a climb-rate PI under an
//! altitude P loop, and a yaw-rate PI on the Euler heading rate.
//!
//! Four additions make every trim of the library settle, the 1.2 rad/s turns included (the
//! open item of section 2.2):
//! - trim feed-forward: attitude and controls interpolated from a table of trims of the
//!   model over (u, v, r) ([`TrimTable`]);
//! - the velocity error and its integral are formed in NED and only then rotated into the
//!   heading frame. In the heading frame the integral of an error that rotates with the turn
//!   acts as a cross-coupling and left a residual oscillation at 1.2 rad/s; adding the
//!   rotating-frame term psi_dot z x (v_h - v_cmd) to the attitude commands instead made it
//!   diverge, because the attitude loop lags the kinematic term it tries to cancel;
//! - conditional integration: the velocity integrators run only below
//!   [`INTEGRATE_BELOW_M_S`] of error;
//! - a coordinated-turn lag: in forward flight the yaw loop follows the turn-rate command
//!   through a first-order lag of [`TURN_LAG_S`], so the heading turns as fast as the bank
//!   (and with it the flight path) builds up, instead of leaving the velocity vector behind.
//!
//! The loops read the [`Estimate`] (noisy, lagged), never the true state.

use crate::model::Model;
use crate::params::{Controls, Params};
use crate::sensors::Estimate;
use crate::trim::{trim_from, Trim, TrimSpec};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// Time constant of the roll-attitude response (K_phi B / tau_e ~ 2 rad/s), used to lag the
/// turn-rate reference in forward flight so the heading turns with the flight path.
pub const TURN_LAG_S: f64 = 0.35;
/// Forward speed from which the full lag applies (scaled down linearly to hover).
pub const TURN_LAG_FULL_M_S: f64 = 1.0;

/// The velocity integrators run only when the velocity error is below this (conditional
/// integration): with the trim feed-forward they only trim out small model errors, and
/// integrating through a 1-3 m/s step made a 25 % overshoot.
pub const INTEGRATE_BELOW_M_S: f64 = 0.3;

/// Gains of xcell-model.md section 2.2 (units in the names).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    pub k_theta: f64,
    pub k_phi: f64,
    /// Forward/lateral velocity P, rad/(m/s), and I, rad/m.
    pub k_u: f64,
    pub k_ui: f64,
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
    fn default() -> Self {
        Self {
            k_theta: 0.08,
            k_phi: 0.06,
            k_u: 0.06,
            k_ui: 0.02,
            k_h: 1.0,
            climb_limit_m_s: 2.0,
            k_w: 0.05,
            k_wi: 0.05,
            k_r: 0.25,
            k_ri: 0.6,
            max_pitch_rad: 0.5,
            max_roll_rad: 0.6,
        }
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
                }
            }
        }
        out
    }
}

/// Integrator states and the trim table reference.
#[derive(Clone, Debug)]
pub struct VelocityController {
    pub gains: Gains,
    limits: Controls,
    table: &'static TrimTable,
    int_u: f64,
    int_v: f64,
    int_w: f64,
    int_r: f64,
    /// Turn-rate reference after the coordination lag (see [`TURN_LAG_S`]).
    r_ref: Option<f64>,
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
            r_ref: None,
        }
    }

    /// Zero the integrators (on the ground, before a take-off).
    pub fn reset(&mut self) {
        self.int_u = 0.0;
        self.int_v = 0.0;
        self.int_w = 0.0;
        self.int_r = 0.0;
        self.r_ref = None;
    }

    /// Rotate the NED velocity integrators by `angle_rad` about the vertical, for a vehicle
    /// whose state is rotated the same way (the heading symmetry).
    pub fn rotate_integrators(&mut self, angle_rad: f64) {
        let (s, c) = angle_rad.sin_cos();
        let (n, e) = (self.int_u, self.int_v);
        self.int_u = c * n - s * e;
        self.int_v = s * n + c * e;
    }

    /// Feed-forward for a command (the trim the loops start from).
    pub fn feed_forward(&self, cmd: &VelocityCommand) -> TrimFeedForward {
        self.table.at(cmd.u_m_s, cmd.v_m_s, cmd.r_rad_s)
    }

    /// One control update of `dt` seconds (xcell-model.md 2.2 with the additions above).
    pub fn update(&mut self, est: &Estimate, cmd: &VelocityCommand, dt: f64) -> Controls {
        let g = self.gains;
        let ff = self.feed_forward(cmd);
        let psi_dot = est.heading_rate();
        // Velocity error and its integral in NED (see the module doc), expressed in the
        // heading frame for the attitude commands.
        let (sy, cy) = est.yaw_rad.sin_cos();
        let cmd_n = cy * cmd.u_m_s - sy * cmd.v_m_s;
        let cmd_e = sy * cmd.u_m_s + cy * cmd.v_m_s;
        let e_n = cmd_n - est.vel_ned_m_s[0];
        let e_e = cmd_e - est.vel_ned_m_s[1];
        let to_heading = |n: f64, e: f64| (cy * n + sy * e, -sy * n + cy * e);
        let (e_u, e_v) = to_heading(e_n, e_e);
        let (i_u, i_v) = to_heading(self.int_u, self.int_v);

        // Velocity loops -> attitude commands (nose down accelerates; roll right goes right).
        let theta_c_raw = ff.pitch_rad - g.k_u * e_u - g.k_ui * i_u;
        let phi_c_raw = ff.roll_rad + g.k_u * e_v + g.k_ui * i_v;
        let theta_c = theta_c_raw.clamp(-g.max_pitch_rad, g.max_pitch_rad);
        let phi_c = phi_c_raw.clamp(-g.max_roll_rad, g.max_roll_rad);
        // Anti-windup: integrate only while the attitude commands are not saturated.
        if theta_c == theta_c_raw && phi_c == phi_c_raw && e_n.hypot(e_e) < INTEGRATE_BELOW_M_S {
            self.int_u += e_n * dt;
            self.int_v += e_e * dt;
        }

        // Attitude loops.
        let lon_raw = ff.controls.lon_rad + g.k_theta * (theta_c - est.pitch_rad);
        let lat_raw = ff.controls.lat_rad + g.k_phi * (phi_c - est.roll_rad);

        // Altitude -> climb rate -> collective (more collective climbs).
        let climb_c =
            (g.k_h * (cmd.h_m - est.altitude_m())).clamp(-g.climb_limit_m_s, g.climb_limit_m_s);
        let e_w = est.vel_ned_m_s[2] - (-climb_c);
        let col_raw = ff.controls.col_rad + g.k_w * e_w + g.k_wi * self.int_w;
        let col = col_raw.clamp(-self.limits.col_rad, self.limits.col_rad);
        if col == col_raw {
            self.int_w += e_w * dt;
        }

        // Yaw rate -> tail pitch.
        // Coordinated turn: in forward flight the path bends only as fast as the bank
        // builds up, so the heading follows the turn-rate command through the roll loop's lag.
        let lag_s = TURN_LAG_S * (cmd.u_m_s.abs() / TURN_LAG_FULL_M_S).min(1.0);
        let r_ref = match self.r_ref {
            Some(r) if lag_s > 0.0 => r + (cmd.r_rad_s - r) * (dt / lag_s).min(1.0),
            _ => cmd.r_rad_s,
        };
        self.r_ref = Some(r_ref);
        let e_r = r_ref - psi_dot;
        let tail_raw = ff.controls.tail_rad + g.k_r * e_r + g.k_ri * self.int_r;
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
