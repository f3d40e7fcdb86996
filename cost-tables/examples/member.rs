//! Benchmark: one pass-through family member's build (issue 26), with the residual after
//! each sweep:
//! `cargo run --release -p cost-tables --example member -- [LIBRARY] [NEXT_M] [TURN_DEG]
//! [TOLERANCE_S] [OUT.mat|-] [NEXT_M:TURN_DEG ...]` (LIBRARY: `envelope` (default),
//! `paper`, `ardupilot-heli` or a file; the hover table comes from the cache, built on
//! first use). With neighbours `NEXT_M:TURN_DEG`, they are built first (from the hover
//! table), then the member twice in turn: from the hover table only, and from it and the
//! neighbours (`passthrough::upper_bound_from_member`), with the largest difference of
//! the two tables' values.
use automaton::{CostTable, PolicySpec, SolverSettings};
use cost_tables::passthrough::{family_grid, terminal_from};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lib_arg = args.first().map_or("envelope", String::as_str);
    let next_m: f64 = args.get(1).map_or(Ok(20.0), |s| s.parse())?;
    let turn_deg: f64 = args.get(2).map_or(Ok(90.0), |s| s.parse())?;
    let lib_arg: cost_tables::defaults::LibraryArg = lib_arg.parse().map_err(anyhow::Error::msg)?;
    let lib = lib_arg.load()?;
    let grid = cost_tables::defaults::default_grid(&lib, 0.5);
    let (spec, settings) = (PolicySpec::robust(), SolverSettings::default());
    let hover = cost_tables::cache::load_or_solve(&lib, grid, spec, settings, || {
        eprintln!("member: building the hover table (first use)...")
    })?;
    let base = automaton::Policy::new(hover.clone(), &lib, 0.05)?;
    let g = family_grid(&grid, 0.8);
    let tol: f64 = args
        .get(3)
        .map_or(Ok(settings.tolerance_s), |s| s.parse())?;
    let settings = SolverSettings {
        tolerance_s: tol,
        ..settings
    };
    let build = |next_m: f64, turn_deg: f64, solved: &[&CostTable], verbose: bool| {
        let terminal = terminal_from(&base, &g, next_m, turn_deg.to_radians());
        let mut upper = cost_tables::passthrough::upper_bound_from_hover(&hover, &g, &terminal)
            .expect("the hover table shares the family's grid");
        for other in solved {
            if let Some(u) = cost_tables::passthrough::upper_bound_from_member(other, &g, &terminal)
            {
                upper.iter_mut().zip(&u).for_each(|(b, v)| *b = b.min(*v));
            }
        }
        let t0 = std::time::Instant::now();
        cost_tables::bellman::solve_from(
            &lib,
            g,
            spec,
            settings,
            Some(terminal),
            Some(&upper),
            &mut |k, r| {
                if verbose {
                    eprintln!(
                        "  sweep {k}: residual {r:.2e} s at {:.1} s",
                        t0.elapsed().as_secs_f64()
                    )
                }
            },
        )
    };
    let neighbours: Vec<(f64, f64)> = args
        .iter()
        .skip(5)
        .map(|a| -> anyhow::Result<(f64, f64)> {
            let (n, t) = a
                .split_once(':')
                .ok_or_else(|| anyhow::anyhow!("neighbour {a:?}: want NEXT_M:TURN_DEG"))?;
            Ok((n.parse()?, t.parse()?))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut solved = Vec::new();
    for &(n, t) in &neighbours {
        let (table, stats) = build(n, t, &[], false)?;
        println!(
            "{lib_arg}: neighbour next {n} m turn {t} deg: {:.2} s from the hover table",
            stats.wall_s
        );
        solved.push(table);
    }
    let report = |what: &str, stats: &cost_tables::bellman::Stats| {
        println!(
            "{lib_arg}: member next {next_m} m turn {turn_deg} deg{what}: {:.2} s, {} sweeps + {} evaluations, {} states, {:.3e} backups/s, residual {:.1e}",
            stats.wall_s, stats.sweeps, stats.evaluation_sweeps, stats.states, stats.backups_per_s, stats.residual
        )
    };
    let (table, stats) = build(next_m, turn_deg, &[], true)?;
    report("", &stats);
    if !solved.is_empty() {
        let refs: Vec<&CostTable> = solved.iter().collect();
        let (warm, stats) = build(next_m, turn_deg, &refs, true)?;
        report(", from the neighbours", &stats);
        let worst = table
            .values
            .iter()
            .zip(&warm.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let same = table
            .actions
            .iter()
            .zip(&warm.actions)
            .filter(|(a, b)| a == b)
            .count();
        println!(
            "  the two tables: |dJ| up to {worst:.2e} s, {same} of {} actions the same",
            table.actions.len()
        );
    }
    if let Some(path) = args.get(4).filter(|p| *p != "-") {
        table.save(std::path::Path::new(path))?;
    }
    Ok(())
}
