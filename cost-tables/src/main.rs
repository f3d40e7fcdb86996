//! `cost-tables`: build, inspect and plan with maneuver-automaton cost tables.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use automaton::grid::UNREACHABLE_ABOVE;
use automaton::plan::{plan, Goal, Plan};
use automaton::{
    Action, CostTable, Expectation, GridSpec, Library, Policy, PolicySpec, Pose, Risk,
    SolverSettings,
};
use clap::{Args, Parser, Subcommand, ValueEnum};
use cost_tables::defaults::{self, default_grid};
use cost_tables::figures::{heatmap_svg, plans_svg, PlanFigure};
use cost_tables::{solve, Stats};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

#[derive(Parser)]
#[command(
    name = "cost-tables",
    version,
    about = "Maneuver-automaton time-to-go tables: build (value iteration), inspect, plan"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compute a nominal (Eq. 7) or robust (Eq. 15) time-to-go table by value iteration.
    Build(BuildArgs),
    /// Print a table's header; optionally draw its time-to-go per trim.
    Inspect {
        table: PathBuf,
        /// Write a heat map of time-to-go per trim.
        #[arg(long)]
        svg: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Plan open loop from a start state to a goal with a table (mean parameters).
    Plan(PlanArgs),
    /// Write the provisional 20-trim / 48-maneuver library (kinematic model).
    Library {
        #[arg(long)]
        out: PathBuf,
    },
    /// Benchmark: default table build time and policy query latency.
    Bench {
        #[arg(long, default_value_t = 200_000)]
        queries: usize,
        #[arg(long)]
        json: bool,
        /// Library: `paper` (default), `envelope` (built in) or a TOML file.
        #[arg(long)]
        library: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum PolicyArg {
    Nominal,
    Robust,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExpectationArg {
    Paper,
    Axes,
}

#[derive(Clone, Copy, ValueEnum)]
enum RiskArg {
    Mean,
    Worst,
}

#[derive(Args, Clone)]
struct SpecArgs {
    /// Primitive library: `paper` (default: the built-in paper library,
    /// cost-tables/library/xcell.toml), `envelope` (built-in, up to 10 m/s) or a TOML file.
    #[arg(long)]
    library: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "robust")]
    policy: PolicyArg,
    /// Robust expectation: `paper` (Eq. 15, joint extremes) or `axes` (per-component sigma points).
    #[arg(long, value_enum, default_value = "paper")]
    expectation: ExpectationArg,
    /// Robust risk: `mean` (expected time) or `worst` (worst case over the points).
    #[arg(long, value_enum, default_value = "mean")]
    risk: RiskArg,
    /// Trim weights a_-1,a_0,a_+1 (alpha_ij = a_i b_j).
    #[arg(long, value_parser = parse_triple, default_value = "0.25,0.5,0.25")]
    alpha_trim: [f64; 3],
    /// Maneuver weights b_-1,b_0,b_+1.
    #[arg(long, value_parser = parse_triple, default_value = "0.25,0.5,0.25")]
    alpha_maneuver: [f64; 3],
    /// Grid range D_max, m.
    #[arg(long, default_value_t = defaults::DEFAULT_DMAX_M)]
    dmax: f64,
    /// Distance step, m.
    #[arg(long, default_value_t = defaults::DEFAULT_DD_M)]
    dd: f64,
    /// Number of bearing cells over 360 deg.
    #[arg(long, default_value_t = defaults::DEFAULT_BEARINGS)]
    bearings: usize,
    /// Target radius, m.
    #[arg(long, default_value_t = defaults::DEFAULT_RADIUS_M)]
    radius: f64,
    /// Convergence tolerance on max |J_new - J_old|, s.
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// Coasting samples: one sample per this many grid cells moved.
    #[arg(long, default_value_t = SolverSettings::default().coast_cells_per_step)]
    coast_step_cells: f64,
    /// Threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct BuildArgs {
    #[command(flatten)]
    spec: SpecArgs,
    #[arg(long)]
    out: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct PlanArgs {
    /// Cost table. Default: the cached default table for --policy (built on first use).
    #[arg(long)]
    table: Option<PathBuf>,
    #[command(flatten)]
    spec: SpecArgs,
    /// Start state: north_m,east_m,heading_deg,trim_id.
    #[arg(long, allow_hyphen_values = true)]
    start: String,
    /// Goal: north_m,east_m.
    #[arg(long, allow_hyphen_values = true)]
    goal: String,
    /// Decision period, s (the guidance runs at 100 Hz).
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    #[arg(long)]
    json: bool,
    /// Draw the plan (coasting solid, maneuvers dashed).
    #[arg(long)]
    svg: Option<PathBuf>,
}

fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{s}`: {e}"))?;
    v.try_into()
        .map_err(|_| format!("`{s}`: expected three comma-separated numbers"))
}

fn parse_numbers(s: &str, n: usize, what: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} `{s}`: not a list of numbers"))?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        bail!("{what} `{s}`: expected {n} finite comma-separated numbers");
    }
    Ok(v)
}

impl SpecArgs {
    fn library(&self) -> Result<Library> {
        Ok(defaults::load_library(
            self.library.as_deref(),
            defaults::Builtin::Paper,
        )?)
    }

    fn policy(&self) -> Result<PolicySpec> {
        let mut p = match self.policy {
            PolicyArg::Nominal => PolicySpec::nominal(),
            PolicyArg::Robust => PolicySpec::robust(),
        };
        if self.policy == PolicyArg::Robust {
            p.expectation = match self.expectation {
                ExpectationArg::Paper => Expectation::Paper,
                ExpectationArg::Axes => Expectation::Axes,
            };
            p.risk = match self.risk {
                RiskArg::Mean => Risk::Mean,
                RiskArg::Worst => Risk::Worst,
            };
            p.alpha_trim = self.alpha_trim;
            p.alpha_maneuver = self.alpha_maneuver;
        }
        p.validate().map_err(anyhow::Error::msg)?;
        Ok(p)
    }

    fn grid(&self, lib: &Library) -> Result<GridSpec> {
        if !(self.dd > 0.0 && self.dd.is_finite()) {
            bail!(
                "--dd {}: must be a positive distance step in metres",
                self.dd
            );
        }
        if !(self.dmax >= 2.0 * self.dd && self.dmax.is_finite() && self.dmax / self.dd <= 20_000.0)
        {
            bail!(
                "--dmax {}: must be at least 2 steps and at most 20000 steps of --dd {}",
                self.dmax,
                self.dd
            );
        }
        if !(8..=3600).contains(&self.bearings) {
            bail!("--bearings {}: must be between 8 and 3600", self.bearings);
        }
        if !(self.radius >= 0.0 && self.radius < self.dmax) {
            bail!("--radius {}: must be >= 0 and below --dmax", self.radius);
        }
        Ok(GridSpec::new(
            self.dmax,
            self.dd,
            self.bearings,
            lib.trims.len(),
            self.radius,
            lib.max_speed_m_s(),
        ))
    }

    fn solver(&self) -> Result<SolverSettings> {
        if !(self.tolerance > 0.0) {
            bail!("--tolerance {}: must be positive", self.tolerance);
        }
        if !(self.coast_step_cells > 0.0 && self.coast_step_cells <= 10.0) {
            bail!(
                "--coast-step-cells {}: must be in (0, 10]",
                self.coast_step_cells
            );
        }
        Ok(SolverSettings {
            tolerance_s: self.tolerance,
            coast_cells_per_step: self.coast_step_cells,
            ..SolverSettings::default()
        })
    }

    fn pool(&self) -> Result<rayon::ThreadPool> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = self.threads {
            if n == 0 {
                bail!("--threads 0: need at least one thread");
            }
            b = b.num_threads(n);
        }
        Ok(b.build()?)
    }
}

/// Builds a table with a progress bar on stderr (hidden when stderr is not a terminal).
fn build_table(spec: &SpecArgs, lib: &Library) -> Result<(CostTable, Stats)> {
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

fn cmd_build(a: BuildArgs) -> Result<()> {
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

fn cmd_inspect(path: &Path, svg: Option<PathBuf>, json: bool) -> Result<()> {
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

/// The table for a plan: the given file (checked against the library) or the cached
/// default one for the spec, built on first use.
fn table_for(table: Option<&Path>, spec: &SpecArgs, lib: &Library) -> Result<CostTable> {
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

fn plan_json(p: &Plan, lib: &Library, policy: &Policy, goal: (f64, f64)) -> serde_json::Value {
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

fn cmd_plan(a: PlanArgs) -> Result<()> {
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

fn print_plan(p: &Plan, lib: &Library, policy: &Policy, start: &[f64], goal: &[f64], radius: f64) {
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

fn cmd_bench(queries: usize, json_out: bool, library: Option<&Path>) -> Result<()> {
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
struct QueryBench {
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

fn query_bench(policy: &Policy, n_trims: usize, queries: usize) -> QueryBench {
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

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Build(a) => cmd_build(a),
        Command::Inspect { table, svg, json } => cmd_inspect(&table, svg, json),
        Command::Plan(a) => cmd_plan(a),
        Command::Library { out } => cost_tables::provisional::provisional_library()
            .map_err(anyhow::Error::from)
            .and_then(|lib| {
                let mut text = String::from(
                    "# Provisional X-Cell 60 primitive library, generated by `cost-tables library`\n\
                     # from the first-order kinematic model in cost-tables/src/provisional.rs.\n\
                     # It stands in until `xcell-sim characterize` measures the real library.\n\
                     # Units and signs as in the paper's Tables 1 and 2 (paper-samples.toml).\n\n",
                );
                text.push_str(&lib.to_toml());
                std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))
            }),
        Command::Bench {
            queries,
            json,
            library,
        } => cmd_bench(queries, json, library.as_deref()),
    };
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
