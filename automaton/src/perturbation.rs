//! Policy specification and the perturbation sets of the robust model (Eqs. 8-15).
//!
//! A policy is a set of perturbed versions of each trim (points i) and of each maneuver
//! (points j), each with a weight, and a risk aggregator over them:
//!
//! * `nominal` (Eq. 7): one point, the mean parameters.
//! * `robust`, expectation `paper` (Eq. 15): i, j in {-1, 0, +1}; point +-1 perturbs every
//!   component at once by +-eps (eps as printed, so a printed sign encodes which
//!   components deviate together). Weights alpha_ij = a_i b_j with
//!   a = `alpha_trim`, b = `alpha_maneuver`, each given for (-1, 0, +1).
//! * `robust`, expectation `axes` (beyond the paper): independent per-component
//!   perturbations as sigma points: the mean, plus +-eps on one component at a time
//!   (trims: u, v, r -> 7 points; maneuvers: T, dx, dy, dpsi -> 9 points). The mean keeps
//!   weight a_0; the "+" points share a_{+1} equally, the "-" points a_{-1}.
//! * risk `mean` takes the weighted average (the expectation of Eq. 14/15); risk `worst`
//!   (beyond the paper) takes the maximum over the points, a min-max backup.
//!
//! Product weights make the double sum of Eq. 15 separable, which the solver uses:
//! sum_ij a_i b_j f(i, j) = sum_i a_i (sum_j b_j f(i, j)).

use serde::{Deserialize, Serialize};

use crate::library::{Maneuver, Trim};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    Nominal,
    Robust,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Expectation {
    /// Eq. 15: nominal and the two joint extremes.
    Paper,
    /// Independent per-component sigma points.
    Axes,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Risk {
    /// Weighted average (expected time).
    Mean,
    /// Worst case over the perturbation points.
    Worst,
}

/// Everything that defines the backup, stored in the table header.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySpec {
    pub kind: PolicyKind,
    pub expectation: Expectation,
    pub risk: Risk,
    /// a_i for i = -1, 0, +1.
    pub alpha_trim: [f64; 3],
    /// b_j for j = -1, 0, +1.
    pub alpha_maneuver: [f64; 3],
}

/// Default weights: (1/4, 1/2, 1/4). The eps are *maximal* deviations, so each extreme
/// gets half the weight of the mean; this is the three-point rule that matches the
/// variance of a symmetric distribution whose extremes are at +-sqrt(2) sigma.
pub const DEFAULT_ALPHA: [f64; 3] = [0.25, 0.5, 0.25];

impl PolicySpec {
    pub fn nominal() -> Self {
        PolicySpec {
            kind: PolicyKind::Nominal,
            expectation: Expectation::Paper,
            risk: Risk::Mean,
            alpha_trim: [0.0, 1.0, 0.0],
            alpha_maneuver: [0.0, 1.0, 0.0],
        }
    }
    pub fn robust() -> Self {
        PolicySpec {
            kind: PolicyKind::Robust,
            expectation: Expectation::Paper,
            risk: Risk::Mean,
            alpha_trim: DEFAULT_ALPHA,
            alpha_maneuver: DEFAULT_ALPHA,
        }
    }

    /// Checks the weights: finite, non-negative, summing to 1.
    pub fn validate(&self) -> Result<(), String> {
        for (name, a) in [
            ("alpha_trim", self.alpha_trim),
            ("alpha_maneuver", self.alpha_maneuver),
        ] {
            if a.iter().any(|w| !w.is_finite() || *w < 0.0) {
                return Err(format!(
                    "{name}: weights must be finite and >= 0, got {a:?}"
                ));
            }
            let s: f64 = a.iter().sum();
            if (s - 1.0).abs() > 1e-9 {
                return Err(format!(
                    "{name}: weights must sum to 1, got {a:?} (sum {s})"
                ));
            }
        }
        Ok(())
    }

    /// The perturbed trims (offsets to add to u, v, r) with their weights.
    pub fn trim_points(&self, t: &Trim) -> Vec<(f64, [f64; 3])> {
        let e = [t.eps_u, t.eps_v, t.eps_r];
        self.points(self.alpha_trim, &e)
    }

    /// The perturbed maneuvers (offsets to add to T, dx, dy, dpsi in rad) with weights.
    pub fn maneuver_points(&self, m: &Maneuver) -> Vec<(f64, [f64; 4])> {
        let e = [
            m.eps_duration,
            m.eps_dx,
            m.eps_dy,
            m.eps_dpsi_deg.to_radians(),
        ];
        self.points(self.alpha_maneuver, &e)
    }

    fn points<const N: usize>(&self, a: [f64; 3], eps: &[f64; N]) -> Vec<(f64, [f64; N])> {
        if self.kind == PolicyKind::Nominal {
            return vec![(1.0, [0.0; N])];
        }
        let mut pts = vec![(a[1], [0.0; N])];
        match self.expectation {
            Expectation::Paper => {
                pts.push((a[0], eps.map(|e| -e)));
                pts.push((a[2], *eps));
            }
            Expectation::Axes => {
                for c in 0..N {
                    for (w, sign) in [(a[0], -1.0), (a[2], 1.0)] {
                        let mut off = [0.0; N];
                        off[c] = sign * eps[c];
                        pts.push((w / N as f64, off));
                    }
                }
            }
        }
        // For the worst case the weights do not matter, but a zero-weight point of the
        // mean is dropped so that it costs nothing.
        if self.risk == Risk::Mean {
            pts.retain(|(w, _)| *w > 0.0);
        }
        pts
    }
}

/// Folding values over perturbation points: weighted sum, or maximum.
#[derive(Clone, Copy, Debug)]
pub struct Aggregate(pub Risk);

impl Aggregate {
    #[inline]
    pub fn init(&self) -> f32 {
        match self.0 {
            Risk::Mean => 0.0,
            Risk::Worst => f32::NEG_INFINITY,
        }
    }
    #[inline]
    pub fn fold(&self, acc: f32, w: f32, x: f32) -> f32 {
        match self.0 {
            Risk::Mean => acc + w * x,
            Risk::Worst => acc.max(x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one_for_every_option() {
        let t = Trim {
            id: 1,
            description: String::new(),
            u_cmd: 1.0,
            v_cmd: 0.0,
            r_cmd: 0.0,
            u: 1.0,
            v: 0.0,
            r: 0.0,
            eps_u: 0.2,
            eps_v: 0.1,
            eps_r: 0.05,
        };
        for exp in [Expectation::Paper, Expectation::Axes] {
            let mut s = PolicySpec::robust();
            s.expectation = exp;
            let pts = s.trim_points(&t);
            let sum: f64 = pts.iter().map(|p| p.0).sum();
            assert!((sum - 1.0).abs() < 1e-12);
            assert_eq!(pts.len(), if exp == Expectation::Paper { 3 } else { 7 });
        }
        assert_eq!(PolicySpec::nominal().trim_points(&t).len(), 1);
        assert!(PolicySpec {
            alpha_trim: [0.5, 0.5, 0.5],
            ..PolicySpec::robust()
        }
        .validate()
        .is_err());
    }
}
