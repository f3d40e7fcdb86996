//! The state grid of the reduced problem: distance to the goal d in [0, D_max] (uniform
//! step dd) x relative bearing b in [-pi, pi) (periodic, n_b cells) x trim q, and the
//! bilinear interpolation used by the solver and the online policy.
//!
//! Beyond D_max the table is extended by `J(d) = J(D_max, b, q) + (d - D_max) / V_ext`,
//! with V_ext the fastest trim speed of the library: the time to close the extra distance
//! flying straight at top speed. It is exact when the optimal path from far away is a
//! straight dash at V_ext whose turn-in cost is already paid at D_max, and otherwise a
//! lower bound on the extra time (see ARCHITECTURE.md).

use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

use crate::frame::fast_atan2;

/// Value used for "not reachable (yet)" inside the solver: large and finite, so that
/// bilinear blending never produces NaN. Anything above `UNREACHABLE_ABOVE` is treated
/// as unreachable.
pub const BIG_S: f32 = 1.0e9;
pub const UNREACHABLE_ABOVE: f32 = 1.0e6;

/// Grid specification, stored in the table header.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    /// Distance step, m.
    pub dd_m: f64,
    /// Number of distance nodes: d_k = k dd, k = 0 .. n_d - 1.
    pub n_d: usize,
    /// Number of bearing cells: b_m = -pi + m 2pi/n_b.
    pub n_bearing: usize,
    /// Number of trims (outer dimension).
    pub n_trims: usize,
    /// Target radius, m: the goal is hover with d <= radius.
    pub radius_m: f64,
    /// Speed of the extension beyond D_max, m/s.
    pub v_ext_m_s: f64,
}

/// Where a query point falls: four node offsets inside one trim's slab, their weights
/// and the extension time to add.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stencil {
    pub idx: [u32; 4],
    pub w: [f32; 4],
    pub extra_s: f32,
}

impl GridSpec {
    pub fn new(
        d_max_m: f64,
        dd_m: f64,
        n_bearing: usize,
        n_trims: usize,
        radius_m: f64,
        v_ext_m_s: f64,
    ) -> Self {
        let n_d = (d_max_m / dd_m).round() as usize + 1;
        GridSpec {
            dd_m,
            n_d,
            n_bearing,
            n_trims,
            radius_m,
            v_ext_m_s,
        }
    }
    pub fn d_max_m(&self) -> f64 {
        (self.n_d - 1) as f64 * self.dd_m
    }
    pub fn bearing_step_rad(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.n_bearing as f64
    }
    /// Nodes per trim.
    pub fn slab(&self) -> usize {
        self.n_d * self.n_bearing
    }
    pub fn len(&self) -> usize {
        self.slab() * self.n_trims
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn distance(&self, k: usize) -> f64 {
        k as f64 * self.dd_m
    }
    pub fn bearing(&self, m: usize) -> f64 {
        -std::f64::consts::PI + m as f64 * self.bearing_step_rad()
    }
    /// Flat index of node (q, k, m).
    #[inline]
    pub fn index(&self, q: usize, k: usize, m: usize) -> usize {
        (q * self.n_d + k) * self.n_bearing + m
    }

    /// Distance of the first node outside the target radius.
    pub fn goal_edge_m(&self) -> f64 {
        ((self.radius_m / self.dd_m).floor() + 1.0) * self.dd_m
    }

    /// Distance of the last node inside the target radius.
    pub fn goal_inner_m(&self) -> f64 {
        (self.radius_m / self.dd_m).floor() * self.dd_m
    }

    /// Stencil for a lookup into a stationary trim (hover, turns on the spot). There J is
    /// discontinuous at d = radius: inside, at most one maneuver to hover that does not move
    /// the vehicle (0 in hover itself); outside, a whole maneuver sequence. Blending the two
    /// sides would make states just outside the target look almost free (and a state just
    /// inside look expensive), and the policy would then turn on the spot next to the goal
    /// for ever. So a query blends only the nodes on its own side of the radius: its distance
    /// is clamped to at most [`Self::goal_inner_m`] inside and at least
    /// [`Self::goal_edge_m`] outside. Moving trims are continuous across the radius (their
    /// maneuver to hover ends metres away) and use [`Self::stencil_xy`].
    #[inline]
    pub fn stencil_xy_same_side(&self, gx: f32, gy: f32) -> Stencil {
        let d = (gx * gx + gy * gy).sqrt();
        self.stencil(self.same_side_m(d), fast_atan2(gy, gx))
    }

    /// The stencil for a lookup into a trim: [`Self::stencil_xy_same_side`] when it is
    /// stationary, [`Self::stencil_xy`] otherwise. The one place that choice is made, for
    /// the solver and the online policy alike.
    #[inline]
    pub fn stencil_for(&self, stationary: bool, gx: f32, gy: f32) -> Stencil {
        if stationary {
            self.stencil_xy_same_side(gx, gy)
        } else {
            self.stencil_xy(gx, gy).0
        }
    }

    /// The distance [`Self::stencil_xy_same_side`] looks up for a query at `d_m`.
    #[inline]
    pub fn same_side_m(&self, d_m: f32) -> f32 {
        if d_m <= self.radius_m as f32 {
            d_m.min(self.goal_inner_m() as f32)
        } else {
            d_m.max(self.goal_edge_m() as f32)
        }
    }

    /// Interpolation stencil for a goal at body coordinates (gx forward, gy right).
    #[inline]
    pub fn stencil_xy(&self, gx: f32, gy: f32) -> (Stencil, f32) {
        let d = (gx * gx + gy * gy).sqrt();
        let b = fast_atan2(gy, gx);
        (self.stencil(d, b), d)
    }

    /// Interpolation stencil for distance `d_m` and bearing `b_rad` (any angle).
    #[inline]
    pub fn stencil(&self, d_m: f32, b_rad: f32) -> Stencil {
        let inv_dd = (1.0 / self.dd_m) as f32;
        let last = (self.n_d - 1) as f32;
        let mut fk = d_m * inv_dd;
        let mut extra_s = 0.0;
        if fk >= last {
            extra_s = (fk - last) * self.dd_m as f32 / self.v_ext_m_s as f32;
            fk = last - 1e-4;
        }
        let k0 = fk as usize; // fk >= 0
        let tk = fk - k0 as f32;
        let nb = self.n_bearing;
        let nbf = nb as f32;
        let mut fb = (b_rad + PI) * (nbf / (2.0 * PI));
        // Bring into [0, nb): one step covers any angle in [-3pi, 3pi).
        if fb < 0.0 {
            fb += nbf;
        } else if fb >= nbf {
            fb -= nbf;
        }
        // fb >= 0, so truncation is floor (and avoids an out-of-line floorf call).
        let mut m0 = fb as usize;
        let tb = fb - m0 as f32;
        if m0 >= nb {
            m0 -= nb; // fb rounded up to nb
        }
        let m1 = if m0 + 1 == nb { 0 } else { m0 + 1 };
        let r0 = k0 * nb;
        let r1 = r0 + nb;
        Stencil {
            idx: [
                (r0 + m0) as u32,
                (r0 + m1) as u32,
                (r1 + m0) as u32,
                (r1 + m1) as u32,
            ],
            w: [
                (1.0 - tk) * (1.0 - tb),
                (1.0 - tk) * tb,
                tk * (1.0 - tb),
                tk * tb,
            ],
            extra_s,
        }
    }
}

impl Stencil {
    /// Interpolates one trim's slab of values.
    #[inline]
    pub fn apply(&self, slab: &[f32]) -> f32 {
        let v = self.w[0] * slab[self.idx[0] as usize]
            + self.w[1] * slab[self.idx[1] as usize]
            + self.w[2] * slab[self.idx[2] as usize]
            + self.w[3] * slab[self.idx[3] as usize];
        v + self.extra_s
    }

