//! A library's maneuvers refined by the flights that flew them (issue 24).
//!
//! Characterization flies each maneuver a few times from its start trim, settled; a
//! mission flies it from wherever the last maneuver left the vehicle. Every maneuver a
//! flight ran to its end is one more run of it: its displacement (dx, dy) over the
//! library's duration, in the heading frame at its start. On ArduPilot's trad-heli SITL
//! 144 recorded flights held 2125 such runs of 162 maneuvers. Their endpoints sat 0.2-0.9 m
//! from the one-run library's rows (the stop from 5 m/s ran 0.23 m longer on average over
//! 87 runs), and spread by 0.2-1.0 m, where a library of one run has every maximal
//! deviation at 0: the robust backup (Eq. 15) then has nothing to be robust against.
//!
//! The refined row: the mean of the library's row and the flown runs (the mean
//! displacement of Table 2), and as maximal deviation (the eps of Eq. 15) sqrt(2) times
//! the standard deviation, at most the largest deviation seen. That is the three-point
//! rule the default weights (1/4, 1/2, 1/4) stand for (`perturbation::DEFAULT_ALPHA`):
//! with many runs the largest deviation grows with their number, the spread does not.
//! eps_dy takes the sign of the (dx, dy) covariance, so the two perturbed points of Eq. 15
//! lie along the way the runs spread. Duration and heading change are the library's: a
//! flight runs a maneuver for its library duration and flies the course step it is told.
//! A maneuver flown fewer than [`MIN_FLOWN_RUNS`] times keeps its row, with the median
//! refined deviations when its own are 0 (unknown, not certain), so that the backup does
//! not prefer the maneuvers no flight tried.

use crate::library::{Library, LibraryError, Maneuver};
use crate::steady::round;
use std::path::Path;

/// Flown runs a maneuver needs for its row to be refined.
pub const MIN_FLOWN_RUNS: usize = 3;

/// One run of a maneuver as a flight flew it: its id and its (dx, dy), m, over the
/// library's duration, in the heading frame at its start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlownRun {
    pub maneuver_id: u32,
    pub dx_m: f64,
    pub dy_m: f64,
}

/// What [`refine`] changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Refinement {
    /// Maneuvers whose rows the runs refined.
    pub refined: usize,
    /// Maneuvers flown fewer than [`MIN_FLOWN_RUNS`] times, or never, kept.
    pub kept: usize,
    /// Runs used.
    pub runs: usize,
    /// The median refined (eps_dx, eps_dy), m: the deviations given to kept maneuvers
    /// whose own are 0.
    pub prior_eps_m: (f64, f64),
    /// Mean |refined - library| endpoint over the refined maneuvers, m.
    pub mean_shift_m: f64,
}

/// The row of `m` refined by its flown `(dx, dy)` runs (the module doc); None with fewer
/// than [`MIN_FLOWN_RUNS`].
pub fn refined_row(m: &Maneuver, flown: &[(f64, f64)]) -> Option<Maneuver> {
    if flown.len() < MIN_FLOWN_RUNS {
        return None;
    }
    let runs = || std::iter::once((m.dx, m.dy)).chain(flown.iter().copied());
    let n = (flown.len() + 1) as f64;
    let (sx, sy) = runs().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (mut vx, mut vy, mut cxy, mut ax, mut ay) = (0.0, 0.0, 0.0, 0.0f64, 0.0f64);
    for (x, y) in runs() {
        let (ex, ey) = (x - mx, y - my);
        vx += ex * ex;
        vy += ey * ey;
        cxy += ex * ey;
        ax = ax.max(ex.abs());
        ay = ay.max(ey.abs());
    }
    let eps = |var: f64, largest: f64| (2.0 * var / (n - 1.0)).sqrt().min(largest);
    let eps_dy = eps(vy, ay);
    Some(Maneuver {
        dx: round(mx, 3),
        dy: round(my, 3),
        eps_dx: round(eps(vx, ax), 3),
        eps_dy: round(if cxy < 0.0 { -eps_dy } else { eps_dy }, 3),
        ..m.clone()
    })
}

/// `lib` with every maneuver refined by `runs` ([`refined_row`]), and what changed. The
/// library's name gains `-flown`; `note` (how the runs were gathered) goes to its
/// `[meta] refined` key. `file` is where the refined library goes, named in its errors:
/// a run whose maneuver the library does not have, a refined library that fails its
/// checks.
pub fn refine(
    lib: &Library,
    runs: &[FlownRun],
    note: &str,
    file: &Path,
) -> Result<(Library, Refinement), LibraryError> {
    let mut by_maneuver: Vec<Vec<(f64, f64)>> = vec![Vec::new(); lib.maneuvers.len()];
    for r in runs {
        let p = lib
            .maneuver_index(r.maneuver_id)
            .ok_or_else(|| LibraryError::Entry {
                file: file.to_owned(),
                entry: format!("maneuver {}", r.maneuver_id),
                reason: "flown, but not in this library (was the flight flown with another?)"
                    .into(),
            })?;
        by_maneuver[p].push((r.dx_m, r.dy_m));
    }
    let rows: Vec<Option<Maneuver>> = lib
        .maneuvers
        .iter()
        .zip(&by_maneuver)
        .map(|(m, flown)| refined_row(m, flown))
        .collect();
    let refined = || rows.iter().flatten();
    let n_refined = refined().count();
    let prior_eps_m = (
        round(median(refined().map(|m| m.eps_dx.abs()).collect()), 3),
        round(median(refined().map(|m| m.eps_dy.abs()).collect()), 3),
    );
    let mut shift = 0.0;
    let mut maneuvers = Vec::with_capacity(lib.maneuvers.len());
    for (m, row) in lib.maneuvers.iter().zip(rows) {
        maneuvers.push(match row {
            Some(r) => {
                shift += (r.dx - m.dx).hypot(r.dy - m.dy);
                r
            }
            None => {
                let or_prior = |eps: f64, prior: f64| if eps == 0.0 { prior } else { eps };
                Maneuver {
                    eps_dx: or_prior(m.eps_dx, prior_eps_m.0),
                    eps_dy: or_prior(m.eps_dy, prior_eps_m.1),
                    ..m.clone()
                }
            }
        });
    }
    let mut meta = lib.meta.clone();
    meta.name = format!("{}-flown", meta.name);
    meta.extra
        .insert("refined".into(), toml::Value::String(note.to_owned()));
    let out = Library::from_parts(meta, lib.trims.clone(), maneuvers, file)?;
    Ok((
        out,
        Refinement {
            refined: n_refined,
            kept: lib.maneuvers.len() - n_refined,
            runs: runs.len(),
            prior_eps_m,
            mean_shift_m: if n_refined > 0 {
                shift / n_refined as f64
            } else {
                0.0
            },
        },
    ))
}

