//! The paper's findings for a scenario's rows: paired tests per seed.

use super::{stats, Row, MAX_FLIGHT_S};
use std::fmt::Write;

/// Per seed, the value of `f` for one policy and mode, in seed order.
fn per_seed(rows: &[Row], policy: &str, mode: &str, f: impl Fn(&Row) -> f64) -> Vec<f64> {
    let mut v: Vec<(u64, f64)> = rows
        .iter()
        .filter(|r| r.policy == policy && r.mode == mode)
        .map(|r| (r.seed, f(r)))
        .collect();
    v.sort_by_key(|x| x.0);
    v.into_iter().map(|x| x.1).collect()
}

/// The paper's three findings, each a one-sided paired Wilcoxon signed-rank test over the
/// seeds at the 5 % level, with the mean difference and its bootstrap 95 % interval.
pub(super) fn findings(scenario: &str, rows: &[Row]) -> String {
    use crate::stats::{mean_difference_ci, wilcoxon};
    let arrival = |r: &Row| {
        if r.reached {
            r.arrival_time_s
        } else {
            MAX_FLIGHT_S
        }
    };
    let tests: [(&str, Vec<f64>, Vec<f64>); 5] = [
        (
            "1. open loop, the robust plan stays closer to its goal: miss distance robust < nominal (m)",
            per_seed(rows, "robust", "open_loop", |r| r.final_error_m),
            per_seed(rows, "nominal", "open_loop", |r| r.final_error_m),
        ),
        (
            "2a. closed loop, robust arrives sooner: flown time robust < nominal (s; unreached = 120 s)",
            per_seed(rows, "robust", "closed_loop", arrival),
            per_seed(rows, "nominal", "closed_loop", arrival),
        ),
        (
            "2b. closed loop, robust predicts its arrival better: abs(predicted - flown) robust < nominal (s; reached flights)",
            per_seed(rows, "robust", "closed_loop", |r| {
                (r.predicted_time_s - r.arrival_time_s).abs()
            }),
            per_seed(rows, "nominal", "closed_loop", |r| {
                (r.predicted_time_s - r.arrival_time_s).abs()
            }),
        ),
        (
            "3. nominal bounces around the target, robust less: target entries robust < nominal",
            per_seed(rows, "robust", "closed_loop", |r| r.reentries as f64),
            per_seed(rows, "nominal", "closed_loop", |r| r.reentries as f64),
        ),
        (
            "3b. nominal bounces more often: flights entering the target more than once, robust < nominal \
             (on 0/1 outcomes the test is the sign test, i.e. McNemar's test on the discordant seeds)",
            per_seed(rows, "robust", "closed_loop", |r| f64::from(u8::from(r.reentries >= 2))),
            per_seed(rows, "nominal", "closed_loop", |r| f64::from(u8::from(r.reentries >= 2))),
        ),
    ];
    let mut md = String::from(
        "\n## The paper's findings\n\nEach: one-sided Wilcoxon signed-rank test on the per-seed differences \
         (flights paired by seed: same disturbances), normal approximation with tie correction, zero \
         differences dropped; the finding holds at 95 % confidence when p < 0.05. Mean difference with a \
         bootstrap 95 % interval (2,000 resamples, seed 1). A flight that did not reach the goal counts as \
         unreached in the prediction error (left out) and as 120 s in the flown time.\n\n\
         | finding | mean difference [95 % CI] | pairs | z | p | verdict |\n|---|---|---|---|---|---|\n",
    );
    for (label, a, b) in &tests {
        let t = wilcoxon(a, b);
        let (m, lo, hi) = mean_difference_ci(a, b, 2000, 1);
        let p = t.p_less;
        let verdict = if p < 0.05 {
            "holds".to_string()
        } else if t.p_greater < 0.05 {
            format!(
                "does not hold: the opposite holds (p = {:.2e})",
                t.p_greater
            )
        } else {
            "not shown (no significant difference)".to_string()
        };
        let _ = writeln!(
            md,
            "| {label} | {m:+.2} [{lo:+.2}, {hi:+.2}] | {} | {:.2} | {p:.2e} | {verdict} |",
            t.n, t.z
        );
    }
    // Evidence for the findings that do not hold, measured on the same rows.
    let planned_n = per_seed(rows, "nominal", "planned", |r| r.arrival_time_s);
    let planned_r = per_seed(rows, "robust", "planned", |r| r.arrival_time_s);
    let same_plan = planned_n
        .iter()
        .zip(&planned_r)
        .filter(|(a, b)| (*a - *b).abs() < 1e-6)
        .count();
    let mean = |v: &[f64]| stats(v).0;
    let _ = writeln!(
        md,
        "\nEvidence behind the verdicts: the two tables made the same plan for {same_plan}/{} seeds \
         (finding 1 cannot differ there); mean open-loop miss nominal {:.2} m, robust {:.2} m; mean \
         abs(predicted - flown) nominal {:.2} s, robust {:.2} s. A finding \"not shown\" means the \
         difference is within the seed-to-seed spread at this number of seeds; the interval column \
         gives its size.",
        planned_n.len(),
        mean(&tests[0].2),
        mean(&tests[0].1),
        mean(&tests[2].2),
        mean(&tests[2].1),
    );
    // Finding 3b's 0/1 outcomes: flights that entered the target more than once.
    let count = |v: &[f64]| v.iter().filter(|&&x| x > 0.0).count();
    let (bn, br, n) = (count(&tests[4].2), count(&tests[4].1), tests[4].2.len());
    let _ = writeln!(
        md,
        "\nFlights that entered the target more than once (\"bouncing\"): nominal {bn}/{n}, robust {br}/{n}. \
         Scenario `{scenario}`."
    );
    md
}
