//! `cost-tables bench`: the default table's build time and the policy's query latency.

use crate::*;

pub(crate) fn cmd_bench(
    queries: usize,
    json_out: bool,
    library: Option<&defaults::LibraryArg>,
) -> Result<()> {
    let lib = defaults::load_library(library, defaults::Builtin::Paper)?;
    let spec = |p: PolicySpec| {
        (
            default_grid(&lib, defaults::DEFAULT_RADIUS_M),
            p,
            SolverSettings::default(),
        )
    };
    let mut builds = Vec::new();
    let mut tables = Vec::new();
    for pol in [PolicySpec::nominal(), PolicySpec::robust()] {
        let (g, p, s) = spec(pol);
        let (t, stats) = solve(&lib, g, p, s, &mut |_, _| {})?;
        builds.push((pol.kind, stats));
        tables.push(t);
    }
    // The solver against the plain reference loops of the same backup
    // (`cost_tables::reference`), robust, on a grid small enough for the reference.
    let small = GridSpec::new(12.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let t0 = Instant::now();
    let (_, ref_sweeps) = cost_tables::reference::solve_reference(
        &lib,
        small,
        PolicySpec::robust(),
        SolverSettings::default(),
    );
    let reference_s = t0.elapsed().as_secs_f64();
    let (_, fast) = solve(
        &lib,
        small,
        PolicySpec::robust(),
        SolverSettings::default(),
        &mut |_, _| {},
    )?;
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (_, fast1) = one.install(|| {
        solve(
            &lib,
            small,
            PolicySpec::robust(),
            SolverSettings::default(),
            &mut |_, _| {},
        )
    })?;
    let policy = Policy::new(tables.pop().expect("robust table"), &lib, 0.01)?;
    let qb = query_bench(&policy, lib.trims.len(), queries);
    let pct = |lat: &[f64], p: f64| lat[((lat.len() - 1) as f64 * p) as usize];
    let t0 = Instant::now();
    let n_load = 20;
    let path = std::env::temp_dir().join(format!("ma-bench-{}.mat", std::process::id()));
    policy.table.save(&path)?;
    for _ in 0..n_load {
        std::hint::black_box(CostTable::load(&path)?);
    }
    let load_ms = t0.elapsed().as_secs_f64() * 1e3 / n_load as f64;
    let _ = std::fs::remove_file(&path);
    let out = json!({
        "threads": rayon::current_num_threads(),
        "builds": builds.iter().map(|(k, s)| json!({"policy": k, "stats": s})).collect::<Vec<_>>(),
        "query_us": {"p50": pct(&qb.pruned_us, 0.5), "p99": pct(&qb.pruned_us, 0.99),
                     "max": pct(&qb.pruned_us, 1.0), "n": queries},
        "search_query_us": {"p50": pct(&qb.search_us, 0.5), "p99": pct(&qb.search_us, 0.99),
                            "max": pct(&qb.search_us, 1.0)},
        "reference_query_us": {"p50": pct(&qb.exhaustive_us, 0.5),
                               "p99": pct(&qb.exhaustive_us, 0.99),
                               "max": pct(&qb.exhaustive_us, 1.0)},
        "query_speedup_p50": pct(&qb.exhaustive_us, 0.5) / pct(&qb.pruned_us, 0.5),
        "query_speedup_p99": pct(&qb.exhaustive_us, 0.99) / pct(&qb.pruned_us, 0.99),
        "same_action_fraction": qb.same_action as f64 / queries as f64,
        "regret_s": {"mean": qb.regret_s.iter().sum::<f64>() / queries as f64,
                     "p99": pct(&qb.regret_s, 0.99), "max": pct(&qb.regret_s, 1.0)},
        "load_ms": load_ms,
        "reference_build": {
            "grid": "robust, D_max 12 m, 0.5 m, 36 bearings",
            "reference_s": reference_s, "reference_sweeps": ref_sweeps,
            "solver_s": fast.wall_s, "solver_1_thread_s": fast1.wall_s,
            "speedup": reference_s / fast.wall_s, "speedup_1_thread": reference_s / fast1.wall_s,
        },
    });
    if json_out {
        println!("{out}");
    } else {
        for (k, s) in &builds {
            println!(
                "build {:?}: {} states, {} sweeps, {:.2} s wall, {:.3e} backups/s ({} threads)",
                k,
                s.states,
                s.sweeps,
                s.wall_s,
                s.backups_per_s,
                rayon::current_num_threads()
            );
        }
        println!(
            "query latency (robust, {} queries): p50 {:.2} us, p99 {:.2} us, max {:.1} us",
            queries,
            pct(&qb.pruned_us, 0.5),
            pct(&qb.pruned_us, 0.99),
            pct(&qb.pruned_us, 1.0)
        );
        println!(
            "pruned search without node actions (same points): p50 {:.2} us, p99 {:.2} us; stored actions {:.1}x faster (p50), {:.1}x (p99)",
            pct(&qb.search_us, 0.5),
            pct(&qb.search_us, 0.99),
            pct(&qb.search_us, 0.5) / pct(&qb.pruned_us, 0.5),
            pct(&qb.search_us, 0.99) / pct(&qb.pruned_us, 0.99),
        );
        println!(
            "reference (exhaustive search, same points): p50 {:.2} us, p99 {:.2} us; speed-up {:.1}x (p50), {:.1}x (p99)",
            pct(&qb.exhaustive_us, 0.5),
            pct(&qb.exhaustive_us, 0.99),
            pct(&qb.exhaustive_us, 0.5) / pct(&qb.pruned_us, 0.5),
            pct(&qb.exhaustive_us, 0.99) / pct(&qb.pruned_us, 0.99),
        );
        println!(
            "same action as the exhaustive search: {:.2} %; value regret p99 {:.4} s, max {:.4} s",
            100.0 * qb.same_action as f64 / queries as f64,
            pct(&qb.regret_s, 0.99),
            pct(&qb.regret_s, 1.0)
        );
        println!("table load: {load_ms:.1} ms");
        println!(
            "solver vs the reference loops (robust, 12 m / 0.5 m / 36 bearings): reference {reference_s:.2} s \
             ({ref_sweeps} sweeps), solver {:.3} s ({} threads; {:.1}x), on 1 thread {:.3} s ({:.1}x)",
            fast.wall_s,
            rayon::current_num_threads(),
            reference_s / fast.wall_s,
            fast1.wall_s,
            reference_s / fast1.wall_s
        );
    }
    Ok(())
}

/// Query latencies of the pruned policy and of the exhaustive reference search on the
/// same seeded states, and how the two decisions compare.
pub(crate) struct QueryBench {
    pruned_us: Vec<f64>,
    /// The pruned search over every coast sample (`Policy::decide_search`, the query
    /// before stored node actions).
    search_us: Vec<f64>,
    exhaustive_us: Vec<f64>,
    /// Decisions with the same action now (coast, or which maneuver).
    same_action: usize,
    /// Exact value of the pruned choice minus the exhaustive optimum, s (sorted).
    regret_s: Vec<f64>,
}

pub(crate) fn query_bench(policy: &Policy, n_trims: usize, queries: usize) -> QueryBench {
    // Seeded LCG for reproducible query points.
    let mut seed: u64 = 0x5eed;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<(f64, f64, usize)> = (0..queries)
        .map(|_| {
            let d = next() * 45.0;
            let b = (next() - 0.5) * std::f64::consts::TAU;
            (d, b, ((next() * n_trims as f64) as usize).min(n_trims - 1))
        })
        .collect();
    let time = |f: &dyn Fn(f64, f64, usize) -> automaton::policy::Decision| {
        let mut lat = Vec::with_capacity(queries);
        let mut out = Vec::with_capacity(queries);
        for &(d, b, q) in &points {
            let t = Instant::now();
            let dec = std::hint::black_box(f(d, b, q));
            lat.push(t.elapsed().as_nanos() as f64 / 1e3);
            out.push(dec);
        }
        lat.sort_by(f64::total_cmp);
        (lat, out)
    };
    let (pruned_us, fast) = time(&|d, b, q| policy.decide(d, b, q));
    let (search_us, _) = time(&|d, b, q| policy.decide_search(d, b, q));
    let (exhaustive_us, exact) = time(&|d, b, q| policy.decide_exhaustive(d, b, q));
    let mut same_action = 0;
    let mut regret_s = Vec::with_capacity(queries);
    for ((f, e), &(_, _, q)) in fast.iter().zip(&exact).zip(&points) {
        same_action += usize::from(f.best.action(q) == e.best.action(q));
        let r = f.best.time_to_go_s - e.best.time_to_go_s;
        regret_s.push(if r.is_finite() { r.max(0.0) } else { 0.0 });
    }
    regret_s.sort_by(f64::total_cmp);
    QueryBench {
        pruned_us,
        search_us,
        exhaustive_us,
        same_action,
        regret_s,
    }
}
