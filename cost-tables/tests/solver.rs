//! Properties of the value iteration: an analytic case, mirror symmetry, robust = nominal
//! when nothing is uncertain, plan = table value, thread-count determinism, and the
//! paper example.
use std::path::Path;

use automaton::plan::{plan, Goal};
use automaton::{CostTable, GridSpec, Library, Policy, PolicySpec, Pose, SolverSettings};
use cost_tables::{defaults, solve};

fn build(lib: &Library, grid: GridSpec, policy: PolicySpec) -> CostTable {
    let (t, stats) = solve(lib, grid, policy, SolverSettings::default(), &mut |_, _| {}).unwrap();
    assert!(stats.converged, "{stats:?}");
    t
}

fn default_lib() -> Library {
    Library::load(defaults::default_library_path()).unwrap()
}

/// A library with hover and one forward trim at 2 m/s, no uncertainty: from hover with the
/// goal dead ahead the optimum is accelerate (1 s, 1 m), coast, stop (1 s, 1 m), so
/// J = 2 + (d - R - 2) / 2; from the forward trim J = 1 + (d - R - 1) / 2.
const LINE: &str = r#"
[meta]
name = "line"
complete = true
[[trim]]
id = 1
u_cmd = 0.0
v_cmd = 0.0
r_cmd = 0.0
u = 0.0
v = 0.0
r = 0.0
eps_u = 0.0
eps_v = 0.0
eps_r = 0.0
[[trim]]
id = 2
u_cmd = 2.0
v_cmd = 0.0
r_cmd = 0.0
u = 2.0
v = 0.0
r = 0.0
eps_u = 0.0
eps_v = 0.0
eps_r = 0.0
[[maneuver]]
id = 1
from = 1
to = 2
duration = 1.0
dx = 1.0
dy = 0.0
dpsi_deg = 0.0
eps_duration = 0.0
eps_dx = 0.0
eps_dy = 0.0
eps_dpsi_deg = 0.0
[[maneuver]]
id = 2
from = 2
to = 1
duration = 1.0
dx = 1.0
dy = 0.0
dpsi_deg = 0.0
eps_duration = 0.0
eps_dx = 0.0
eps_dy = 0.0
eps_dpsi_deg = 0.0
"#;

#[test]
fn analytic_straight_line_case() {
    let lib = Library::parse(LINE, Path::new("line.toml")).unwrap();
    let (dd, r) = (0.25, 0.5);
    let grid = GridSpec::new(30.0, dd, 36, 2, r, 2.0);
    let t = build(&lib, grid, PolicySpec::nominal());
    // Stated grid error: one coasting sample (2 cells at 2 m/s = 0.25 s) plus one cell of
    // travel (0.125 s); the table can only be late, never early.
    let bound = 2.0 * dd / 2.0 + dd / 2.0;
    let b0 = grid.n_bearing / 2; // bearing 0
    for d in [4.0, 7.5, 12.0, 20.0, 29.0] {
        let k = (d / dd) as usize;
        let d = grid.distance(k);
        let from_hover = 2.0 + (d - r - 2.0) / 2.0;
        let from_fwd = 1.0 + (d - r - 1.0) / 2.0;
        let jh = t.values[grid.index(0, k, b0)] as f64;
        let jf = t.values[grid.index(1, k, b0)] as f64;
        assert!(
            jh >= from_hover - 1e-4 && jh <= from_hover + bound,
            "hover d={d}: {jh} vs {from_hover}"
        );
        assert!(
            jf >= from_fwd - 1e-4 && jf <= from_fwd + bound,
            "forward d={d}: {jf} vs {from_fwd}"
        );
    }
    // With no way to turn, a goal behind is unreachable.
    assert!(t.values[grid.index(0, 40, 0)] > 1e6);
}

