//! Benchmark: one pass-through family member's build (issue 26), with the residual after
//! each sweep:
//! `cargo run --release -p cost-tables --example member -- [LIBRARY] [NEXT_M] [TURN_DEG]
//! [TOLERANCE_S] [OUT.mat]` (LIBRARY: `envelope` (default), `paper`, `ardupilot-heli` or a
//! file; the hover table comes from the cache, built on first use).
use automaton::{PolicySpec, SolverSettings};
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
    let terminal = terminal_from(&base, &g, next_m, turn_deg.to_radians());
    let tol: f64 = args
        .get(3)
        .map_or(Ok(settings.tolerance_s), |s| s.parse())?;
    let settings = SolverSettings {
        tolerance_s: tol,
        ..settings
    };
    let upper = cost_tables::passthrough::upper_bound_from_hover(&hover, &g, &terminal);
    let t0 = std::time::Instant::now();
    let (table, stats) = cost_tables::bellman::solve_from(
        &lib,
        g,
        spec,
        settings,
        Some(terminal),
        upper.as_deref(),
        &mut |k, r| {
            eprintln!(
                "  sweep {k}: residual {r:.2e} s at {:.1} s",
                t0.elapsed().as_secs_f64()
            )
        },
    )?;
    if let Some(path) = args.get(4) {
        table.save(std::path::Path::new(path))?;
    }

    println!(
        "{lib_arg}: member next {next_m} m turn {turn_deg} deg: {:.2} s, {} sweeps + {} evaluations, {} states, {:.3e} backups/s, residual {:.1e}",
        stats.wall_s, stats.sweeps, stats.evaluation_sweeps, stats.states, stats.backups_per_s, stats.residual
    );
    Ok(())
}
