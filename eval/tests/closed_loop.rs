//! Closed-loop flights that once failed, replayed in-process (`ma-agent eval --trace SEED`
//! shows them decision by decision). Each must now reach hover inside the target radius.

use automaton::{Library, Policy, PolicySpec, SolverSettings};
use ma_eval::scenarios::{cases, closed_loop};

fn policy(lib: &Library, spec: PolicySpec) -> Policy {
    let grid = cost_tables::defaults::default_grid(lib, 0.5);
    let settings = SolverSettings::default();
    let t = cost_tables::cache::load_or_solve(lib, grid, spec, settings, || {}).unwrap();
    Policy::new(t, lib, 0.05).unwrap()
}

/// Random-set seeds where the vehicle turned on the spot until the 120 s timeout: seed 12
/// with format-1 tables (J blended across the target radius in the turns on the spot),
/// seeds 111, 128 and 165 with format-2 tables but without the round-trip guard
/// (hover -> turn on the spot -> hover, 0.16 s, repeated for ever).
#[test]
fn once_stuck_random_flights_reach_the_goal() {
    let lib = Library::load(cost_tables::defaults::default_library_path()).unwrap();
    let nominal = policy(&lib, PolicySpec::nominal());
    let robust = policy(&lib, PolicySpec::robust());
    let all = cases("random", &lib, 200).unwrap();
    for seed in [12u64, 111, 128, 165] {
        let case = &all[(seed - 1) as usize];
        for (name, p) in [("nominal", &nominal), ("robust", &robust)] {
            let (row, _) = closed_loop(case, &lib, Some(p), name, "random").unwrap();
            assert!(
                row.reached && row.final_error_m <= case.goal.radius_m + 0.05,
                "random seed {seed} {name}: {row:?}"
            );
        }
    }
}