#[test]
fn mirrored_library_mirrors_the_table() {
    let lib = default_lib();
    let grid = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    for policy in [PolicySpec::nominal(), PolicySpec::robust()] {
        let a = build(&lib, grid, policy);
        let b = build(&lib.mirrored(), grid, policy);
        let nb = grid.n_bearing;
        let mut worst = 0.0f32;
        for q in 0..grid.n_trims {
            for k in 0..grid.n_d {
                for m in 0..nb {
                    let x = a.values[grid.index(q, k, m)];
                    let y = b.values[grid.index(q, k, (nb - m) % nb)];
                    worst = worst.max((x - y).abs());
                }
            }
        }
        assert!(
            worst < 1e-3,
            "{:?}: J(d, b) vs mirrored J(d, -b) differ by {worst} s",
            policy.kind
        );
    }
}

#[test]
fn robust_with_zero_eps_equals_nominal() {
    let mut lib = default_lib();
    for t in &mut lib.trims {
        (t.eps_u, t.eps_v, t.eps_r) = (0.0, 0.0, 0.0);
    }
    for m in &mut lib.maneuvers {
        (m.eps_duration, m.eps_dx, m.eps_dy, m.eps_dpsi_deg) = (0.0, 0.0, 0.0, 0.0);
    }
    let grid = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let n = build(&lib, grid, PolicySpec::nominal());
    for spec in [
        PolicySpec::robust(),
        PolicySpec {
            expectation: automaton::Expectation::Axes,
            ..PolicySpec::robust()
        },
        PolicySpec {
            risk: automaton::Risk::Worst,
            ..PolicySpec::robust()
        },
    ] {
        let r = build(&lib, grid, spec);
        // Both tables stop within the solver's tolerance (1 ms) of the same fixed point,
        // by different paths (other sweeps, evaluations, float fold orders).
        let worst = n
            .values
            .iter()
            .zip(&r.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 2e-3, "{spec:?}: largest difference {worst} s");
    }
}

