//! Seeded disturbances: steady wind, turbulence and parameter perturbations.
//!
//! Turbulence uses the first-order (Gauss-Markov) shaping filters of the Dryden model's
//! longitudinal form on each axis, with the MIL-F-8785C low-altitude scale lengths at the
//! reference height of 10 m: L_u = L_v = 67 m, L_w = 10 m (L_u = h/(0.177 + 0.000823 h)^1.2,
//! h in ft). The filters are discretised exactly for the step, and the turbulence is held
//! over an RK4 step. The correlation time is L/V with V the airspeed, floored at 1 m/s so a
//! hovering vehicle still sees gusts evolve.

use crate::params::Params;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Scale lengths (north/east share L_u; down uses L_w), m.
pub const L_HORIZONTAL_M: f64 = 67.0;
pub const L_VERTICAL_M: f64 = 10.0;

/// What disturbs the vehicle. All zero by default: the published model, undisturbed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DisturbanceConfig {
    /// Mean wind (air velocity) in NED, m/s.
    pub wind_ned_m_s: [f64; 3],
    /// Turbulence intensity (standard deviation per axis), m/s. 0 disables it.
    pub gust_sigma_m_s: f64,
    /// Relative parameter spread: mass, inertias, hub stiffness, cyclic gains and blade lift
    /// slope are each scaled by a uniform factor in [1 - s, 1 + s]. 0 disables it.
    pub param_spread: f64,
}

/// Turbulence generator (one per vehicle).
#[derive(Clone, Debug)]
pub struct Turbulence {
    sigma: f64,
    gust: Vector3<f64>,
    rng: Pcg64Mcg,
}

impl Turbulence {
    pub fn new(sigma_m_s: f64, seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7475_7262);
        let mut gust = Vector3::zeros();
        if sigma_m_s > 0.0 {
            for g in gust.iter_mut() {
                *g = sigma_m_s * rng.sample::<f64, _>(StandardNormal);
            }
        }
        Self {
            sigma: sigma_m_s,
            gust,
            rng,
        }
    }

    /// Advance by `dt` at airspeed `airspeed_m_s`; returns the gust velocity (NED, m/s).
    pub fn step(&mut self, airspeed_m_s: f64, dt: f64) -> Vector3<f64> {
        if self.sigma <= 0.0 {
            return Vector3::zeros();
        }
        let v = airspeed_m_s.max(1.0);
        let a_h = (-v * dt / L_HORIZONTAL_M).exp();
        let a_v = (-v * dt / L_VERTICAL_M).exp();
        for (i, g) in self.gust.iter_mut().enumerate() {
            let a = if i < 2 { a_h } else { a_v };
            let n: f64 = StandardNormal.sample(&mut self.rng);
            *g = a * *g + self.sigma * (1.0 - a * a).sqrt() * n;
        }
        self.gust
    }
}

/// Scale the parameters that matter most for the flight dynamics by independent uniform
/// factors in [1 - spread, 1 + spread] (seeded).
pub fn perturb_params(p: &Params, spread: f64, seed: u64) -> Params {
    if spread <= 0.0 {
        return p.clone();
    }
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7061_7261);
    let mut f = || 1.0 + spread * (2.0 * rng.random::<f64>() - 1.0);
    let mut q = p.clone();
    q.mass_kg *= f();
    q.ixx_kg_m2 *= f();
    q.iyy_kg_m2 *= f();
    q.izz_kg_m2 *= f();
    q.k_beta_nm_rad *= f();
    q.b_dlat_nom *= f();
    q.a_dlon_nom *= f();
    q.a_mr *= f();
    q
}
