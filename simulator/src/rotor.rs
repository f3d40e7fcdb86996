//! Main rotor, tail rotor and the main-rotor wake factor (HB 15.3-15.27, 15.43-15.51).
//!
//! All velocities are air-relative and in body FRD axes (x forward, y right, z down).
//! The main rotor turns clockwise seen from above, i.e. positive about body +z.

use crate::params::Params;
use std::f64::consts::PI;

/// Floor of Lambda = mu^2 + (lambda0 - mu_z)^2: HB says to "numerically separate the
/// denominator from zero" near the vortex-ring state, where the model is not valid anyway.
const LAMBDA_FLOOR: f64 = 1e-6;
/// Relaxation of the Newton step (HB: f_j = 0.6).
const NEWTON_RELAX: f64 = 0.6;
/// Inflow convergence: |delta lambda| below this (xcell-model.md 1.5 [D]).
const INFLOW_TOL: f64 = 1e-11;
const INFLOW_MAX_ITER: usize = 120;
/// Rotor speed below which the aerodynamic formulas (which divide by Omega R) are evaluated
/// at this value instead. Only reached on the ground, during run-up or spin-down, where the
/// body is held by the ground contact and the result does not move it.
pub const OMEGA_AERO_MIN_RAD_S: f64 = 10.0;

/// Result of the momentum-theory inflow iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inflow {
    /// Induced inflow ratio lambda_0 (positive down through the disk).
    pub lambda0: f64,
    /// Thrust coefficient after the C_T,max clamp (HB 15.6).
    pub ct: f64,
}

/// Blade-element/momentum thrust with the inflow found by the relaxed Newton iteration of
/// HB 15.4-15.7. `theta0` is the blade pitch, `mu` the advance ratio, `mu_z` the normal flow
/// ratio (positive when the flow enters the disk from the thrust side, e.g. descending), and
/// `guess` a warm start (the previous lambda_0). No blade twist; flapping is ignored here.
#[allow(clippy::too_many_arguments)]
pub fn solve_inflow(
    a: f64,
    sigma: f64,
    eta_w: f64,
    ct_max: f64,
    theta0: f64,
    mu: f64,
    mu_z: f64,
    guess: f64,
) -> Inflow {
    let a_sigma = a * sigma;
    let mut lambda = if guess.is_finite() && guess > 0.0 {
        guess
    } else {
        0.05
    };
    let mut ct = 0.0;
    for _ in 0..INFLOW_MAX_ITER {
        let big_lambda = (mu * mu + (lambda - mu_z) * (lambda - mu_z)).max(LAMBDA_FLOOR);
        let sqrt_l = big_lambda.sqrt();
        // HB 15.5 and 15.6.
        ct = (a_sigma / 2.0 * (theta0 * (1.0 / 3.0 + mu * mu / 2.0) + (mu_z - lambda) / 2.0))
            .clamp(-ct_max, ct_max);
        // HB 15.7: Newton step on g(lambda) = lambda - C_T / (2 eta_w sqrt(Lambda)).
        let num = (2.0 * eta_w * lambda * sqrt_l - ct) * big_lambda;
        let den =
            2.0 * eta_w * big_lambda * sqrt_l + a_sigma / 4.0 * big_lambda - ct * (mu_z - lambda);
        let step = -NEWTON_RELAX * num / den;
        lambda += step;
        if step.abs() < INFLOW_TOL {
            break;
        }
    }
    Inflow {
        lambda0: lambda,
        ct,
    }
}

/// Main-rotor thrust, torque and inflow at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MainRotor {
    pub thrust_n: f64,
    /// Aerodynamic torque Q_mr (HB 15.11-15.12), resisting the rotation.
    pub torque_nm: f64,
    pub lambda0: f64,
    /// Induced velocity V_imr = lambda_0 Omega R, used by the fuselage, fin and stabilizer
    /// (xcell-model.md 1.9: we use the iterated value, 4.44 m/s at hover, not HB's constant).
    pub v_induced_m_s: f64,
    /// Advance ratio mu and normal-flow ratio mu_z.
    pub mu: f64,
    pub mu_z: f64,
}

/// Main rotor (HB 15.3-15.12). `col_rad` is the collective theta_0.
pub fn main_rotor(
    p: &Params,
    omega: f64,
    vel_air: [f64; 3],
    col_rad: f64,
    guess: f64,
) -> MainRotor {
    let omega_r = omega.max(OMEGA_AERO_MIN_RAD_S) * p.r_mr_m;
    let [ua, va, wa] = vel_air;
    let mu = (ua * ua + va * va).sqrt() / omega_r;
    let mu_z = wa / omega_r;
    let sigma = p.sigma_mr();
    let inflow = solve_inflow(
        p.a_mr,
        sigma,
        p.eta_w,
        p.ct_max_mr,
        col_rad,
        mu,
        mu_z,
        guess,
    );
    let disk = PI * p.r_mr_m * p.r_mr_m;
    let dyn_ = p.rho_kg_m3 * omega_r * omega_r * disk;
    let thrust_n = inflow.ct * dyn_;
    // HB 15.11: induced plus profile torque coefficient.
    let cq =
        inflow.ct * (inflow.lambda0 - mu_z) + p.cd0_mr * sigma / 8.0 * (1.0 + 7.0 / 3.0 * mu * mu);
    let torque_nm = cq * dyn_ * p.r_mr_m;
    MainRotor {
        thrust_n,
        torque_nm,
        lambda0: inflow.lambda0,
        v_induced_m_s: inflow.lambda0 * omega_r,
        mu,
        mu_z,
    }
}