#[test]
fn same_bytes_for_one_and_two_threads() {
    let lib = default_lib();
    let grid = GridSpec::new(10.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let run = |n| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| build(&lib, grid, PolicySpec::robust()))
            .to_bytes()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn worst_case_is_slower_than_expected_and_uncertainty_costs_time() {
    let lib = default_lib();
    let grid = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let n = build(&lib, grid, PolicySpec::nominal());
    let r = build(&lib, grid, PolicySpec::robust());
    let w = build(
        &lib,
        grid,
        PolicySpec {
            risk: automaton::Risk::Worst,
            ..PolicySpec::robust()
        },
    );
    let mean =
        |t: &CostTable| t.values.iter().map(|&v| v as f64).sum::<f64>() / t.values.len() as f64;
    assert!(
        mean(&n) < mean(&r) && mean(&r) < mean(&w),
        "{} {} {}",
        mean(&n),
        mean(&r),
        mean(&w)
    );
}

/// The paper example on the default grid: both plans reach hover within 0.5 m, the robust
/// plan is slower, and the nominal plan's duration equals the nominal table's value at
/// the start within the grid error. Also random starts (seeded).
#[test]
fn paper_example_and_plan_matches_table() {
    let lib = default_lib();
    let grid = defaults::default_grid(&lib, 0.5);
    let nominal = Policy::new(build(&lib, grid, PolicySpec::nominal()), &lib, 0.01).unwrap();
    let robust = Policy::new(build(&lib, grid, PolicySpec::robust()), &lib, 0.01).unwrap();
    let goal = Goal {
        north_m: 5.1,
        east_m: 24.9,
        radius_m: 0.5,
    };
    let trim4 = lib.trim_index(4).unwrap();
    let start = Pose::new(0.0, 0.0, 0.0);
    let pn = plan(&nominal, &lib, start, trim4, goal, 120.0);
    let pr = plan(&robust, &lib, start, trim4, goal, 120.0);
    for p in [&pn, &pr] {
        let err = (p.final_pose.north_m - goal.north_m).hypot(p.final_pose.east_m - goal.east_m);
        assert!(
            p.reached && p.final_trim == lib.hover && err <= 0.5,
            "{p:?}"
        );
    }
    assert!(
        pr.predicted_time_s > pn.predicted_time_s,
        "robust {} vs nominal {}",
        pr.predicted_time_s,
        pn.predicted_time_s
    );
    assert!(
        (pn.predicted_time_s - pn.table_time_s).abs() < 1.5,
        "{} vs {}",
        pn.predicted_time_s,
        pn.table_time_s
    );

    // Random starts within the grid range. Measured with the characterized library and
    // same-side lookups in stationary trims (table format 2): median 1.09 s, worst 5.1 s,
    // plan both shorter and longer than the table (signed -4.2 .. +5.1 s). Format 1
    // (blending across the target radius) gave median 0.76 s, worst 5.5 s, mostly an
    // optimistic table. ARCHITECTURE.md, "Grid error": the last metre near the goal, where
    // J jumps at the radius in the stationary trims. Asserted with margin.
    let mut seed: u64 = 7;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut errs = Vec::new();
    for _ in 0..40 {
        let (d, b) = (3.0 + next() * 30.0, (next() - 0.5) * std::f64::consts::TAU);
        let q = (next() * lib.trims.len() as f64) as usize;
        let g = Goal {
            north_m: d * b.cos(),
            east_m: d * b.sin(),
            radius_m: 0.5,
        };
        let p = plan(&nominal, &lib, start, q, g, 200.0);
        assert!(p.reached, "start trim {} goal {g:?}", lib.trims[q].id);
        let e = (p.predicted_time_s - p.table_time_s).abs();
        if e > 2.0 {
            eprintln!(
                "large plan-vs-table gap {e:.2} s: start trim {} goal {g:?}",
                lib.trims[q].id
            );
        }
        errs.push(e);
    }
    errs.sort_by(f64::total_cmp);
    let worst = errs[errs.len() - 1];
    let median = errs[errs.len() / 2];
    eprintln!("plan vs table: worst {worst:.3} s, median {median:.3} s");
    assert!(
        worst < 8.0 && median < 1.5,
        "plan vs table: worst {worst:.3} s, median {median:.3} s"
    );
}

/// The online queries (`Policy::decide`, from the table's stored node actions, and
/// `Policy::decide_search`, the pruned search it falls back to) against the exhaustive
/// search over every (tau, p) on seeded random states: the same action nearly always, and
/// when not, a choice whose exact value is within a small regret of the optimum.
#[test]
fn pruned_queries_match_the_exhaustive_search() {
    let lib = default_lib();
    let grid = GridSpec::new(20.0, 0.25, 72, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let policy = Policy::new(build(&lib, grid, PolicySpec::robust()), &lib, 0.05).unwrap();
    for search in [false, true] {
        query_matches(&policy, &lib, search);
    }
}

fn query_matches(policy: &Policy, lib: &Library, search: bool) {
    let mut seed: u64 = 7;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (n, mut same, mut regrets) = (20_000, 0, Vec::new());
    for _ in 0..n {
        let (d, b) = (next() * 24.0, (next() - 0.5) * std::f64::consts::TAU);
        let q = ((next() * lib.trims.len() as f64) as usize).min(lib.trims.len() - 1);
        let fast = if search {
            policy.decide_search(d, b, q)
        } else {
            policy.decide(d, b, q)
        };
        let exact = policy.decide_exhaustive(d, b, q);
        same += usize::from(fast.best.action(q) == exact.best.action(q));
        let r = fast.best.time_to_go_s - exact.best.time_to_go_s;
        assert!(
            r >= -1e-4 || !r.is_finite(),
            "pruned value below the optimum at {d} {b} {q}: {r}"
        );
        regrets.push(if r.is_finite() { r } else { 0.0 });
    }
    regrets.sort_by(f64::total_cmp);
    let (p99, max) = (regrets[n * 99 / 100], regrets[n - 1]);
    assert!(
        same as f64 >= 0.995 * n as f64,
        "search {search}: same action in {same} of {n}"
    );
    assert!(
        p99 <= 0.01 && max <= 1.0,
        "search {search}: regret p99 {p99} s, max {max} s"
    );
}

/// A pass-through goal (issue 11) with a zero terminal cost is "enter the circle at any
/// speed": never slower than hovering in it, and much faster from a forward trim; every
/// trim inside the circle is a goal state for the policy.
#[test]
fn pass_through_goal_is_entered_sooner_than_hover_is_reached() {
    let lib = default_lib();
    let grid = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let hover = build(&lib, grid, PolicySpec::robust());
    let terminal = automaton::table::Terminal {
        values_s: vec![0.0; grid.n_bearing * lib.trims.len()],
        next_distance_m: 0.0,
        turn_rad: 0.0,
    };
    let (pass, stats) = cost_tables::passthrough::build(
        &lib,
        grid,
        PolicySpec::robust(),
        SolverSettings::default(),
        terminal,
        None,
        &[],
    )
    .unwrap();
    assert!(stats.converged, "{stats:?}");
    let worse = hover
        .values
        .iter()
        .zip(&pass.values)
        .filter(|(h, p)| **p > **h + 1e-3)
        .count();
    assert_eq!(worse, 0, "pass-through values above hover values");
    let (hp, pp) = (
        Policy::new(hover, &lib, 0.05).unwrap(),
        Policy::new(pass, &lib, 0.05).unwrap(),
    );
    // Forward at 3 m/s, goal 10 m dead ahead: coast in (about 9.5 / 3 s), no stop.
    let q = lib
        .trims
        .iter()
        .position(|t| t.u_cmd == 3.0 && t.r_cmd == 0.0 && t.v_cmd == 0.0)
        .unwrap();
    let (jh, jp) = (hp.time_to_go(10.0, 0.0, q), pp.time_to_go(10.0, 0.0, q));
    assert!(
        (jp - 9.5 / 3.0).abs() < 0.5 && jh > jp + 1.0,
        "hover {jh} s, pass {jp} s"
    );
    assert!(pp.decide(0.3, 1.0, q).at_goal && !hp.decide(0.3, 1.0, q).at_goal);
}

/// The fast solver (pruning, policy evaluations, parallel sweeps) against the plain
/// reference loops of the same backup: the same values within twice the tolerance, so
/// the pruning skips nothing that matters.
#[test]
fn fast_solver_matches_the_reference_loops() {
    let lib = default_lib();
    let grid = GridSpec::new(8.0, 0.5, 24, lib.trims.len(), 0.5, lib.max_speed_m_s());
    for spec in [PolicySpec::nominal(), PolicySpec::robust()] {
        let fast = build(&lib, grid, spec);
        let (reference, _) =
            cost_tables::reference::solve_reference(&lib, grid, spec, SolverSettings::default());
        let worst = fast
            .values
            .iter()
            .zip(&reference)
            .map(|(a, b)| if *b > 1e6 { 0.0 } else { (a - b).abs() })
            .fold(0.0f32, f32::max);
        assert!(
            worst < 2e-3,
            "{:?}: largest difference {worst} s",
            spec.kind
        );
        assert_eq!(
            fast.values
                .iter()
                .filter(|v| !v.is_finite() || **v > 1e6)
                .count(),
            reference.iter().filter(|v| **v > 1e6).count()
        );
    }
}

/// The pass-through terminal (issue 11) takes the heading at entry to be the leg's: an
/// entry grazing the inside of a right turn (waypoint abeam on the left) still has the
/// whole turn to fly, so it is valued like an entry on the leg's line, not like one
/// already turned toward the next waypoint.
#[test]
fn an_entry_grazing_the_inside_of_a_turn_still_has_the_turn_to_fly() {
    let lib = default_lib();
    let grid = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let hover = Policy::new(build(&lib, grid, PolicySpec::robust()), &lib, 0.05).unwrap();
    let (next_m, turn) = (10.0, std::f64::consts::FRAC_PI_2);
    let t = cost_tables::passthrough::terminal_from(&hover, &grid, next_m, turn);
    let q = lib
        .trims
        .iter()
        .position(|t| t.u_cmd == 3.0 && t.r_cmd == 0.0 && t.v_cmd == 0.0)
        .unwrap();
    let at = |b_deg: f64| {
        let m = (((b_deg.to_radians() + std::f64::consts::PI) / grid.bearing_step_rad()).round()
            as usize)
            % grid.n_bearing;
        t.values_s[q * grid.n_bearing + m] as f64
    };
    // Abeam on the left (b = -90 deg) against dead ahead (b = 0): the next waypoint is
    // 90 deg right either way, 0.5 m nearer or farther.
    let (graze, on_line) = (at(-90.0), at(0.0));
    let straight = hover.time_to_go(next_m, 0.0, q);
    assert!(
        (graze - on_line).abs() < 0.5,
        "graze {graze} s, on the line {on_line} s"
    );
    assert!(
        graze > straight + 0.5,
        "graze {graze} s, next dead ahead {straight} s"
    );
}

/// A pass-through table warm-started from the hover table (`passthrough::build` with the
/// hover table: J_hover + max T, an upper bound), or from it and another member of the
/// same grid (J_other + max (T - T_other)), is the table solved from +inf: the same
/// values within the tolerance and the same best actions, on the full grid and on a grid
/// cut to a leg (where the other member's grid differs and is not used); a warm start of
/// the wrong size is refused.
#[test]
fn pass_through_tables_from_the_hover_table_equal_those_from_scratch() {
    let lib = default_lib();
    let spec = PolicySpec::robust();
    let settings = SolverSettings::default();
    let grid = GridSpec::new(20.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let hover = build(&lib, grid, spec);
    let hover_policy = Policy::new(hover.clone(), &lib, 0.05).unwrap();
    let full = cost_tables::passthrough::family_grid(&grid, 0.8);
    let cut = cost_tables::passthrough::grid_for_leg(&full, 4.0);
    assert!(cut.n_d < full.n_d);
    let mut previous: Option<CostTable> = None;
    for (g, next_m, turn_deg) in [(full, 6.0, 90.0f64), (full, 10.0, 180.0), (cut, 8.0, -60.0)] {
        let terminal = cost_tables::passthrough::terminal_from(
            &hover_policy,
            &g,
            next_m,
            turn_deg.to_radians(),
        );
        let solve = |warm: Option<&CostTable>, solved: &[&CostTable]| {
            let (t, s) = cost_tables::passthrough::build(
                &lib,
                g,
                spec,
                settings,
                terminal.clone(),
                warm,
                solved,
            )
            .unwrap();
            assert!(s.converged, "{s:?}");
            t
        };
        let cold = solve(None, &[]);
        let mut warm = vec![solve(Some(&hover), &[])];
        if let Some(other) = &previous {
            warm.push(solve(Some(&hover), &[other]));
            warm.push(solve(None, &[other]));
        }
        for w in &warm {
            let worst = cold
                .values
                .iter()
                .zip(&w.values)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst < 2e-3,
                "next {next_m} m, turn {turn_deg} deg: |dJ| up to {worst} s"
            );
            let same = cold
                .actions
                .iter()
                .zip(&w.actions)
                .filter(|(a, b)| a == b)
                .count();
            assert!(
                same as f64 >= 0.99 * cold.actions.len() as f64,
                "next {next_m} m, turn {turn_deg} deg: {same} of {} actions the same",
                cold.actions.len()
            );
        }
        previous = Some(cold);
    }
    let err = cost_tables::solve_from(
        &lib,
        grid,
        spec,
        settings,
        None,
        Some(&[1.0; 10]),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("warm start"), "{err}");
}
