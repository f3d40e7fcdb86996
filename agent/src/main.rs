//! `ma-agent`: fly a waypoint mission with the maneuver-automaton policy over MAVLink.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
    Fly {
        /// The mission file (omit with --from-vehicle).
        #[arg(
            required_unless_present = "from_vehicle",
            conflicts_with = "from_vehicle"
        )]
        mission: Option<PathBuf>,
        /// Download the mission from the vehicle (mission protocol) instead of a file.
        #[arg(long)]
        from_vehicle: bool,
        /// Vehicle connection (pymavlink style: tcp:HOST:PORT, udpin:HOST:PORT,
        /// udpout:HOST:PORT, serial:DEVICE:BAUD). Without it, the bundled simulator is
        /// started on a free loopback port, configured by MISSION's NAME.sim.toml sidecar.
        #[arg(long)]
        connect: Option<String>,
        /// Cost table file (default: the cached table of --library for --policy, built on
        /// first use).
        #[arg(long)]
        table: Option<PathBuf>,
        /// Primitive library: `envelope` (default: the built-in full-envelope library up to
        /// 10 m/s, cost-tables/library/xcell-envelope.toml), `paper` (the paper's 3 m/s
        /// library, cost-tables/library/xcell.toml) or a library file.
        #[arg(long)]
        library: Option<PathBuf>,
        /// robust (Eq. 15), nominal (Eq. 7), wpnav (ArduPilot-like waypoint navigation:
        /// WPNAV_SPEED 10 m/s, WPNAV_ACCEL 2.5 m/s^2, corners at WPNAV_RADIUS 2 m) or pursuit
        /// (the conventional baseline: turn to the goal, fly at it, stop).
        #[arg(long, default_value = "robust")]
        policy: String,
        /// Acceptance radius when the mission gives none, m.
        #[arg(long, default_value_t = 0.5)]
        radius: f64,
        /// Speed-up of the bundled simulator (default: the sidecar's, else 10).
        #[arg(long)]
        speedup: Option<f64>,
        /// Refuse waypoints farther than this from home, m.
        #[arg(long, default_value_t = 1000.0)]
        max_range: f64,
        /// Give up after this much flight time, s (vehicle time).
        #[arg(long, default_value_t = 600.0)]
        timeout: f64,
        /// Our MAVLink system and component ids.
        #[arg(long, default_value_t = 1)]
        sysid: u8,
        #[arg(long, default_value_t = 191)]
        compid: u8,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Write flight.csv (state, commands, decisions) and flight.svg (flown over planned) here.
        #[arg(long, value_name = "DIR")]
        record: Option<PathBuf>,
        /// Control rate, Hz (vehicle time): state is requested at this rate and every state
        /// message is answered with a set-point.
        #[arg(long, default_value_t = 20.0)]
        rate: f64,
        /// Reach every waypoint in hover. By default an intermediate waypoint without a hold
        /// time is passed through: reached on entering its acceptance radius at any speed.
        #[arg(long)]
        stop_at_waypoints: bool,
        /// How long to wait for the vehicle to be flyable, s: heartbeat, home position,
        /// position estimate (ArduPilot has none for its first 20-40 s), pre-arm checks;
        /// arming is retried on pre-arm failures until then.
        #[arg(long, default_value_t = 120.0)]
        ready_timeout: f64,
        /// Fly the whole mission even if the journal ($MA_JOURNAL_DIR, default
        /// ~/.cache/ma-guidance/journal) says an earlier, interrupted run reached some of it.
        #[arg(long)]
        restart: bool,
        /// Fly intermediate waypoints with the hover table and a look-ahead instead of
        /// pass-through tables. By default every intermediate waypoint without a hold is
        /// flown with a pass-through table (its goal: entering the waypoint's circle at
        /// any speed, valued by what follows) from the precomputed family shared by every
        /// mission (4 next distances x 12 turns; each member built on first use and
        /// cached, so missions whose waypoints round to members already built start at
        /// once).
        #[arg(long)]
        no_pass_tables: bool,
        /// The default: pass-through tables from the precomputed family.
        #[arg(long, conflicts_with_all = ["no_pass_tables", "exact_pass_tables"])]
        pass_family: bool,
        /// Solve this mission's own pass-through tables (exact turns and distances, each
        /// valued by the rest of the mission; cached by content) instead of taking the
        /// family's.
        #[arg(long, conflicts_with = "no_pass_tables")]
        exact_pass_tables: bool,
        /// With --connect, pass-through tables that are not cached build in the background,
        /// from when the mission is known, while the vehicle arms and takes off. If they
        /// are still building this long after the take-off, s, the mission starts with the
        /// hover table and a look-ahead and switches to them when they are ready (the
        /// vehicle is never kept waiting longer); at the end the agent finishes them, for
        /// the next flight, unless interrupted. The bundled simulator started by `fly`
        /// waits for them.
        #[arg(long, value_name = "S", default_value_t = 5.0)]
        pass_wait: f64,
        /// Fly a mission that has items the agent does not fly (the error lists them by
        /// line; DO_CHANGE_SPEED among them), leaving them out with a warning each.
        #[arg(long)]
        skip_unsupported: bool,
        /// A DO_JUMP that repeats for ever (repeat -1) is followed until this lap; the
        /// mission then goes on after it (Ctrl-C ends it earlier, in hover).
        #[arg(long, value_name = "N", default_value_t = 100)]
        max_laps: u32,
        /// The vehicle's speed limit, m/s: trims of the library faster than this are not
        /// flown (the tables of the reduced library are built on first use and cached),
        /// set-points are clamped to it, and wpnav's WPNAV_SPEED is at most this. Default:
        /// the library's envelope (10 m/s for `envelope`, 3 m/s for `paper`).
        #[arg(long, value_name = "M_S")]
        max_speed: Option<f64>,
        /// MAVLink 2 signing with the key in this file (32 bytes, or 64 hex digits): every
        /// frame sent is signed and only validly signed frames are heard (the vehicle must
        /// have the key: `xcell-sim --signing-key`, MAVProxy's `signing setup`).
        #[arg(long, value_name = "FILE", conflicts_with = "passphrase")]
        signing_key: Option<PathBuf>,
        /// MAVLink 2 signing with the SHA-256 of this passphrase as the key (as MAVProxy's
        /// `signing setup PASSPHRASE`).
        #[arg(long)]
        passphrase: Option<String>,
    },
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
    Characterize {
        /// Vehicle connection (as `fly --connect`). Without it, the bundled simulator.
        #[arg(long)]
        connect: Option<String>,
        /// The library to write (TOML); the report goes beside it as .md.
        #[arg(long, value_name = "LIB.toml")]
        out: PathBuf,
        /// Which primitives: `paper`, `envelope`, `course` (for a course-frame vehicle such
        /// as ArduPilot's GUIDED) or a library file (its trims' commands and its maneuvers'
        /// links).
        #[arg(long, default_value = "paper")]
        catalog: String,
        /// The command frame the primitives are flown and measured in: `body` (body
        /// velocity and yaw rate) or `course` (NED velocity about a course heading the
        /// agent turns at r; the yaw follows). Default: `course` for the `course`
        /// catalogue, a library file's own, else `body`.
        #[arg(long)]
        frame: Option<automaton::frame::CommandFrame>,
        /// Only these trim ids (comma-separated) and the maneuvers between them.
        #[arg(long, value_delimiter = ',', value_name = "IDS")]
        only: Vec<u32>,
        /// Executions of each primitive.
        #[arg(long, default_value_t = 10)]
        runs: usize,
        /// Safety box around home: +/- N_M north, +/- E_M east, altitudes ALT_MIN_M to
        /// ALT_MAX_M above home (the campaign flies at the middle one). Leaving it commands
        /// a hover, then RTL.
        #[arg(
            long = "box",
            value_name = "N_M,E_M,ALT_MIN_M,ALT_MAX_M",
            default_value = "60,60,5,30"
        )]
        safety_box: agent::characterize::SafetyBox,
        /// Continue the journal of an interrupted campaign: finished runs are not flown again.
        #[arg(long)]
        resume: bool,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Speed-up of the bundled simulator.
        #[arg(long)]
        speedup: Option<f64>,
        /// Seed of the bundled simulator.
        #[arg(long)]
        seed: Option<u64>,
        /// State rate asked of the vehicle, Hz (vehicle time).
        #[arg(long, default_value_t = 50.0)]
        rate: f64,
        /// Flight in the start trim before measuring or stepping, s.
        #[arg(long, default_value_t = 8.0)]
        settle: f64,
        /// Trim measurement window, s.
        #[arg(long, default_value_t = 10.0)]
        window: f64,
        /// Longest maneuver before a run counts as not settling, s.
        #[arg(long, default_value_t = 25.0)]
        max_maneuver: f64,
        #[arg(long, default_value_t = 1)]
        sysid: u8,
        #[arg(long, default_value_t = 191)]
        compid: u8,
        /// How long to wait for the vehicle to be flyable, s.
        #[arg(long, default_value_t = 120.0)]
        ready_timeout: f64,
        /// MAVLink 2 signing with the key in this file (32 bytes, or 64 hex digits): every
        /// frame sent is signed and only validly signed frames are heard (the vehicle must
        /// have the key: `xcell-sim --signing-key`, MAVProxy's `signing setup`).
        #[arg(long, value_name = "FILE", conflicts_with = "passphrase")]
        signing_key: Option<PathBuf>,
        /// MAVLink 2 signing with the SHA-256 of this passphrase as the key (as MAVProxy's
        /// `signing setup PASSPHRASE`).
        #[arg(long)]
        passphrase: Option<String>,
    },
    /// Guidance-core step cost and state-to-set-point latency over loopback.
    Bench {
        #[arg(long, default_value_t = 1000)]
        samples: usize,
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
    /// and how big, or clear it.
    Cache {
        #[command(subcommand)]
        action: CacheAction,
    },
}

