//! `cost-tables plan`: the open-loop plan from a start state to a goal with a table.

use crate::cmd::build::build_table;
use crate::*;

/// The table for a plan: the given file (checked against the library) or the cached
/// default one for the spec, built on first use.
pub(crate) fn table_for(table: Option<&Path>, spec: &SpecArgs, lib: &Library) -> Result<CostTable> {
    if let Some(p) = table {
        return Ok(CostTable::load_for(p, lib)?);
    }
    let grid = spec.grid(lib)?;
    let (t, path, built) =
        cost_tables::cache::load_or_build(lib, grid, spec.policy()?, spec.solver()?, || {
            eprintln!(
                "building the {:?} table for {} (first use; cached afterwards)...",
                spec.policy()?.kind,
                lib.meta.name
            );
            let (t, s) = build_table(spec, lib)?;
            eprintln!("built in {:.1} s ({} sweeps)", s.wall_s, s.sweeps);
            Ok(t)
        })?;
    if built {
        eprintln!("cached {}", path.display());
    }
    Ok(t)
}

pub(crate) fn plan_json(
    p: &Plan,
    lib: &Library,
    policy: &Policy,
    goal: (f64, f64),
) -> serde_json::Value {
    let actions: Vec<_> = p
        .actions
        .iter()
        .map(|a| match a.action {
            Action::Coast { trim } => json!({
                "kind": "coast", "trim": lib.trims[trim].id, "duration_s": a.duration_s,
                "end": {"north_m": a.end.north_m, "east_m": a.end.east_m, "heading_deg": a.end.heading_rad.to_degrees()},
            }),
            Action::Maneuver { maneuver } => {
                let m = &policy.model.maneuvers[maneuver];
                json!({
                    "kind": "maneuver", "maneuver": m.id, "from": lib.trims[m.from].id, "to": lib.trims[m.to].id,
                    "duration_s": a.duration_s,
                    "end": {"north_m": a.end.north_m, "east_m": a.end.east_m, "heading_deg": a.end.heading_rad.to_degrees()},
                })
            }
        })
        .collect();
    let f = p.final_pose;
    json!({
        "policy": policy.table.header.policy.kind,
        "reached": p.reached,
        "predicted_time_s": p.predicted_time_s,
        "table_time_s": p.table_time_s,
        "final_error_m": (f.north_m - goal.0).hypot(f.east_m - goal.1),
        "final": {"north_m": f.north_m, "east_m": f.east_m, "heading_deg": f.heading_rad.to_degrees(), "trim": lib.trims[p.final_trim].id},
        "actions": actions,
    })
}

pub(crate) fn cmd_plan(a: PlanArgs) -> Result<()> {
    let lib = a.spec.library()?;
    let start = parse_numbers(&a.start, 4, "--start")?;
    let goal = parse_numbers(&a.goal, 2, "--goal")?;
    let trim_id = start[3];
    if trim_id.fract() != 0.0 || trim_id < 0.0 {
        bail!("--start: trim `{trim_id}` is not a trim id");
    }
    let trim = lib.trim_index(trim_id as u32).with_context(|| {
        format!(
            "--start: trim {trim_id} is not in library {}",
            lib.meta.name
        )
    })?;
    if !(a.dt > 0.0 && a.dt <= 1.0) {
        bail!("--dt {}: must be in (0, 1] s", a.dt);
    }
    let table = table_for(a.table.as_deref(), &a.spec, &lib)?;
    let table_radius = table.header.grid.radius_m;
    let radius = a.spec.radius;
    if (radius - table_radius).abs() > 1e-9 && a.table.is_some() {
        eprintln!(
            "note: --radius {radius} m differs from the table's target radius {table_radius} m"
        );
    }
    let policy = Policy::new(table, &lib, a.dt)?;
    let start_pose = Pose::new(start[0], start[1], start[2].to_radians());
    let (d0, _) = start_pose.relative_goal(goal[0], goal[1]);
    let max_time = 120.0 + 20.0 * d0 / lib.max_speed_m_s().max(0.1);
    let goal_wp = Goal {
        north_m: goal[0],
        east_m: goal[1],
        radius_m: radius,
    };
    let p = plan(&policy, &lib, start_pose, trim, goal_wp, max_time);
    if let Some(svg) = &a.svg {
        let label = format!("{:?}", policy.table.header.policy.kind).to_lowercase();
        plans_svg(
            svg,
            "open-loop plan",
            &[PlanFigure {
                label: &label,
                plan: &p,
            }],
            (goal[0], goal[1]),
            radius,
        )
        .map_err(|e| anyhow::anyhow!("{}: {e}", svg.display()))?;
    }
    let out = plan_json(&p, &lib, &policy, (goal[0], goal[1]));
    if a.json {
        println!("{out}");
    } else {
        print_plan(&p, &lib, &policy, &start, &goal, radius);
    }
    if !p.reached {
        bail!("no plan reaches the goal within {max_time:.0} s of planned time");
    }
    Ok(())
}

pub(crate) fn print_plan(
    p: &Plan,
    lib: &Library,
    policy: &Policy,
    start: &[f64],
    goal: &[f64],
    radius: f64,
) {
    let h = &policy.table.header;
    println!(
        "{:?} plan ({}), start N {:.2} E {:.2} heading {:.1} deg in trim {}, goal N {:.2} E {:.2} within {} m",
        h.policy.kind, h.library_name, start[0], start[1], start[2], start[3] as u32, goal[0], goal[1], radius
    );
    println!(
        "  #  action                              duration_s   end N_m   end E_m  heading_deg"
    );
    for (i, a) in p.actions.iter().enumerate() {
        let what = match a.action {
            Action::Coast { trim } => format!(
                "coast in trim {} ({})",
                lib.trims[trim].id, lib.trims[trim].description
            ),
            Action::Maneuver { maneuver } => {
                let m = &lib.maneuvers[maneuver];
                format!("maneuver {} ({} -> {})", m.id, m.from, m.to)
            }
        };
        println!(
            "{:>3}  {:<36}{:>10.2}{:>10.2}{:>10.2}{:>12.1}",
            i + 1,
            what.chars().take(36).collect::<String>(),
            a.duration_s,
            a.end.north_m,
            a.end.east_m,
            a.end.heading_rad.to_degrees()
        );
    }
    let f = p.final_pose;
    println!(
        "predicted arrival {:.2} s (table time-to-go at start {:.2} s); final N {:.2} E {:.2} heading {:.1} deg in trim {}, error {:.2} m: {}",
        p.predicted_time_s,
        p.table_time_s,
        f.north_m,
        f.east_m,
        f.heading_rad.to_degrees(),
        lib.trims[p.final_trim].id,
        (f.north_m - goal[0]).hypot(f.east_m - goal[1]),
        if p.reached { "reached" } else { "NOT reached" }
    );
}
