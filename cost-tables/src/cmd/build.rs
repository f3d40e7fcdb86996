//! `cost-tables build`: a table by value iteration, with a progress bar.

use crate::*;

/// Builds a table with a progress bar on stderr (hidden when stderr is not a terminal).
pub(crate) fn build_table(spec: &SpecArgs, lib: &Library) -> Result<(CostTable, Stats)> {
    let grid = spec.grid(lib)?;
    let policy = spec.policy()?;
    let solver = spec.solver()?;
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}").expect("valid template"),
    );
    let pool = spec.pool()?;
    let result = pool.install(|| {
        solve(lib, grid, policy, solver, &mut |sweep, res| {
            bar.set_message(format!(
                "{:?} table: sweep {sweep}, residual {res:.3e} s",
                policy.kind
            ));
            bar.tick();
        })
    });
    bar.finish_and_clear();
    let (table, stats) = result?;
    if !stats.converged {
        eprintln!(
            "warning: not converged after {} sweeps (residual {:.3e} s)",
            stats.sweeps, stats.residual
        );
    }
    Ok((table, stats))
}

pub(crate) fn cmd_build(a: BuildArgs) -> Result<()> {
    let lib = a.spec.library()?;
    let (table, stats) = build_table(&a.spec, &lib)?;
    table
        .save(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&stats)?);
    } else {
        println!(
            "states {} sweeps {} residual {:.2e} s wall {:.2} s backups/s {:.3e}{} -> {}",
            stats.states,
            stats.sweeps,
            stats.residual,
            stats.wall_s,
            stats.backups_per_s,
            if stats.unreachable_nodes > 0 {
                format!(" unreachable {}", stats.unreachable_nodes)
            } else {
                String::new()
            },
            a.out.display()
        );
    }
    Ok(())
}