#[derive(Subcommand, Debug)]
enum CacheAction {
    /// Every cached table: file, size, library and kind (hover or pass-through), and the
    /// total.
    List {
        /// One JSON object: `dir`, `tables` (`path`, `bytes`, `library`, `kind`,
        /// `modified_s`), `total_bytes`.
        #[arg(long)]
        json: bool,
    },
    /// Remove every cached table (except one another process is building now).
    Clear,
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
    let command = Cli::parse().command;
    if let Command::Eval { args } = &command {
        return run_eval(args);
    }
    if let Command::Characterize {
        connect,
        out,
        catalog,
        frame,
        only,
        runs,
        safety_box,
        resume,
        json,
        speedup,
        seed,
        rate,
        settle,
        window,
        max_maneuver,
        sysid,
        compid,
        ready_timeout,
        signing_key,
        passphrase,
    } = command
    {
        if runs == 0 {
            anyhow::bail!("--runs must be at least 1");
        }
        if !(1.0..=100.0).contains(&rate) {
            anyhow::bail!("--rate must be within 1..100 Hz");
        }
        for (name, v) in [
            ("--settle", settle),
            ("--window", window),
            ("--max-maneuver", max_maneuver),
        ] {
            if !(v.is_finite() && v >= 1.0) {
                anyhow::bail!("{name} must be at least 1 s");
            }
        }
        let opts = agent::characterize::CharacterizeOptions {
            connect,
            out,
            catalog,
            frame,
            only,
            runs,
            safety_box,
            resume,
            speedup,
            seed,
            rate_hz: rate,
            settle_s: settle,
            window_s: window,
            max_maneuver_s: max_maneuver,
            system_id: sysid,
            component_id: compid,
            ready_timeout: std::time::Duration::try_from_secs_f64(ready_timeout)
                .ok()
                .filter(|d| !d.is_zero())
                .ok_or_else(|| {
                    anyhow::anyhow!("--ready-timeout must be a positive number of seconds")
                })?,
            signing: agent::link::SigningArg::from_options(signing_key, passphrase),
        };
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let summary = rt.block_on(agent::characterize::characterize(opts))?;
        if json {
            println!("{}", serde_json::to_string_pretty(&summary)?);
        } else {
            println!(
                "{}: {}",
                if summary.complete { "DONE" } else { "STOPPED" },
                summary.message
            );
            if let (Some(l), Some(r)) = (&summary.library, &summary.report) {
                println!("  wrote {} and {}", l.display(), r.display());
            }
        }
        if !summary.complete {
            std::process::exit(2);
        }
        return Ok(());
    }
    if let Command::Identity { connect } = &command {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        return rt.block_on(async {
            let link =
                agent::link::Link::connect(connect, 255, 191, std::time::Duration::from_secs(10))
                    .await?;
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
                None => {
                    eprintln!("ma-agent: no built-in library was characterized on this vehicle")
                }
            }
            Ok(())
        });
    }
    if let Command::Cache { action } = &command {
        return cache_command(action);
    }
    if let Command::Bench { samples } = command {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        return rt.block_on(agent::bench::run(samples.max(10)));
    }
    let Command::Fly {
        mission,
        from_vehicle: _,
        connect,
        table,
        library,
        policy,
        radius,
        speedup,
        max_range,
        timeout,
        sysid,
        compid,
        json,
        record,
        rate,
        stop_at_waypoints,
        ready_timeout,
        restart,
        no_pass_tables,
        pass_family: _,
        exact_pass_tables,
        pass_wait,
        skip_unsupported,
        max_laps,
        max_speed,
        signing_key,
        passphrase,
    } = command
    else {
        unreachable!("bench handled above")
    };
    if !(radius > 0.0 && radius.is_finite()) {
        anyhow::bail!("--radius must be a positive number of metres");
    }
    if !(1.0..=100.0).contains(&rate) {
        anyhow::bail!(
            "--rate must be within 1..100 Hz (ArduPilot asks for at least 1 Hz set-points)"
        );
    }
    let opts = agent::fly::FlyOptions {
        mission,
        connect,
        policy,
        table,
        library,
        radius_m: radius,
        speedup,
        max_range_m: max_range,
        timeout_s: timeout,
        system_id: sysid,
        component_id: compid,
        record,
        rate_hz: rate,
        stop_at_waypoints,
        ready_timeout: std::time::Duration::try_from_secs_f64(ready_timeout)
            .ok()
            .filter(|d| !d.is_zero())
            .ok_or_else(|| {
                anyhow::anyhow!("--ready-timeout must be a positive number of seconds")
            })?,
        restart,
        pass_tables: !no_pass_tables && !stop_at_waypoints,
        pass_family: !exact_pass_tables,
        pass_wait: std::time::Duration::try_from_secs_f64(pass_wait)
            .map_err(|_| anyhow::anyhow!("--pass-wait must be a number of seconds >= 0"))?,
        skip_unsupported,
        max_laps,
        max_speed_m_s: max_speed,
        signing: agent::link::SigningArg::from_options(signing_key, passphrase),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let summary = rt.block_on(agent::fly::fly(opts))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {} in {:.2} s, final error {}",
            if summary.reached {
                "REACHED"
            } else {
                "NOT REACHED"
            },
            summary.message,
            summary.flight_time_s,
            summary
                .final_error_m
                .map_or("-".into(), |e| format!("{e:.2} m"))
        );
        for w in &summary.waypoints {
            println!(
                "  waypoint {}: {}  flown {}  table predicted {}  error {}",
                w.index + 1,
                if w.reached { "reached" } else { "missed" },
                w.flown_time_s.map_or("-".into(), |t| format!("{t:.2} s")),
                w.predicted_time_s
                    .map_or("-".into(), |t| format!("{t:.2} s")),
                w.error_m.map_or("-".into(), |e| format!("{e:.2} m")),
            );
        }
    }
    if !summary.reached {
        std::process::exit(2);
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

/// `ma-agent cache list|clear`. Output closed early (`| head`) is not an error.
fn cache_command(action: &CacheAction) -> Result<()> {
    use std::io::Write;
    match write_cache(action, &mut std::io::stdout().lock()) {
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            Ok(())
        }
        r => r.and_then(|()| Ok(std::io::stdout().flush()?)),
    }
}

