//! The safety box and where each run starts in it.

use crate::guidance::Estimate;
use automaton::catalog::CatalogTrim;

/// Flight after a maneuver's step that its start point allows for, s: maneuvers settle
/// within a few seconds, and the rules then hold 1 s and look 0.5 s on.
pub(super) const MANEUVER_PATH_S: f64 = 8.0;

/// The box the campaign stays in: +/- `north_m`, +/- `east_m` around home, altitudes
/// between `alt_min_m` and `alt_max_m` above home.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyBox {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_min_m: f64,
    pub alt_max_m: f64,
}

/// Room kept between a run's nominal path and the box's walls, m.
pub(super) const BOX_MARGIN_M: f64 = 5.0;

impl std::str::FromStr for SafetyBox {
    type Err = String;
    /// `N_M,E_M,ALT_MIN_M,ALT_MAX_M`.
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("{s:?}: expected N_M,E_M,ALT_MIN_M,ALT_MAX_M (numbers)"))?;
        let [n, e, lo, hi] = v[..] else {
            return Err(format!(
                "{s:?}: expected 4 numbers N_M,E_M,ALT_MIN_M,ALT_MAX_M"
            ));
        };
        if !(v.iter().all(|x| x.is_finite()) && n > BOX_MARGIN_M && e > BOX_MARGIN_M) {
            return Err(format!(
                "{s:?}: the half-sizes must be finite and above {BOX_MARGIN_M} m"
            ));
        }
        if !(lo >= 2.0 && hi >= lo + 4.0) {
            return Err(format!(
                "{s:?}: the altitudes need ALT_MIN_M >= 2 and ALT_MAX_M >= ALT_MIN_M + 4"
            ));
        }
        Ok(SafetyBox {
            north_m: n,
            east_m: e,
            alt_min_m: lo,
            alt_max_m: hi,
        })
    }
}

impl SafetyBox {
    /// The farthest one point of the box is from another (its diagonal), m: how far a
    /// repositioning target may be from the vehicle.
    pub(super) fn diagonal_m(&self) -> f64 {
        2.0 * self.north_m.hypot(self.east_m)
    }

    pub(super) fn contains(&self, e: &Estimate) -> bool {
        e.north_m.abs() <= self.north_m
            && e.east_m.abs() <= self.east_m
            && (self.alt_min_m..=self.alt_max_m).contains(&e.alt_m)
    }
    pub(super) fn altitude_m(&self) -> f64 {
        0.5 * (self.alt_min_m + self.alt_max_m)
    }
}

/// The nominal path of a run from the origin heading north: the start command for
/// `settle_s`, then (the course stepping by `step_rad`) the end command for `rest_s`;
/// returns its bounding box (north min, north max, east min, east max).
fn path_bounds(
    a: &CatalogTrim,
    b: &CatalogTrim,
    step_rad: f64,
    settle_s: f64,
    rest_s: f64,
) -> [f64; 4] {
    let dt = 0.05;
    let (mut n, mut e, mut psi) = (0.0f64, 0.0f64, 0.0f64);
    let mut bb = [0.0f64; 4];
    let mut t = 0.0;
    let mut step_pending = step_rad;
    while t < settle_s + rest_s {
        let c = if t < settle_s { a } else { b };
        if t >= settle_s {
            psi += std::mem::take(&mut step_pending);
        }
        let (s, co) = psi.sin_cos();
        n += (co * c.u_cmd - s * c.v_cmd) * dt;
        e += (s * c.u_cmd + co * c.v_cmd) * dt;
        psi += c.r_cmd * dt;
        bb = [bb[0].min(n), bb[1].max(n), bb[2].min(e), bb[3].max(e)];
        t += dt;
    }
    bb
}

/// Where a run starts (north, east) so that its nominal path is centred on home, or why
/// it does not fit the box.
pub(super) fn start_point(
    a: &CatalogTrim,
    b: &CatalogTrim,
    step_rad: f64,
    settle_s: f64,
    rest_s: f64,
    bx: &SafetyBox,
) -> Result<(f64, f64), String> {
    let bb = path_bounds(a, b, step_rad, settle_s, rest_s);
    let (len_n, len_e) = (bb[1] - bb[0], bb[3] - bb[2]);
    if len_n > 2.0 * (bx.north_m - BOX_MARGIN_M) || len_e > 2.0 * (bx.east_m - BOX_MARGIN_M) {
        return Err(format!(
            "its nominal path spans {len_n:.0} m north and {len_e:.0} m east; the box gives \
             {:.0} x {:.0} m less {BOX_MARGIN_M} m margins",
            2.0 * bx.north_m,
            2.0 * bx.east_m
        ));
    }
    Ok((-0.5 * (bb[0] + bb[1]), -0.5 * (bb[2] + bb[3])))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trim(u: f64, r: f64) -> CatalogTrim {
        CatalogTrim {
            id: 1,
            description: String::new(),
            u_cmd: u,
            v_cmd: 0.0,
            r_cmd: r,
        }
    }

    #[test]
    fn the_box_parses_and_refuses_nonsense() {
        let b: SafetyBox = "60,40,5,30".parse().unwrap();
        assert_eq!(
            (b.north_m, b.east_m, b.alt_min_m, b.alt_max_m),
            (60.0, 40.0, 5.0, 30.0)
        );
        assert_eq!(b.altitude_m(), 17.5);
        for bad in [
            "60,40,5",
            "a,40,5,30",
            "60,40,30,5",
            "3,40,5,30",
            "60,NaN,5,30",
        ] {
            assert!(bad.parse::<SafetyBox>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_run_starts_so_that_its_path_is_centred_and_too_long_a_run_is_refused() {
        let b: SafetyBox = "60,60,5,30".parse().unwrap();
        // 3 m/s for 18 s: 54 m north, centred on home.
        let (n, e) = start_point(&trim(3.0, 0.0), &trim(3.0, 0.0), 0.0, 8.0, 10.0, &b).unwrap();
        assert!((n + 27.0).abs() < 0.3 && e.abs() < 1e-9, "{n} {e}");
        // 10 m/s for 18 s: 180 m does not fit 120 m less the margins.
        let why = start_point(&trim(10.0, 0.0), &trim(10.0, 0.0), 0.0, 8.0, 10.0, &b).unwrap_err();
        assert!(why.contains("180 m north"), "{why}");
        // A turn circles: 3 m/s at 1.2 rad/s stays within a 5 m circle.
        let (n, e) = start_point(&trim(3.0, 1.2), &trim(3.0, 1.2), 0.0, 8.0, 10.0, &b).unwrap();
        assert!(n.abs() < 5.0 && e.abs() < 5.0, "{n} {e}");
    }
}
