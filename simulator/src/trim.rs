//! Trim solver and numerical linearisation (xcell-model.md 1.12 and checklist item 9).
//!
//! A trim is steady level flight at body-heading-frame velocity (u, v) and turn rate
//! psi_dot. Unknowns: a1, b1, roll, pitch, the four controls and the governor integral;
//! residuals: u_dot, v_dot, w_dot, p_dot, q_dot, r_dot, a1_dot, b1_dot, Omega_dot. Body rates
//! in a turn are psi_dot (-sin theta, sin phi cos theta, cos phi cos theta). Solved by damped
//! Newton with a central-difference Jacobian.

use crate::model::{ix, Inputs, Model, State};
use crate::params::Controls;
use nalgebra::{DMatrix, DVector, SMatrix, SVector, UnitQuaternion, Vector3};
use serde::Serialize;

const N: usize = 9;

/// What to trim for: velocity in the heading frame (x along the heading, y to the right,
/// level) and the turn rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrimSpec {
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub r_rad_s: f64,
}

/// A solved trim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trim {
    pub spec: TrimSpec,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    /// Servo commands (= outputs in steady state). `tail_rad` is the command before the
    /// delta_r_trim offset.
    pub controls: Controls,
    pub a1_rad: f64,
    pub b1_rad: f64,
    pub gov_i: f64,
    pub throttle: f64,
    pub q_mr_nm: f64,
    pub thrust_n: f64,
    /// Largest residual left, in the units of the state derivatives.
    pub residual: f64,
    /// The trimmed state at the origin, heading north.
    pub state: State,
}

/// Why a trim failed.
#[derive(Debug, thiserror::Error)]
pub enum TrimError {
    #[error("trim for u={u} m/s, v={v} m/s, r={r} rad/s did not converge (residual {residual:.3e} after {iters} Newton steps)")]
    NoConvergence {
        u: f64,
        v: f64,
        r: f64,
        residual: f64,
        iters: usize,
    },
    #[error("trim for u={u} m/s, v={v} m/s, r={r} rad/s needs controls beyond the actuator limits ({what})")]
    OutOfLimits {
        u: f64,
        v: f64,
        r: f64,
        what: String,
    },
}

type V9 = SVector<f64, N>;

fn state_from(model: &Model, spec: &TrimSpec, x: &V9) -> (State, Inputs) {
    let p = &model.params;
    let (a1, b1, phi, theta) = (x[0], x[1], x[2], x[3]);
    let controls = Controls {
        lat_rad: x[4],
        lon_rad: x[5],
        col_rad: x[6],
        tail_rad: x[7],
    };
    let mut s = State([0.0; crate::model::NX]);
    let q = UnitQuaternion::from_euler_angles(phi, theta, 0.0);
    s.set_quat(q);
    s.set_vel_body(q.inverse() * Vector3::new(spec.u_m_s, spec.v_m_s, 0.0));
    let r = spec.r_rad_s;
    s.set_rates(Vector3::new(
        -r * theta.sin(),
        r * phi.sin() * theta.cos(),
        r * phi.cos() * theta.cos(),
    ));
    s.0[ix::A1] = a1;
    s.0[ix::B1] = b1;
    s.0[ix::OMEGA] = p.omega_nom_rad_s;
    s.0[ix::GOV_I] = x[8];
    s.set_servos_steady(controls);
    let inp = Inputs {
        controls,
        omega_cmd_rad_s: p.omega_nom_rad_s,
        engine_on: true,
    };
    (s, inp)
}

fn residual(model: &Model, spec: &TrimSpec, x: &V9) -> V9 {
    let (s, inp) = state_from(model, spec, x);
    let (d, _) = model.derivative(&s, &inp, Vector3::zeros(), 0.035);
    V9::from_column_slice(&[
        d.0[ix::VEL],
        d.0[ix::VEL + 1],
        d.0[ix::VEL + 2],
        d.0[ix::RATE],
        d.0[ix::RATE + 1],
        d.0[ix::RATE + 2],
        d.0[ix::A1],
        d.0[ix::B1],
        d.0[ix::OMEGA],
    ])
}