fn median(mut xs: Vec<f64>) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let k = xs.len() / 2;
    if xs.len() % 2 == 1 {
        xs[k]
    } else {
        0.5 * (xs[k - 1] + xs[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's sample rows (Tables 1-2), their maximal deviations set to 0: a library
    /// of one run each, as `ardupilot-heli-characterized` is.
    fn lib() -> Library {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/paper-samples.toml"
        );
        let paper = Library::load(path).unwrap();
        let one_run = paper
            .maneuvers
            .iter()
            .map(|m| Maneuver {
                eps_dx: 0.0,
                eps_dy: 0.0,
                ..m.clone()
            })
            .collect();
        Library::from_parts(paper.meta, paper.trims, one_run, Path::new(path)).unwrap()
    }

    fn run(id: u32, dx_m: f64, dy_m: f64) -> FlownRun {
        FlownRun {
            maneuver_id: id,
            dx_m,
            dy_m,
        }
    }

    #[test]
    fn a_stop_that_runs_long_in_flight_is_refined_to_what_was_flown() {
        // Maneuver 15, forward to hover: (1.24, -0.23) m in Table 2; flown 0.2-0.5 m longer.
        let lib = lib();
        let runs: Vec<FlownRun> = [1.5, 1.7, 1.6, 1.8, 1.5]
            .iter()
            .zip([-0.13, 0.07, -0.03, 0.17, -0.13])
            .map(|(&x, y)| run(15, x, y))
            .collect();
        let (out, what) = refine(&lib, &runs, "test", Path::new("t.toml")).unwrap();
        let p = lib.maneuver_index(15).unwrap();
        let (m, row) = (&out.maneuvers[p], &lib.maneuvers[p]);
        // The row's 1.24 m and the five runs: mean 1.557 m.
        assert!((m.dx - 1.557).abs() < 1e-3, "{m:?}");
        assert!(m.eps_dx > 0.1 && m.eps_dx <= 0.317, "{m:?}");
        // dx and dy grew together: the perturbed points go the same way in both.
        assert!(m.eps_dy > 0.0, "{m:?}");
        assert_eq!((m.duration, m.dpsi_deg), (row.duration, row.dpsi_deg));
        assert_eq!(
            (m.eps_duration, m.eps_dpsi_deg),
            (row.eps_duration, row.eps_dpsi_deg)
        );
        assert_eq!(what.refined, 1);
        assert_eq!((what.kept, what.runs), (lib.maneuvers.len() - 1, 5));
        assert_eq!(out.meta.name, "paper-samples-flown");
        // A maneuver no flight ran keeps its mean, with the refined spread as its
        // deviation instead of a certainty.
        let kept = &out.maneuvers[lib.maneuver_index(3).unwrap()];
        assert_eq!((kept.dx, kept.dy), (3.78, -0.30));
        assert_eq!((kept.eps_dx, kept.eps_dy), (m.eps_dx, m.eps_dy.abs()));
        // The refined library is a library: it round-trips through its file format.
        let again = Library::parse(&out.to_toml(), Path::new("t-flown.toml")).unwrap();
        assert_eq!(again.maneuvers, out.maneuvers);
    }

    #[test]
    fn too_few_runs_keep_the_row_and_an_unknown_maneuver_is_refused() {
        let m = &lib().maneuvers[0];
        assert_eq!(refined_row(m, &[(3.0, 0.0), (3.1, 0.0)]), None);
        let err = refine(&lib(), &[run(99, 1.0, 0.0)], "test", Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("maneuver 99") && err.contains("t.toml"),
            "{err}"
        );
    }

    #[test]
    fn anticorrelated_runs_give_a_negative_eps_dy() {
        let m = &lib().maneuvers[0];
        let (x, y) = (m.dx, m.dy);
        let runs = [
            (x, y - 0.2),
            (x - 0.4, y + 0.2),
            (x, y - 0.2),
            (x - 0.4, y + 0.2),
        ];
        let r = refined_row(m, &runs).unwrap();
        assert!(r.eps_dx > 0.0 && r.eps_dy < 0.0, "{r:?}");
    }
}