/// Flap-back derivatives of the tip-path plane (HB 15.24-15.27).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlapDerivatives {
    /// d a1 / d mu = 2 K_mu (4 delta_col / 3 - lambda_0).
    pub da1_dmu: f64,
    /// d a1 / d mu_z = K_mu 16 mu^2 / ((1 - mu^2/2)(8|mu| + a sigma)) sign(u_a).
    pub da1_dmuz: f64,
}

/// HB 15.24-15.27. `sign(mu)` is taken as sign(u_a) so the derivative also serves backward
/// flight, as HB says it was adapted to (xcell-model.md 1.7).
pub fn flap_derivatives(
    p: &Params,
    col_rad: f64,
    lambda0: f64,
    mu: f64,
    ua: f64,
) -> FlapDerivatives {
    let a_sigma = p.a_mr * p.sigma_mr();
    let da1_dmu = 2.0 * p.k_mu * (4.0 * col_rad / 3.0 - lambda0);
    let sign = if ua >= 0.0 { 1.0 } else { -1.0 };
    let da1_dmuz =
        p.k_mu * 16.0 * mu * mu / ((1.0 - mu * mu / 2.0) * (8.0 * mu.abs() + a_sigma)) * sign;
    FlapDerivatives { da1_dmu, da1_dmuz }
}

/// First-order tip-path-plane dynamics with the stabilizer bar lumped in (HB 15.17-15.18).
/// Returns (a1_dot, b1_dot).
///
/// **Sign correction.** Read literally, HB 15.17 with 15.26 makes the disk flap *toward* a
/// side wind, while HB's own text says both dihedral derivatives make the rotor flap away
/// from the incoming air; the literal form also gives an unstable real lateral root in the
/// hover linearisation. We implement the physical sign: the lateral dihedral term is
/// `-(1/tau_e)(da1/dmu)(v_a/Omega R)` (xcell-model.md 1.7, "SIGN WARNING").
#[allow(clippy::too_many_arguments)]
pub fn flap_rates(
    p: &Params,
    omega: f64,
    rates: [f64; 3],
    vel_air: [f64; 3],
    a1: f64,
    b1: f64,
    lat_rad: f64,
    lon_rad: f64,
    d: FlapDerivatives,
) -> (f64, f64) {
    let omega_a = omega.max(OMEGA_AERO_MIN_RAD_S);
    let omega_r = omega_a * p.r_mr_m;
    let tau_e = flap_time_constant_s(p, omega_a);
    let scale = (omega_a / p.omega_nom_rad_s).powi(2);
    let b_dlat = p.b_dlat_nom * scale;
    let a_dlon = p.a_dlon_nom * scale;
    let [pr, qr, _] = rates;
    let [ua, va, wa] = vel_air;
    let b1_dot = -pr - b1 / tau_e - (d.da1_dmu * va / omega_r) / tau_e + b_dlat / tau_e * lat_rad;
    let a1_dot = -qr - a1 / tau_e
        + (d.da1_dmu * ua / omega_r + d.da1_dmuz * wa / omega_r) / tau_e
        + a_dlon / tau_e * lon_rad;
    (a1_dot, b1_dot)
}

/// Effective flap time constant tau_e = 16/(gamma_fb Omega) (HB 15.17; 0.12 s at 167 rad/s).
pub fn flap_time_constant_s(p: &Params, omega: f64) -> f64 {
    16.0 / (p.gamma_fb * omega.max(OMEGA_AERO_MIN_RAD_S))
}

/// Main-rotor wake intensity factor K_lambda at the tail (HB 15.43-15.46): 0 when the wake
/// passes in front of the tail or in upwash, 1.5 when the tail is fully immersed, linear in
/// between.
pub fn wake_factor(p: &Params, ua: f64, wa: f64, v_imr: f64) -> f64 {
    if v_imr <= wa {
        return 0.0;
    }
    let g_i = (p.l_tr_m - p.r_mr_m - p.r_tr_m) / p.h_tr_m;
    let g_f = (p.l_tr_m - p.r_mr_m + p.r_tr_m) / p.h_tr_m;
    let ratio = ua / (v_imr - wa);
    if ratio <= g_i {
        0.0
    } else if ratio >= g_f {
        1.5
    } else {
        1.5 * (ratio - g_i) / (g_f - g_i)
    }
}