/// Hover-like starting point (xcell-model.md 1.12 hover row).
fn initial_guess() -> V9 {
    V9::from_column_slice(&[0.0, 0.0086, 0.088, 0.0, 0.0, 0.0, 0.10, 0.153, 0.59 / 0.02])
}

/// Trim from the default starting point.
pub fn trim(model: &Model, spec: TrimSpec) -> Result<Trim, TrimError> {
    trim_from(model, spec, None)
}

/// Trim, warm-started from a nearby trim when given (continuation).
pub fn trim_from(model: &Model, spec: TrimSpec, near: Option<&Trim>) -> Result<Trim, TrimError> {
    let mut x = match near {
        Some(t) => V9::from_column_slice(&[
            t.a1_rad,
            t.b1_rad,
            t.roll_rad,
            t.pitch_rad,
            t.controls.lat_rad,
            t.controls.lon_rad,
            t.controls.col_rad,
            t.controls.tail_rad,
            t.gov_i,
        ]),
        None => {
            let mut g = initial_guess();
            // Coordinated-turn roll as a start for fast turns.
            g[2] += (spec.u_m_s * spec.r_rad_s / crate::params::G_M_S2).atan();
            g
        }
    };
    let mut f = residual(model, &spec, &x);
    let mut iters = 0;
    const MAX_ITERS: usize = 60;
    while f.amax() > 1e-10 && iters < MAX_ITERS {
        iters += 1;
        let mut jac = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let h = 1e-7 * (1.0 + x[j].abs());
            let mut xp = x;
            xp[j] += h;
            let mut xm = x;
            xm[j] -= h;
            let col = (residual(model, &spec, &xp) - residual(model, &spec, &xm)) / (2.0 * h);
            jac.set_column(j, &col);
        }
        let Some(step) = jac.lu().solve(&(-f)) else {
            break;
        };
        // Backtracking on the residual norm.
        let mut alpha = 1.0;
        let norm0 = f.norm();
        loop {
            let xn = x + step * alpha;
            let fnew = residual(model, &spec, &xn);
            if fnew.norm() < norm0 || alpha < 1e-3 {
                x = xn;
                f = fnew;
                break;
            }
            alpha *= 0.5;
        }
    }
    let res = f.amax();
    if !(res < 1e-7) {
        return Err(TrimError::NoConvergence {
            u: spec.u_m_s,
            v: spec.v_m_s,
            r: spec.r_rad_s,
            residual: res,
            iters,
        });
    }
    let (state, inp) = state_from(model, &spec, &x);
    let (_, aux) = model.derivative(&state, &inp, Vector3::zeros(), 0.035);
    let t = Trim {
        spec,
        roll_rad: x[2],
        pitch_rad: x[3],
        controls: inp.controls,
        a1_rad: x[0],
        b1_rad: x[1],
        gov_i: x[8],
        throttle: aux.throttle,
        q_mr_nm: aux.q_mr_nm,
        thrust_n: aux.thrust_n,
        residual: res,
        state,
    };
    let c = t.controls;
    let p = &model.params;
    let mut bad = Vec::new();
    if c.lat_rad.abs() > p.lim_lat_rad {
        bad.push(format!("lateral cyclic {:.3} rad", c.lat_rad));
    }
    if c.lon_rad.abs() > p.lim_lon_rad {
        bad.push(format!("longitudinal cyclic {:.3} rad", c.lon_rad));
    }
    if c.col_rad.abs() > p.lim_col_rad {
        bad.push(format!("collective {:.3} rad", c.col_rad));
    }
    if c.tail_rad.abs() > p.lim_tail_rad {
        bad.push(format!("tail {:.3} rad", c.tail_rad));
    }
    if !(0.0..=1.0).contains(&t.throttle) || t.throttle >= 1.0 {
        bad.push(format!("throttle {:.3}", t.throttle));
    }
    if !bad.is_empty() {
        return Err(TrimError::OutOfLimits {
            u: spec.u_m_s,
            v: spec.v_m_s,
            r: spec.r_rad_s,
            what: bad.join(", "),
        });
    }
    Ok(t)
}

