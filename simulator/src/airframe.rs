//! Fuselage drag, vertical fin and horizontal stabilizer (HB 15.35-15.42, section 15.4.3).
//!
//! Body FRD axes, air-relative velocities. The fuselage centre of pressure is at the c.g.,
//! so it makes no moment (HB).

use crate::params::Params;

/// Fuselage drag force [X, Y, Z] in N, with the downwash blending of HB 15.2.
///
/// **Sign correction.** HB prints `(w_a + V_imr)`; with V_imr > 0 that gives the fuselage an
/// *upward* force in hover. The downwash is `V_imr - w_a`, so we use `(w_a - V_imr)`, which
/// gives a download of about 2 % of the weight at hover (xcell-model.md 1.9, "SIGN WARNING").
pub fn fuselage_force(p: &Params, vel_air: [f64; 3], v_imr: f64) -> [f64; 3] {
    let [ua, va, wa] = vel_air;
    let wz = wa - v_imr;
    let v_inf = (ua * ua + va * va + wz * wz).sqrt();
    let q = 0.5 * p.rho_kg_m3 * v_inf;
    [
        -q * p.s_x_fus_m2 * ua,
        -q * p.s_y_fus_m2 * va,
        -q * p.s_z_fus_m2 * wz,
    ]
}

/// Vertical fin side force Y_vf (HB 15.35-15.38), with the stall clamp.
/// `v_vf` = v_a - eps V_itr - l_tr r, `v_inf_tr` = sqrt(u_a^2 + w_tr^2).
pub fn fin_force(p: &Params, v_vf: f64, v_inf_tr: f64) -> f64 {
    let half_rho_s = 0.5 * p.rho_kg_m3 * p.s_vf_m2;
    let y = -half_rho_s * (p.cl_alpha_vf * v_inf_tr + v_vf.abs()) * v_vf;
    let limit = half_rho_s * (v_inf_tr * v_inf_tr + v_vf * v_vf);
    y.clamp(-limit, limit)
}

/// Horizontal stabilizer force Z_ht (HB 15.39-15.42), with the stall clamp.
///
/// **Sign correction.** As printed, a downward tail velocity (w_ht > 0, e.g. from q > 0)
/// gives +Z and a nose-up moment: pitch *anti*-damping, while HB says the stabilizer is
/// stabilising. We use Z_ht = -1/2 rho S (...) (xcell-model.md 1.9, "SIGN WARNING").
pub fn stabilizer_force(p: &Params, ua: f64, w_ht: f64) -> f64 {
    let half_rho_s = 0.5 * p.rho_kg_m3 * p.s_ht_m2;
    let z = -half_rho_s * (p.cl_alpha_ht * ua.abs() * w_ht + w_ht.abs() * w_ht);
    let limit = half_rho_s * (ua * ua + w_ht * w_ht);
    z.clamp(-limit, limit)
}
