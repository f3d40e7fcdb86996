//! The steady-state rules of a characterization, one implementation for every campaign
//! (the in-process `xcell-sim characterize` and a campaign flown over a link): the paper
//! "records T_p as the time to reach steady state in the new trim" and keeps "the mean and
//! the maximal deviation" over many runs (paper-summary.md).
//!
//! Samples are (u, v, r): forward and right velocity in the heading frame at the step, m/s,
//! and the turn rate, rad/s, taken every `dt_s` seconds.
//! - A trim is measured by 1-s block means ([`BlockMeans`]); its maximal deviation is the
//!   largest distance of a block from the mean over all runs ([`mean_and_max_dev`]). The
//!   blocks of a run are steady ([`Rules::steady`]) when no two differ by more than twice
//!   the band's smallest half-width in u or v: a campaign over a link flies on until they
//!   are (a trim entered from another may take longer than the settling time to reach).
//! - A maneuver has settled ([`Settle`]) from the first sample after the command step from
//!   which the centred 1-s average of (u, v, r) stays for `hold_s` within the end trim's
//!   [`Band`] (its mean plus or minus max(tolerance, its maximal deviation)), and where
//!   the instantaneous sample is inside the band too (a centred average can enter the band
//!   before the vehicle does, for the fastest changes). The average is centred (decided
//!   half a second after the fact) so it adds no lag to T_p.
//! - A maneuver's row ([`maneuver_row`]): T_p is the mean settling time and eps_T its
//!   maximal deviation, as the paper records them. The displacement (dx, dy, dpsi) and
//!   its deviations are taken at that mean duration: each run's pose at its own T_p is
//!   referred to the mean T_p along the end trim's motion ([`refer_to`]). The agent
//!   executes a maneuver for exactly the library's T_p and then decides again, so the
//!   spread that matters to the plan is where the runs are at that time, not where each
//!   happened to be declared settled: a run that settles 1 s late at 10 m/s is 10 m
//!   further on when it is declared, and at the mean duration it is where the others are.

use crate::catalog::{CatalogManeuver, CatalogTrim};
use crate::frame::{coast, Pose};
use crate::library::{Maneuver, Trim};

/// Tolerances and the hold time of the rules (xcell-model.md 2.2: 0.1 m/s, 0.02 rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rules {
    /// How long the average must stay inside the band, s.
    pub hold_s: f64,
    /// Smallest half-width of the band for u and v, m/s.
    pub tol_uv_m_s: f64,
    /// Smallest half-width of the band for r, rad/s.
    pub tol_r_rad_s: f64,
}

impl Default for Rules {
    fn default() -> Self {
        Rules {
            hold_s: 1.0,
            tol_uv_m_s: 0.1,
            tol_r_rad_s: 0.02,
        }
    }
}

impl Rules {
    /// Whether a trim run's block means are steady: the spread of u and of v over them
    /// (max - min) at most twice `tol_uv_m_s`, and of r at most twice `tol_r_rad_s`.
    pub fn steady(&self, blocks: &[[f64; 3]]) -> bool {
        let tol = [self.tol_uv_m_s, self.tol_uv_m_s, self.tol_r_rad_s];
        (0..3).all(|k| {
            let (lo, hi) = blocks
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), b| {
                    (l.min(b[k]), h.max(b[k]))
                });
            blocks.is_empty() || hi - lo <= 2.0 * tol[k]
        })
    }
}

/// Where a maneuver ends: (u, v, r) within `half` of `mean`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    pub mean: [f64; 3],
    pub half: [f64; 3],
}

impl Band {
    /// The end trim's band: its measured mean, plus or minus max(tolerance, its deviation).
    pub fn of(trim: &Trim, rules: &Rules) -> Band {
        Band {
            mean: [trim.u, trim.v, trim.r],
            half: [
                trim.eps_u.max(rules.tol_uv_m_s),
                trim.eps_v.max(rules.tol_uv_m_s),
                trim.eps_r.max(rules.tol_r_rad_s),
            ],
        }
    }
}

/// 1-s block means of a sample stream.
#[derive(Clone, Debug)]
pub struct BlockMeans {
    per_block: usize,
    acc: [f64; 3],
    n: usize,
    blocks: Vec<[f64; 3]>,
}

impl BlockMeans {
    pub fn new(dt_s: f64) -> BlockMeans {
        BlockMeans {
            per_block: (1.0 / dt_s).round().max(1.0) as usize,
            acc: [0.0; 3],
            n: 0,
            blocks: Vec::new(),
        }
    }

