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

mod cmd;
use cmd::{bench::cmd_bench, build::cmd_build, inspect::cmd_inspect, plan::cmd_plan};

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
        /// Library: `paper` (default), `envelope`, `ardupilot-heli` (built in) or a TOML
        /// file.
        #[arg(long)]
        library: Option<defaults::LibraryArg>,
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
    /// cost-tables/library/xcell.toml), `envelope` (built-in, up to 10 m/s),
    /// `ardupilot-heli` (built-in) or a TOML file.
    #[arg(long)]
    library: Option<defaults::LibraryArg>,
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
            self.library.as_ref(),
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
        } => cmd_bench(queries, json, library.as_ref()),
    };
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