    /// Interpolates value `j` of `n` interleaved values per node.
    #[inline]
    pub fn apply_strided(&self, values: &[f32], n: usize, j: usize) -> f32 {
        let v = self.w[0] * values[self.idx[0] as usize * n + j]
            + self.w[1] * values[self.idx[1] as usize * n + j]
            + self.w[2] * values[self.idx[2] as usize * n + j]
            + self.w[3] * values[self.idx[3] as usize * n + j];
        v + self.extra_s
    }

    /// Interpolates `n` interleaved values per node (node i holds `values[i*n .. i*n+n]`)
    /// into `out[..n]`.
    #[inline]
    pub fn apply_interleaved(&self, values: &[f32], n: usize, out: &mut [f32]) {
        let b = [
            self.idx[0] as usize * n,
            self.idx[1] as usize * n,
            self.idx[2] as usize * n,
            self.idx[3] as usize * n,
        ];
        for (j, o) in out[..n].iter_mut().enumerate() {
            *o = self.w[0] * values[b[0] + j]
                + self.w[1] * values[b[1] + j]
                + self.w[2] * values[b[2] + j]
                + self.w[3] * values[b[3] + j]
                + self.extra_s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_for_planes_and_periodic() {
        let g = GridSpec::new(10.0, 0.5, 36, 1, 0.5, 3.0);
        let mut slab = vec![0.0f32; g.slab()];
        for k in 0..g.n_d {
            for m in 0..g.n_bearing {
                slab[k * g.n_bearing + m] = 2.0 * g.distance(k) as f32 + (m % 2) as f32;
            }
        }
        let s = g.stencil(3.3, g.bearing(4) as f32);
        assert!((s.apply(&slab) - 6.6).abs() < 1e-4);
        // Bearing just below +pi wraps between the last and the first cell.
        let s = g.stencil(1.0, std::f32::consts::PI - 1e-3);
        assert_eq!(s.idx[0] as usize % 36, 35);
        assert_eq!(s.idx[1] as usize % 36, 0);
        // Beyond D_max: value at D_max plus distance / v_ext.
        let s = g.stencil(16.0, g.bearing(0) as f32);
        assert!(
            (s.apply(&slab) - (20.0 + 2.0)).abs() < 1e-3,
            "{}",
            s.apply(&slab)
        );
    }
}
