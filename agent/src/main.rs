//! `ma-agent`: fly a waypoint mission with the maneuver-automaton policy over MAVLink.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

mod cmd;

#[derive(Parser, Debug)]
#[command(
    name = "ma-agent",
    version,
    about = "Maneuver-automaton guidance agent (MAVLink, ArduPilot GUIDED)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fly a mission file (QGC WPL 110 .waypoints or QGroundControl .plan).
    Fly(cmd::fly::FlyArgs),
    /// The paper's experiment and the mission scenarios in-process (simulated time):
    /// runs `ma-eval` (installed or built beside `ma-agent`) with these arguments; `ma-agent
    /// eval --help` lists them.
    #[command(disable_help_flag = true)]
    Eval {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
    /// Characterize a primitive library on a MAVLink vehicle, over the link: every trim and
    /// maneuver of the catalogue flown RUNS times in GUIDED inside a safety box, measured
    /// from telemetry with the rules of `xcell-sim characterize`; writes LIB.toml, LIB.md
    /// and a journal (LIB.toml.journal) that --resume continues from.
    Characterize(cmd::characterize::CharacterizeArgs),
    /// Refine a library by the flights that flew it: every maneuver a `fly --record`
    /// flight ran to its end is one more run (`automaton::refine`): the mean displacement
    /// and its maximal deviation (Eq. 15's eps) from them; writes LIB.toml and LIB.md.
    Refine(cmd::refine::RefineArgs),
    /// Guidance-core step cost and state-to-set-point latency over loopback.
    Bench {
        #[arg(long, default_value_t = 1000)]
        samples: usize,
        /// Control rate the guidance is built for, Hz (as `fly --rate`).
        #[arg(long, default_value_t = 20.0)]
        rate: f64,
    },
    /// Print what a vehicle reports about itself (HEARTBEAT, AUTOPILOT_VERSION, the
    /// parameters that shape its response) as the `[meta.identity]` table a library
    /// characterized on it records, and which built-in library matches it.
    Identity {
        /// Vehicle connection (as `fly --connect`).
        #[arg(long)]
        connect: String,
    },
    /// The table cache ($MA_TABLE_CACHE, else ~/.cache/ma-guidance/tables): what is there
    /// and how big, clear it, or fill it ahead of the flights.
    Cache {
        #[command(subcommand)]
        action: cmd::cache::CacheAction,
    },
}

/// Errors print as one line with their cause chain (`{:#}`), whatever RUST_BACKTRACE says:
/// they are expected outcomes (a refused arming, a bad mission file), not crashes.
fn main() -> std::process::ExitCode {
    match real_main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ma-agent: error: {e:#}");
            if let Some(hint) = agent::link::signing_hint() {
                eprintln!("ma-agent: {hint}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}

fn real_main() -> Result<()> {
    // `ma-agent xcell-sim ARGS`: the bundled simulator inside this binary, started by
    // `fly` when no `xcell-sim` lies next to it (e.g. after `cargo install --path agent`).
    if std::env::args_os().nth(1).is_some_and(|a| a == "xcell-sim") {
        let code = simulator::app::main_from(std::env::args_os().skip(1));
        std::process::exit(if code == std::process::ExitCode::SUCCESS {
            0
        } else {
            1
        });
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Fly(args) => cmd::fly::run(args),
        Command::Characterize(args) => cmd::characterize::run(args),
        Command::Refine(args) => cmd::refine::run(args),
        Command::Eval { args } => run_eval(&args),
        Command::Identity { connect } => cmd::runtime()?.block_on(identity(&connect)),
        Command::Cache { action } => cmd::cache::run(&action),
        Command::Bench { samples, rate } => {
            cmd::check_rate(rate)?;
            cmd::runtime()?.block_on(agent::bench::run(samples.max(10), 1.0 / rate))
        }
    }
}

/// `ma-agent identity`: what the vehicle reports about itself, as a library's
/// `[meta.identity]` table, and the built-in library that matches it.
async fn identity(connect: &str) -> Result<()> {
    let link =
        agent::link::Link::connect(connect, 255, 191, std::time::Duration::from_secs(10)).await?;
    let id = agent::identity::read(&link, std::time::Duration::from_secs(5)).await;
    let mut identity = toml::map::Map::new();
    identity.insert("identity".into(), id.to_toml());
    let mut meta = toml::map::Map::new();
    meta.insert("meta".into(), toml::Value::Table(identity));
    print!("{}", toml::to_string(&meta)?);
    match agent::identity::matching_builtin(&id) {
        Some(b) => eprintln!(
            "ma-agent: the built-in library `{}` was characterized on this vehicle",
            b.name()
        ),
        None => eprintln!("ma-agent: no built-in library was characterized on this vehicle"),
    }
    Ok(())
}

/// `ma-agent eval ARGS`: the evaluation lives in its own binary (`ma-eval`, package
/// `eval/`), so the agent does not carry the experiment; it runs beside this one.
fn run_eval(args: &[std::ffi::OsString]) -> Result<()> {
    use anyhow::Context;
    let name = format!("ma-eval{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe()
        .context("locating ma-agent")?
        .with_file_name(&name);
    let exe = if beside.is_file() {
        beside
    } else {
        PathBuf::from(&name)
    };
    let status = std::process::Command::new(&exe)
        .args(args)
        .status()
        .with_context(|| {
            format!(
                "`ma-agent eval` runs {name}, not found beside ma-agent or on PATH \
                 (`cargo build --release --workspace --bins`, or `cargo install --path eval`)"
            )
        })?;
    std::process::exit(status.code().unwrap_or(1));
}