    pub fn push(&mut self, s: [f64; 3]) {
        for (a, x) in self.acc.iter_mut().zip(s) {
            *a += x / self.per_block as f64;
        }
        self.n += 1;
        if self.n == self.per_block {
            self.blocks.push(self.acc);
            self.acc = [0.0; 3];
            self.n = 0;
        }
    }

    /// The complete blocks so far (a partial last block is left out).
    pub fn blocks(&self) -> &[[f64; 3]] {
        &self.blocks
    }
}

/// Online settling detector for one maneuver run (see the module doc). Feed it the sample
/// after every step from the command step on; it answers with the entry sample once the
/// hold is complete: T_p is `(entry + 1) dt`.
#[derive(Clone, Debug)]
pub struct Settle {
    band: Band,
    /// Half the 1-s averaging window, and the hold, in samples.
    half: usize,
    hold: usize,
    /// Prefix sums of the samples (one more entry than samples) and the samples.
    sums: Vec<[f64; 3]>,
    now: Vec<[f64; 3]>,
    entered: Option<usize>,
    /// The last sample index decided (the centre of the last complete average).
    decided: Option<usize>,
}

impl Settle {
    /// `capacity`: the most samples the run may take (preallocated).
    pub fn new(band: Band, dt_s: f64, rules: &Rules, capacity: usize) -> Settle {
        let mut sums = Vec::with_capacity(capacity + 1);
        sums.push([0.0; 3]);
        Settle {
            band,
            half: (0.5 / dt_s).round() as usize,
            hold: (rules.hold_s / dt_s).round() as usize,
            sums,
            now: Vec::with_capacity(capacity),
            entered: None,
            decided: None,
        }
    }

    /// Samples that must follow the last useful one for it to be decided: half the
    /// averaging window plus the hold.
    pub fn lookahead(&self) -> usize {
        self.half + self.hold
    }

    /// Feed the next sample; Some(entry index) once settled.
    pub fn push(&mut self, s: [f64; 3]) -> Option<usize> {
        let k = self.now.len();
        self.now.push(s);
        let last = self.sums[k];
        self.sums
            .push([last[0] + s[0], last[1] + s[1], last[2] + s[2]]);
        if k < self.half {
            return None;
        }
        let j = k - self.half;
        self.decided = Some(j);
        let lo = j.saturating_sub(self.half);
        let n = (k + 1 - lo) as f64;
        let (mean, half) = (self.band.mean, self.band.half);
        let inside = (0..3)
            .all(|c| ((self.sums[k + 1][c] - self.sums[lo][c]) / n - mean[c]).abs() <= half[c]);
        let inside_now = (0..3).all(|c| (self.now[j][c] - mean[c]).abs() <= half[c]);
        match (inside, self.entered) {
            (true, None) if inside_now => self.entered = Some(j),
            (false, Some(_)) => self.entered = None,
            _ => {}
        }
        match self.entered {
            Some(e) if j - e >= self.hold => Some(e),
            _ => None,
        }
    }

    /// True when no entry is pending and the decided samples reach `max_samples`: the run
    /// did not settle in time.
    pub fn gave_up(&self, max_samples: usize) -> bool {
        self.entered.is_none() && self.decided.is_some_and(|j| j >= max_samples)
    }
}

/// Mean and signed maximal deviation of each column (the sign of the largest deviation,
/// as the paper prints it).
pub fn mean_and_max_dev<const N: usize>(rows: &[[f64; N]]) -> ([f64; N], [f64; N]) {
    let n = rows.len() as f64;
    let mut mean = [0.0; N];
    for r in rows {
        for c in 0..N {
            mean[c] += r[c] / n;
        }
    }
    let mut dev = [0.0f64; N];
    for r in rows {
        for c in 0..N {
            let d = r[c] - mean[c];
            if d.abs() > dev[c].abs() {
                dev[c] = d;
            }
        }
    }
    (mean, dev)
}

/// `x` rounded to `digits` decimals (the library files' precision).
pub(crate) fn round(x: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (x * k).round() / k
}

/// A trim's library row from the 1-s block means of all its runs: the means, and the
/// maximal deviations as magnitudes (rounded to mm/s and 0.1 mrad/s).
pub fn trim_row(ct: &CatalogTrim, blocks: &[[f64; 3]]) -> Trim {
    let (mean, dev) = mean_and_max_dev(blocks);
    Trim {
        id: ct.id,
        description: ct.description.clone(),
        u_cmd: ct.u_cmd,
        v_cmd: ct.v_cmd,
        r_cmd: ct.r_cmd,
        u: round(mean[0], 3),
        v: round(mean[1], 3),
        r: round(mean[2], 4),
        eps_u: round(dev[0].abs(), 3),
        eps_v: round(dev[1].abs(), 3),
        eps_r: round(dev[2].abs(), 4),
    }
}

