//! Bearing sectors for the backup's first bound: which bearing columns a lookup at body
//! goal coordinates (x, y) can blend, found without an arctangent.
//!
//! The bilinear stencil (`GridSpec::stencil`) of a lookup at bearing b blends columns
//! m0 = floor((b + pi) / step) and m0 + 1. The sectors split the circle by the
//! *pseudo-angle* y / (|x| + |y|) (shifted to [-2, 2], monotone in atan2(y, x)), one
//! division instead of `fast_atan2`'s polynomial. Each sector lists the columns any
//! lookup in it can blend, one column wider on each side than exact (the arctangent's
//! error is < 2e-5 rad and the pseudo-angle rounds in f32), so the smallest M over a
//! sector's columns of the two distance rows a coast end falls between is an exact lower
//! bound on that end's interpolated min over p of M_p: the distance-row bound of
//! [`super::Sweeper::coast_bound`], tightened by bearing.

use std::f64::consts::PI;

/// Sectors per circle. Measured on the envelope robust table (72 bearings): see
/// [`super::Sweeper::coast_bound`].
pub(super) const SECTORS: usize = 64;

/// The bearing columns of every sector, for a grid of `n_bearing` columns.
#[derive(Clone, Debug)]
pub(super) struct Sectors {
    /// Per sector: the first column and how many follow it (wrapping at n_bearing).
    pub(super) cols: Vec<(usize, usize)>,
}

/// The pseudo-angle of (x, y) in [-2, 2], monotone in atan2(y, x) over (-pi, pi]; None at
/// the origin.
#[inline(always)]
fn pseudo_angle(x: f32, y: f32) -> Option<f32> {
    let den = x.abs() + y.abs();
    if den <= 0.0 {
        return None;
    }
    let p = y / den;
    Some(if x >= 0.0 {
        p
    } else if y >= 0.0 {
        2.0 - p
    } else {
        -2.0 - p
    })
}

/// The direction whose pseudo-angle is `pa` (inverse of [`pseudo_angle`]), in radians.
fn angle_of(pa: f64) -> f64 {
    let (x, y) = if pa.abs() <= 1.0 {
        (1.0 - pa.abs(), pa)
    } else if pa > 0.0 {
        let p = 2.0 - pa;
        (-(1.0 - p), p)
    } else {
        let p = -2.0 - pa;
        (-(1.0 - p.abs()), p)
    };
    y.atan2(x)
}

impl Sectors {
    pub(super) fn new(n_bearing: usize) -> Sectors {
        let step = 2.0 * PI / n_bearing as f64;
        // One column of margin each side: the bin test, the arctangent and the stencil's
        // bearing arithmetic all round.
        let margin = 1e-3;
        let col = |a: f64| ((a + PI) / step).floor() as i64;
        let cols = (0..SECTORS)
            .map(|s| {
                let lo = angle_of(-2.0 + 4.0 * s as f64 / SECTORS as f64);
                let mut hi = angle_of(-2.0 + 4.0 * (s + 1) as f64 / SECTORS as f64);
                if hi < lo {
                    hi += 2.0 * PI; // the last sector ends at +pi, atan2 may say -pi
                }
                let first = col(lo - margin) - 1;
                let last = col(hi + margin) + 2; // m0 + 1, and the margin
                let n = ((last - first + 1) as usize).min(n_bearing);
                (first.rem_euclid(n_bearing as i64) as usize, n)
            })
            .collect();
        Sectors { cols }
    }

    /// The sector of body goal coordinates (x, y); None at the origin (any column).
    #[inline(always)]
    pub(super) fn of(x: f32, y: f32) -> Option<usize> {
        let pa = pseudo_angle(x, y)?;
        Some((((pa + 2.0) * (SECTORS as f32 / 4.0)) as usize).min(SECTORS - 1))
    }

    /// Per distance row k (k and k + 1 blended) and sector: the smallest of `mins` (one
    /// value per node, rows of `nb`) over the sector's columns, into `out[k * SECTORS + s]`
    /// for k in 0..=last_row, mapped by `term(min, k)`.
    pub(super) fn fill_mins(
        &self,
        mins: &[f32],
        nb: usize,
        last_row: usize,
        term: impl Fn(f32, usize) -> f32,
        out: &mut [f32],
    ) {
        for k in 0..=last_row {
            for (s, &(first, n)) in self.cols.iter().enumerate() {
                let mut v = f32::INFINITY;
                for c in first..first + n {
                    let c = c % nb;
                    v = v.min(mins[k * nb + c]).min(mins[(k + 1) * nb + c]);
                }
                out[k * SECTORS + s] = term(v, k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use automaton::grid::GridSpec;
    use rand::{Rng, SeedableRng};

    /// Every lookup's stencil columns lie in its sector's columns.
    #[test]
    fn a_sector_holds_every_column_its_lookups_blend() {
        for nb in [8usize, 36, 72, 73] {
            let g = GridSpec::new(10.0, 0.5, nb, 1, 0.5, 3.0);
            let sectors = Sectors::new(nb);
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
            let mut probes: Vec<(f32, f32)> = (0..20000)
                .map(|_| (rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)))
                .collect();
            // Exactly on the axes, the diagonals and the grid's own bearings.
            for m in 0..nb {
                let (s, c) = g.bearing(m).sin_cos();
                probes.push((c as f32 * 3.0, s as f32 * 3.0));
            }
            probes.extend([
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (-1.0, -0.0),
            ]);
            probes.extend([(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]);
            for (x, y) in probes {
                let (st, _) = g.stencil_xy(x, y);
                let s = Sectors::of(x, y).unwrap();
                let (first, n) = sectors.cols[s];
                for &i in &st.idx {
                    let c = i as usize % nb;
                    let off = (c + nb - first) % nb;
                    assert!(
                        off < n,
                        "nb {nb}: ({x}, {y}) in sector {s} blends column {c}, not in {first}+{n}"
                    );
                }
            }
        }
        assert_eq!(Sectors::of(0.0, 0.0), None);
    }

    #[test]
    fn pseudo_angle_is_monotone_in_the_angle() {
        let mut last = -3.0f32;
        for i in 1..3600 {
            let a = -PI + i as f64 * (2.0 * PI / 3600.0);
            let pa = pseudo_angle(a.cos() as f32, a.sin() as f32).unwrap();
            assert!(pa > last, "at {a}: {pa} after {last}");
            assert!((angle_of(pa as f64) - a).abs() < 1e-5);
            last = pa;
        }
    }
}
