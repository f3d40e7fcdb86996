//! `ma-eval` (also run as `ma-agent eval`): the paper's experiment and the mission
//! scenarios in-process; see the library's doc.

use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;

/// The paper's experiment in-process (simulated time): planned, open-loop and closed-loop
/// flights over many seeds, and random multi-waypoint missions; writes DIR/<scenario>.csv
/// and .md (`ma-eval`, also run as `ma-agent eval`).
#[derive(Parser, Debug)]
#[command(name = "ma-agent eval", bin_name = "ma-agent eval", version)]
struct Eval {
    /// Scenario set: paper, random, small-target, wind, missions (random multi-waypoint
    /// missions, DIR/missions.csv and .md) or all.
    #[arg(long, default_value = "paper")]
    scenario: String,
    #[arg(long, default_value_t = 200)]
    seeds: u64,
    #[arg(long, default_value = "reports")]
    out: PathBuf,
    /// Replay one seed of the scenario closed loop with every policy and print each
    /// decision (time, state, distance, time-to-go, action) instead of the report.
    #[arg(long, value_name = "SEED")]
    trace: Option<u64>,
    /// Also fly the first K seeds of the paper scenario through the real MAVLink path
    /// (`ma-agent fly` against the bundled `xcell-sim`) and compare them with the
    /// in-process flights in DIR/paper.md.
    #[arg(long, value_name = "K")]
    mavlink: Option<u64>,
    /// Simulator speed-up for the MAVLink sample.
    #[arg(long, default_value_t = 10.0)]
    mavlink_speedup: f64,
    /// Primitive library: `paper` (default, built in), `envelope` or a library file; the
    /// scenarios need a forward trim at 3 m/s (and the body frame).
    #[arg(long)]
    library: Option<cost_tables::defaults::LibraryArg>,
    /// Missions scenario: also fly `robust-pass`, robust with a pass-through table per
    /// intermediate waypoint (each mission's own, solved in memory: slow).
    #[arg(long)]
    pass_tables: bool,
    /// Missions scenario: also fly `robust-family` and `nominal-family`, with the
    /// precomputed pass-through family (48 tables per policy, each built once on first
    /// use and cached: about 15 min for the envelope's robust family on 2 cores).
    #[arg(long)]
    pass_family: bool,
}

/// Errors print as one line with their cause chain (`{:#}`), as `ma-agent`'s.
fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Eval::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ma-agent eval: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(e: Eval) -> Result<()> {
    let Eval {
        scenario,
        seeds,
        out,
        trace,
        mavlink,
        mavlink_speedup,
        library,
        pass_tables,
        pass_family,
    } = &e;
    let which: Vec<&str> = match scenario.as_str() {
        "all" => vec!["paper", "random", "small-target", "wind", "missions"],
        s @ ("paper" | "random" | "small-target" | "wind" | "missions") => vec![s],
        other => anyhow::bail!(
            "--scenario {other:?}: expected paper, random, small-target, wind, missions or all"
        ),
    };
    if mavlink.is_some() && !which.contains(&"paper") {
        anyhow::bail!("--mavlink flies seeds of the paper scenario: use --scenario paper or all");
    }
    let lib = cost_tables::defaults::load_library(
        library.as_ref(),
        cost_tables::defaults::Builtin::Paper,
    )?;
    if !lib.meta.command_frame.is_body() {
        // The in-process X-Cell takes body-frame commands; a course-frame library (its
        // trims about a course heading, its course steps) would be flown as something
        // it is not.
        anyhow::bail!(
            "library `{}` is characterized in the {} frame; ma-eval flies the bundled X-Cell \
             in the body frame: evaluate it on its vehicle (`ma-agent fly --connect`, \
             tests/bench_ardupilot.py for ArduPilot)",
            lib.meta.name,
            lib.meta.command_frame
        );
    }
    // What the MAVLink sample's `ma-agent fly` subprocesses are told to fly.
    let library_path = PathBuf::from(
        library
            .clone()
            .unwrap_or(cost_tables::defaults::LibraryArg::Builtin(
                cost_tables::defaults::Builtin::Paper,
            ))
            .to_string(),
    );
    let load =
        |spec: automaton::PolicySpec, grid: automaton::GridSpec| -> Result<automaton::Policy> {
            let settings = automaton::SolverSettings::default();
            let t = cost_tables::cache::load_or_solve(&lib, grid, spec, settings, || {
                eprintln!(
                    "ma-agent eval: building the {:?} table for radius {} m (first use)...",
                    spec.kind, grid.radius_m
                )
            })?;
            Ok(automaton::Policy::new(
                t,
                &lib,
                ma_eval::scenarios::CONTROL_DT_S,
            )?)
        };
    let grid = cost_tables::defaults::default_grid(&lib, 0.5);
    let (nominal, robust) = (
        load(automaton::PolicySpec::nominal(), grid)?,
        load(automaton::PolicySpec::robust(), grid)?,
    );
    // The small-target tables are built only when that scenario runs.
    let small_grid = automaton::GridSpec::new(
        ma_eval::scenarios::SMALL_TARGET_DMAX_M,
        cost_tables::defaults::DEFAULT_DD_M,
        cost_tables::defaults::DEFAULT_BEARINGS,
        lib.trims.len(),
        ma_eval::scenarios::SMALL_TARGET_RADIUS_M,
        lib.max_speed_m_s(),
    );
    let small = if which.contains(&"small-target") {
        Some((
            load(automaton::PolicySpec::nominal(), small_grid)?,
            load(automaton::PolicySpec::robust(), small_grid)?,
        ))
    } else {
        None
    };
    let tables = |s: &str| match (s, &small) {
        ("small-target", Some((n, r))) => (n, r),
        _ => (&nominal, &robust),
    };
    if let Some(seed) = trace {
        for s in which {
            let (n, r) = tables(s);
            let text = if s == "missions" {
                ma_eval::missions::trace(*seed, &lib, n, r, *pass_family)?
            } else {
                ma_eval::scenarios::trace(s, *seed, &lib, n, r)?
            };
            use std::io::Write;
            match std::io::stdout().lock().write_all(text.as_bytes()) {
                // `| head` closed the pipe: not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
                r => r?,
            }
        }
        return Ok(());
    }
    for s in which {
        let n = (*seeds).max(1);
        if s == "missions" {
            ma_eval::missions::run(&lib, &nominal, &robust, n, *pass_tables, *pass_family, out)?;
            continue;
        }
        let (sn, sr) = tables(s);
        let rows = ma_eval::scenarios::run(s, &lib, sn, sr, n, out)?;
        if let (Some(k), "paper") = (mavlink, s) {
            let k = (*k).clamp(1, n);
            let flights = ma_eval::scenarios::mavlink_sample(
                &lib,
                &library_path,
                k,
                *mavlink_speedup,
                &out.join("mavlink"),
            )?;
            let md = ma_eval::scenarios::mavlink_report(&flights, &rows, *mavlink_speedup);
            let path = out.join("paper.md");
            let mut text = std::fs::read_to_string(&path)?;
            text.push_str(&md);
            std::fs::write(&path, text)?;
        }
    }
    Ok(())
}