/// A run's pose `[T_p, dx, dy, dpsi]` referred to the time `t_s` along the end trim: the
/// run is settled in `end` from its T_p on (and converging into it just before), so its
/// pose at `t_s` is its pose at T_p moved by the end trim's coasting (Eqs. 1-3) for
/// `t_s - T_p`, backwards when negative. Returns `[t_s, dx, dy, dpsi]`.
pub fn refer_to(run: [f64; 4], t_s: f64, end: &Trim) -> [f64; 4] {
    let at = Pose::new(run[1], run[2], run[3]);
    let p = at.apply(&coast(end.u, end.v, end.r, t_s - run[0]));
    // Pose::apply wraps the heading; keep the run's turns beyond half a revolution.
    let dpsi = run[3] + end.r * (t_s - run[0]);
    [t_s, p.north_m, p.east_m, dpsi]
}

/// A maneuver's library row from its runs' (T_p s, dx m, dy m, dpsi rad) (see the module
/// doc): T_p the mean settling time and eps_T its signed maximal deviation; dx, dy, dpsi
/// and their deviations at the mean T_p ([`refer_to`] along `end`, the end trim's row).
/// The library format requires |eps_duration| < duration (a maneuver cannot take negative
/// time), and the spread can exceed that for the shortest entries: the duration is at
/// least `min_duration_s` and its deviation is clamped to 0.95 of it.
pub fn maneuver_row(
    cm: &CatalogManeuver,
    runs: &[[f64; 4]],
    end: &Trim,
    min_duration_s: f64,
) -> Maneuver {
    // The same sum as `mean_and_max_dev`, so the rounded duration is unchanged.
    let n = runs.len() as f64;
    let mean_t: f64 = runs.iter().map(|r| r[0] / n).sum();
    let duration = round(mean_t.max(min_duration_s), 3);
    let referred: Vec<[f64; 4]> = runs
        .iter()
        .map(|&r| {
            let p = refer_to(r, duration, end);
            [r[0], p[1], p[2], p[3]]
        })
        .collect();
    let (mean, dev) = mean_and_max_dev(&referred);
    let eps_duration = round(dev[0].clamp(-0.95 * duration, 0.95 * duration), 3);
    Maneuver {
        id: cm.id,
        description: cm.description.clone(),
        from: cm.from,
        to: cm.to,
        duration,
        dx: round(mean[1], 3),
        dy: round(mean[2], 3),
        dpsi_deg: round(mean[3].to_degrees(), 2),
        eps_duration,
        eps_dx: round(dev[1], 3),
        eps_dy: round(dev[2], 3),
        eps_dpsi_deg: round(dev[3].to_degrees(), 2),
        course_step_deg: cm.course_step_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band() -> Band {
        Band {
            mean: [3.0, 0.0, 0.0],
            half: [0.1, 0.1, 0.02],
        }
    }

    #[test]
    fn block_means_still_converging_are_not_steady() {
        let rules = Rules {
            tol_uv_m_s: 0.3,
            ..Rules::default()
        };
        // The blocks of ArduPilot's right turn at 3 m/s entered from a left turn, 4 s on.
        let late = [
            [-0.06, -1.38, 0.66],
            [1.53, -0.71, 0.66],
            [2.71, -1.16, 0.66],
        ];
        assert!(!rules.steady(&late));
        assert!(rules.steady(&late[2..]));
        let settled = [
            [2.87, -1.26, 0.66],
            [2.93, -0.99, 0.66],
            [3.11, -0.98, 0.66],
        ];
        assert!(rules.steady(&settled));
        // At the X-Cell's 0.1 m/s, 0.3 m/s of spread is not steady.
        assert!(!Rules::default().steady(&settled));
        assert!(rules.steady(&[]));
    }

    #[test]
    fn a_step_settles_at_its_entry_after_the_hold() {
        // 100 Hz; u ramps from 0 to 3 m/s over 1 s, then holds.
        let dt = 0.01;
        let mut s = Settle::new(band(), dt, &Rules::default(), 1000);
        let mut got = None;
        for k in 0..1000 {
            let t = (k + 1) as f64 * dt;
            if let Some(e) = s.push([(3.0 * t).min(3.0), 0.0, 0.0]) {
                got = Some(e);
                break;
            }
        }
        let e = got.expect("settles");
        // The instantaneous value enters the band at u = 2.9 (t = 0.967 s); the centred
        // 1-s average only at t = 1.25 s, when the ramp's part of its window (0.75-1 s)
        // costs it 3 x 0.25^2 / 2 = 0.094 m/s, inside the 0.1 m/s band.
        let t_p = (e + 1) as f64 * dt;
        assert!((1.24..1.27).contains(&t_p), "{t_p}");
    }

    #[test]
    fn a_run_that_never_enters_gives_up() {
        let dt = 0.01;
        let mut s = Settle::new(band(), dt, &Rules::default(), 400);
        for _ in 0..400 {
            assert_eq!(s.push([2.0, 0.0, 0.0]), None);
        }
        assert!(s.gave_up(300));
        assert!(!s.gave_up(400));
    }

    #[test]
    fn leaving_the_band_restarts_the_hold() {
        let dt = 0.01;
        let mut s = Settle::new(band(), dt, &Rules::default(), 1000);
        // Inside for 0.8 s, a 0.3 s excursion, then inside: the hold counts from the return.
        let mut got = None;
        for k in 0..1000 {
            let t = k as f64 * dt;
            let u = if (0.8..1.1).contains(&t) { 3.5 } else { 3.0 };
            if let Some(e) = s.push([u, 0.0, 0.0]) {
                got = Some(e);
                break;
            }
        }
        let t_p = (got.expect("settles") + 1) as f64 * dt;
        assert!(t_p > 1.1, "{t_p}");
    }

    fn trim(u: f64, r: f64) -> Trim {
        Trim {
            id: 2,
            description: "end".into(),
            u_cmd: u,
            v_cmd: 0.0,
            r_cmd: r,
            u,
            v: 0.0,
            r,
            eps_u: 0.05,
            eps_v: 0.05,
            eps_r: 0.01,
        }
    }

    #[test]
    fn a_late_settle_is_not_a_displacement_error() {
        // Two runs of an acceleration to 10 m/s that reach the same place at the same
        // time, one declared settled 1 s later (and 10 m further on): at the mean
        // duration they coincide, so the row's displacement spread is zero while the
        // duration keeps its spread.
        let cm = CatalogManeuver {
            id: 1,
            description: "to 10 m/s".into(),
            from: 1,
            to: 2,
            course_step_deg: 0.0,
        };
        let end = trim(10.0, 0.0);
        let row = maneuver_row(
            &cm,
            &[[2.0, 15.0, 0.0, 0.0], [3.0, 25.0, 0.0, 0.0]],
            &end,
            0.01,
        );
        assert_eq!(row.duration, 2.5);
        assert_eq!(row.dx, 20.0);
        assert_eq!(row.eps_dx, 0.0);
        assert_eq!(row.eps_duration.abs(), 0.5);
        // A real spread of position stays.
        let row = maneuver_row(
            &cm,
            &[[2.5, 18.0, 0.0, 0.0], [2.5, 22.0, 0.0, 0.0]],
            &end,
            0.01,
        );
        assert_eq!((row.dx, row.eps_dx.abs()), (20.0, 2.0));
    }

    #[test]
    fn referring_along_a_turn_follows_the_arc() {
        // Settled in a 0.5 rad/s turn at 4 m/s: 1 s more of it is the trim's arc.
        let end = trim(4.0, 0.5);
        let p = refer_to([1.0, 0.0, 0.0, 0.0], 2.0, &end);
        let m = coast(4.0, 0.0, 0.5, 1.0);
        assert!((p[1] - m.dx_m).abs() < 1e-12 && (p[2] - m.dy_m).abs() < 1e-12);
        assert!((p[3] - 0.5).abs() < 1e-12);
        // and back again
        let q = refer_to(p, 1.0, &end);
        assert!(q[1].abs() < 1e-9 && q[2].abs() < 1e-9 && q[3].abs() < 1e-12);
    }

    #[test]
    fn block_means_and_deviation() {
        let mut b = BlockMeans::new(0.5);
        for x in [1.0, 3.0, 2.0, 2.0, 5.0] {
            b.push([x, 0.0, 0.0]);
        }
        assert_eq!(b.blocks(), &[[2.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
        let (m, d) = mean_and_max_dev(&[[1.0], [2.0], [6.0]]);
        assert_eq!((m[0], d[0]), (3.0, 3.0));
    }
}