fn write_cache(action: &CacheAction, out: &mut impl std::io::Write) -> Result<()> {
    use cost_tables::cache;
    let dir = cache::cache_dir();
    match action {
        CacheAction::List { json } => {
            let tables = cache::entries()
                .map_err(|e| anyhow::anyhow!("reading the table cache {}: {e}", dir.display()))?;
            let total: u64 = tables.iter().map(|t| t.bytes).sum();
            if *json {
                let v = serde_json::json!({"dir": dir, "tables": tables, "total_bytes": total});
                writeln!(out, "{v}")?;
                return Ok(());
            }
            writeln!(out, "{}", dir.display())?;
            for t in &tables {
                writeln!(
                    out,
                    "{:>9.1} MB  {:<16} {:<13} {}",
                    t.bytes as f64 / 1e6,
                    t.library.as_deref().unwrap_or("?"),
                    t.kind.as_deref().unwrap_or("unreadable"),
                    t.path.file_name().unwrap_or_default().to_string_lossy()
                )?;
            }
            writeln!(out, "{} tables, {:.1} MB", tables.len(), total as f64 / 1e6)?;
        }
        CacheAction::Clear => {
            let (n, bytes) = cache::clear()
                .map_err(|e| anyhow::anyhow!("clearing the table cache {}: {e}", dir.display()))?;
            writeln!(
                out,
                "removed {n} files, {:.1} MB, from {}",
                bytes as f64 / 1e6,
                dir.display()
            )?;
        }
    }
    Ok(())
}
