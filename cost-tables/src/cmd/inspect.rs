//! `cost-tables inspect`: a table's header, and its time-to-go per trim as a figure.

use crate::*;

pub(crate) fn cmd_inspect(path: &Path, svg: Option<PathBuf>, json: bool) -> Result<()> {
    let t0 = Instant::now();
    let table = CostTable::load(path)?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let h = &table.header;
    let finite: Vec<f32> = table
        .values
        .iter()
        .copied()
        .filter(|v| *v < UNREACHABLE_ABOVE)
        .collect();
    let max = finite.iter().copied().fold(0.0f32, f32::max);
    if json {
        println!(
            "{}",
            json!({"header": h, "load_ms": load_ms, "max_time_to_go_s": max, "nodes": table.values.len()})
        );
    } else {
        println!("table       {}", path.display());
        println!("library     {} ({})", h.library_name, &h.library_hash[..16]);
        println!(
            "policy      {:?} expectation {:?} risk {:?} alpha_trim {:?} alpha_maneuver {:?}",
            h.policy.kind,
            h.policy.expectation,
            h.policy.risk,
            h.policy.alpha_trim,
            h.policy.alpha_maneuver
        );
        println!(
            "grid        d 0..{:.2} m step {} m ({} nodes) x {} bearings x {} trims = {} nodes; radius {} m; extension {:.2} m/s",
            h.grid.d_max_m(), h.grid.dd_m, h.grid.n_d, h.grid.n_bearing, h.grid.n_trims, table.values.len(), h.grid.radius_m, h.grid.v_ext_m_s
        );
        println!(
            "solver      tolerance {} s, max sweeps {}",
            h.solver.tolerance_s, h.solver.max_sweeps
        );
        println!(
            "convergence {} sweeps, residual {:.2e} s, converged {}, unreachable nodes {}",
            h.convergence.sweeps,
            h.convergence.residual_s,
            h.convergence.converged,
            h.convergence.unreachable_nodes
        );
        println!("values      max time-to-go {max:.2} s; loaded in {load_ms:.1} ms");
    }
    if let Some(svg) = svg {
        heatmap_svg(&svg, &table).map_err(|e| anyhow::anyhow!("{}: {e}", svg.display()))?;
        eprintln!("wrote {}", svg.display());
    }
    Ok(())
}