/// Tail-rotor thrust derivatives C_T,mu_z and C_T,delta_r as functions of the tail advance
/// ratio, found numerically from the momentum iteration at zero side flow and the trim pitch,
/// as HB did (HB 15.47-15.49). Tabulated once per parameter set, then interpolated.
#[derive(Clone, Debug)]
pub struct TailDerivatives {
    dmu: f64,
    ct_muz: Vec<f64>,
    ct_dr: Vec<f64>,
}

const TAIL_TABLE_MU_MAX: f64 = 0.5;
const TAIL_TABLE_N: usize = 51;

impl TailDerivatives {
    pub fn new(p: &Params) -> Self {
        let dmu = TAIL_TABLE_MU_MAX / (TAIL_TABLE_N - 1) as f64;
        let sigma = p.sigma_tr();
        // No C_T clamp while differentiating: the clamp is applied to the linearised force.
        let ct = |theta: f64, mu: f64, mu_z: f64| {
            solve_inflow(p.a_tr, sigma, p.eta_w, f64::INFINITY, theta, mu, mu_z, 0.05).ct
        };
        let (h_z, h_d) = (1e-5, 1e-5);
        let th = p.delta_r_trim_rad;
        let mut ct_muz = Vec::with_capacity(TAIL_TABLE_N);
        let mut ct_dr = Vec::with_capacity(TAIL_TABLE_N);
        for i in 0..TAIL_TABLE_N {
            let mu = i as f64 * dmu;
            ct_muz.push((ct(th, mu, h_z) - ct(th, mu, -h_z)) / (2.0 * h_z));
            ct_dr.push((ct(th + h_d, mu, 0.0) - ct(th - h_d, mu, 0.0)) / (2.0 * h_d));
        }
        Self { dmu, ct_muz, ct_dr }
    }

    /// (C_T,mu_z, C_T,delta_r) at tail advance ratio `mu_tr` (clamped to the table).
    pub fn at(&self, mu_tr: f64) -> (f64, f64) {
        let x = (mu_tr.abs() / self.dmu).min((TAIL_TABLE_N - 1) as f64 - 1e-9);
        let i = x as usize;
        let f = x - i as f64;
        let lerp = |t: &[f64]| t[i] + f * (t[i + 1] - t[i]);
        (lerp(&self.ct_muz), lerp(&self.ct_dr))
    }
}

/// Tail rotor forces and torque (HB 15.47-15.51).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TailRotor {
    /// Side force Y_tr (negative pushes the tail left, yawing the nose right).
    pub force_y_n: f64,
    /// Aerodynamic torque on the tail rotor shaft, seen by the engine through n_tr.
    pub torque_nm: f64,
    /// Tail induced velocity V_itr, blowing toward +y, for the fin.
    pub v_induced_m_s: f64,
}

/// `v_tr` is the side velocity at the tail hub (v_a - l_tr r + h_tr p), `w_tr` the vertical
/// velocity there including the main-rotor wake, `delta_r` the total tail pitch
/// (command + delta_r_trim).
pub fn tail_rotor(
    p: &Params,
    table: &TailDerivatives,
    omega: f64,
    ua: f64,
    w_tr: f64,
    v_tr: f64,
    delta_r: f64,
) -> TailRotor {
    let omega_r = p.n_tr * omega.max(OMEGA_AERO_MIN_RAD_S) * p.r_tr_m;
    let mu_tr = (ua * ua + w_tr * w_tr).sqrt() / omega_r;
    let mu_z = v_tr / omega_r;
    let f_t = p.fin_blockage();
    let disk = PI * p.r_tr_m * p.r_tr_m;
    let (ct_muz, ct_dr) = table.at(mu_tr);
    let rho = p.rho_kg_m3;
    // HB 15.51 written per unit mass derivative times mass: Y = -(C_T,dr dr + C_T,muz mu_z) f_t rho (OR)^2 A.
    let dyn_ = f_t * rho * omega_r * omega_r * disk;
    let limit = p.ct_max_tr * dyn_;
    let force_y_n = (-(ct_dr * delta_r + ct_muz * mu_z) * dyn_).clamp(-limit, limit);
    // Thrust coefficient of the rotor itself (positive toward -y), then its inflow (15.50).
    let ct = -force_y_n / dyn_;
    let sigma = p.sigma_tr();
    let lambda =
        mu_z - 2.0 * (2.0 * ct / (p.a_tr * sigma) - delta_r * (1.0 / 3.0 + mu_tr * mu_tr / 2.0));
    let cq = ct * (lambda - mu_z) + p.cd0_tr * sigma / 8.0 * (1.0 + 7.0 / 3.0 * mu_tr * mu_tr);
    let torque_nm = cq * rho * omega_r * omega_r * disk * p.r_tr_m;
    TailRotor {
        force_y_n,
        torque_nm,
        v_induced_m_s: lambda * omega_r,
    }
}