/// Names of the reduced states used for the linearisation (position and heading are
/// cyclic and left out; Euler roll/pitch replace the quaternion).
pub const LINEAR_STATES: [&str; 12] = [
    "u", "v", "w", "p", "q", "r", "roll", "pitch", "a1", "b1", "omega", "gov_i",
];

/// Open-loop Jacobian A = d(z_dot)/dz at a trim, for z in [`LINEAR_STATES`], controls held
/// at their trim values, servos at rest (central differences).
pub fn linearize(model: &Model, trim: &Trim) -> DMatrix<f64> {
    let n = LINEAR_STATES.len();
    let (phi0, theta0, _) = trim.state.euler();
    let w0 = trim.state.rates();
    let v0 = trim.state.vel_body();
    let z0 = DVector::from_column_slice(&[
        v0[0],
        v0[1],
        v0[2],
        w0[0],
        w0[1],
        w0[2],
        phi0,
        theta0,
        trim.a1_rad,
        trim.b1_rad,
        trim.state.omega(),
        trim.gov_i,
    ]);
    let inp = Inputs {
        controls: trim.controls,
        omega_cmd_rad_s: model.params.omega_nom_rad_s,
        engine_on: true,
    };
    let f = |z: &DVector<f64>| -> DVector<f64> {
        let mut s = trim.state;
        s.set_vel_body(Vector3::new(z[0], z[1], z[2]));
        s.set_rates(Vector3::new(z[3], z[4], z[5]));
        s.set_quat(UnitQuaternion::from_euler_angles(z[6], z[7], 0.0));
        s.0[ix::A1] = z[8];
        s.0[ix::B1] = z[9];
        s.0[ix::OMEGA] = z[10];
        s.0[ix::GOV_I] = z[11];
        let (d, _) = model.derivative(&s, &inp, Vector3::zeros(), 0.035);
        let (phi, th) = (z[6], z[7]);
        let (p, q, r) = (z[3], z[4], z[5]);
        DVector::from_column_slice(&[
            d.0[ix::VEL],
            d.0[ix::VEL + 1],
            d.0[ix::VEL + 2],
            d.0[ix::RATE],
            d.0[ix::RATE + 1],
            d.0[ix::RATE + 2],
            p + (q * phi.sin() + r * phi.cos()) * th.tan(),
            q * phi.cos() - r * phi.sin(),
            d.0[ix::A1],
            d.0[ix::B1],
            d.0[ix::OMEGA],
            d.0[ix::GOV_I],
        ])
    };
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        let h = 1e-6 * (1.0 + z0[j].abs());
        let mut zp = z0.clone();
        zp[j] += h;
        let mut zm = z0.clone();
        zm[j] -= h;
        let col = (f(&zp) - f(&zm)) / (2.0 * h);
        a.set_column(j, &col);
    }
    a
}

/// One eigenvalue of the linearisation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Mode {
    pub re: f64,
    pub im: f64,
    /// Natural frequency |lambda|, rad/s.
    pub wn_rad_s: f64,
    /// Damping ratio -re/|lambda| (1 for a real stable root).
    pub zeta: f64,
}

/// Eigenvalues of the open-loop Jacobian, fastest first; each complex pair appears once
/// (positive imaginary part).
pub fn modes(model: &Model, trim: &Trim) -> Vec<Mode> {
    let a = linearize(model, trim);
    let mut out: Vec<Mode> = a
        .complex_eigenvalues()
        .iter()
        .filter(|c| c.im >= -1e-9)
        .map(|c| {
            let wn = (c.re * c.re + c.im * c.im).sqrt();
            Mode {
                re: c.re,
                im: c.im.abs(),
                wn_rad_s: wn,
                zeta: if wn > 0.0 { -c.re / wn } else { 1.0 },
            }
        })
        .collect();
    out.sort_by(|a, b| b.wn_rad_s.total_cmp(&a.wn_rad_s));
    out
}
