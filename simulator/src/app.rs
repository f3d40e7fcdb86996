//! `xcell-sim`'s command line: the X-Cell 60 simulator as a MAVLink vehicle (default), and
//! its tools. A library module so that `ma-agent` can run the same simulator as its bundled
//! vehicle when installed alone (`ma-agent xcell-sim ...`).

use crate::disturbance::DisturbanceConfig;
use crate::link::{serve, LinkConfig};
use crate::model::Model;
use crate::sensors::SensorConfig;
use crate::trim::{modes, trim, TrimSpec};
use crate::vehicle::{Airborne, Home, Vehicle, VehicleConfig};
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use serde_json::json;
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "xcell-sim",
    version,
    about = "X-Cell 60 helicopter simulator (Gavrilets model) that flies like an ArduPilot trad-heli",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Trim the model for steady level flight and print attitude, controls and modes.
    Trim(TrimArgs),
    /// Physics and campaign timings.
    Bench(BenchArgs),
    /// Fly every trim and maneuver of the catalogue many times under disturbances and write
    /// the characterized library (mean and maximal deviation of each primitive).
    Characterize(CharacterizeArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Listen for MAVLink TCP clients here (repeatable). Default 127.0.0.1:5760 unless
    /// only --udp is given.
    #[arg(long, value_name = "ADDR:PORT")]
    tcp: Vec<SocketAddr>,
    /// Also stream to this UDP peer and accept its messages (like SITL's --out; repeatable).
    #[arg(long, value_name = "ADDR:PORT")]
    udp: Vec<SocketAddr>,
    /// An endpoint in pymavlink's (mavutil's) syntax, the agent's `--connect` syntax seen
    /// from the vehicle: `tcpin:ADDR:PORT` (or `tcp:`) listens as --tcp does,
    /// `udpout:ADDR:PORT` (or `udp:`) streams to a peer as --udp does (repeatable).
    #[arg(long, value_name = "URL")]
    endpoint: Vec<String>,
    /// Run simulated time this many times faster than real time.
    #[arg(long, default_value_t = 1.0)]
    speedup: f64,
    /// Start in trimmed forward flight: north, east (m), altitude (m), heading (deg), speed (m/s).
    #[arg(long, value_name = "N,E,ALT,HEADING_DEG,SPEED")]
    airborne: Option<String>,
    /// Home position: latitude, longitude (deg), altitude AMSL (m). Default: SITL's CMAC.
    #[arg(long, value_name = "LAT,LON,ALT")]
    home: Option<String>,
    /// Seed of every random process (turbulence, sensor noise, parameter spread).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steady wind: speed (m/s) and the direction it blows FROM (deg), like SIM_WIND_SPD/DIR.
    #[arg(long, value_name = "SPEED,FROM_DEG")]
    wind: Option<String>,
    /// Turbulence intensity (Dryden-type, standard deviation per axis), m/s.
    #[arg(long, default_value_t = 0.0)]
    gust: f64,
    /// Relative spread of the physical parameters (mass, inertias, rotor), e.g. 0.05.
    #[arg(long, default_value_t = 0.0)]
    param_spread: f64,
    /// The velocity control system's gains as JSON (fields of `autopilot::Gains`; missing
    /// ones keep their defaults), for a vehicle tuned otherwise, e.g.
    /// '{"ref_accel_m_s2":2.0,"ref_jerk_m_s3":6.0,"k_col2yaw":0.0}' (the stop-19 loop).
    #[arg(long, value_name = "JSON")]
    gains: Option<String>,
    /// Navigation-error model: rtk (default), gps, or perfect.
    #[arg(long, default_value = "rtk")]
    sensors: String,
    /// No motor interlock: the rotor runs up as soon as the vehicle is armed.
    #[arg(long)]
    no_interlock: bool,
    /// MAVLink 2 signing from the start with the key in this file (32 bytes, or 64 hex
    /// digits): every frame sent is signed, unsigned or badly signed frames are dropped
    /// (ArduPilot with a key set). Without it a SETUP_SIGNING message can set one.
    #[arg(long, value_name = "FILE", conflicts_with = "passphrase")]
    signing_key: Option<PathBuf>,
    /// MAVLink 2 signing with the SHA-256 of this passphrase as the key (what MAVProxy's
    /// `signing setup PASSPHRASE` sends).
    #[arg(long)]
    passphrase: Option<String>,
    /// Keep what ArduPilot keeps in storage across a reboot in this directory: the signing
    /// key a SETUP_SIGNING set (`DIR/signing.key`), used at the next start unless
    /// --signing-key or --passphrase is given.
    #[arg(long, value_name = "DIR")]
    state: Option<PathBuf>,
    /// Accept MAVLink only from this ground-station system id (and our own, a companion
    /// computer's): MAV_GCS_SYSID with MAV_OPTIONS bit 0, as ArduPilot (older SYSID_MYGCS
    /// with SYSID_ENFORCE).
    #[arg(long, value_name = "SYSID", value_parser = clap::value_parser!(u8).range(1..))]
    gcs_sysid: Option<u8>,
    /// Write every frame sent and received to this telemetry log (.tlog).
    #[arg(long, value_name = "FILE")]
    tlog: Option<PathBuf>,
    /// MAVLink system id.
    #[arg(long, default_value_t = 1)]
    sysid: u8,
    /// Request mission items with MISSION_REQUEST_INT (ArduPilot uses MISSION_REQUEST).
    #[arg(long)]
    mission_request_int: bool,
    /// Set a parameter at start, e.g. --param H_RSC_RUNUP_TIME=2 (repeatable).
    #[arg(long, value_name = "NAME=VALUE")]
    param: Vec<String>,
    /// Stop after this many simulated seconds.
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// No position estimate (LOCAL_POSITION_NED, GLOBAL_POSITION_INT, HOME_POSITION) and
    /// no arming for this long after boot, s of vehicle time (ArduPilot's EKF takes 20-40 s).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    ekf_delay: f64,
    /// Arming refused ("Arm: Gyros inconsistent") for this long after boot, s of vehicle time.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    prearm_fail: f64,
    /// Exit when standard input closes: for a parent process that runs the simulator
    /// (ma-agent's bundled vehicle), so that it does not outlive a parent killed with
    /// SIGKILL (the pipe closes with the parent, whatever killed it).
    #[arg(long)]
    exit_with_stdin: bool,
    /// Laxer than ArduPilot, for quick experiments: stream telemetry to a new link before it
    /// asks, take RC overrides from any system id, allow GUIDED while the rotor runs up.
    /// Without it the simulator is as strict as ArduCopter.
    #[arg(long, conflicts_with = "strict")]
    lenient: bool,
    /// As strict as ArduCopter (the default; see --lenient): streams only once asked, per
    /// link; RC overrides only from MAV_GCS_SYSID; GUIDED refused while the rotor runs up.
    #[arg(long)]
    strict: bool,
}

#[derive(Args, Debug)]
struct TrimArgs {
    /// Forward speed along the heading, m/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    u: f64,
    /// Speed to the right, m/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    v: f64,
    /// Turn rate, rad/s (positive: clockwise seen from above).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    r: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct CharacterizeArgs {
    /// Library file to write (TOML); a markdown comparison with the paper goes next to it.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Executions of each primitive.
    #[arg(long, default_value_t = 100)]
    runs: usize,
    /// Campaign seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Which primitives: `paper` (the reproduction's 20 trims and 48 maneuvers, compared
    /// with the paper's sample rows in NAME-vs-paper.md), `envelope` (the full-envelope
    /// catalogue up to 10 m/s, listed in NAME.md) or `envelope-corners` (the envelope plus
    /// the corner maneuvers its screening left out, for screening again; not a shipped
    /// library).
    #[arg(long, default_value = "paper")]
    catalog: String,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Simulated seconds for the physics timing.
    #[arg(long, default_value_t = 600.0)]
    seconds: f64,
}

fn numbers(s: &str, n: &[usize], what: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what}: expected comma-separated numbers, got {s:?}"))?;
    if !n.contains(&v.len()) || v.iter().any(|x| !x.is_finite()) {
        bail!("{what}: expected {n:?} finite numbers, got {s:?}");
    }
    Ok(v)
}

fn vehicle_config(a: &RunArgs) -> Result<VehicleConfig> {
    let mut cfg = VehicleConfig {
        interlock: !a.no_interlock,
        seed: a.seed,
        system_id: a.sysid,
        mission_request_int: a.mission_request_int,
        ekf_ready_after_s: a.ekf_delay,
        prearm_fail_until_s: a.prearm_fail,
        lenient: a.lenient,
        ..Default::default()
    };
    if !(a.ekf_delay >= 0.0 && a.prearm_fail >= 0.0) {
        bail!("--ekf-delay and --prearm-fail must be non-negative seconds");
    }
    if let Some(h) = &a.home {
        let v = numbers(h, &[3, 4], "--home")?;
        if v[0].abs() > 90.0 || v[1].abs() > 180.0 {
            bail!("--home: latitude must be within +/-90 and longitude within +/-180 deg");
        }
        cfg.home = Home {
            lat_deg: v[0],
            lon_deg: v[1],
            alt_amsl_m: v[2],
        };
    }
    if let Some(s) = &a.airborne {
        let v = numbers(s, &[5], "--airborne")?;
        if v[2] < 1.0 {
            bail!("--airborne: altitude must be at least 1 m, got {}", v[2]);
        }
        if !(0.0..=10.0).contains(&v[4]) {
            bail!("--airborne: speed must be within 0..10 m/s, got {}", v[4]);
        }
        cfg.airborne = Some(Airborne {
            north_m: v[0],
            east_m: v[1],
            alt_m: v[2],
            heading_deg: v[3],
            speed_m_s: v[4],
        });
    }
    let mut dist = DisturbanceConfig::default();
    if let Some(w) = &a.wind {
        let v = numbers(w, &[2], "--wind")?;
        let from = v[1].to_radians();
        // Air moves toward the opposite of where it comes from.
        dist.wind_ned_m_s = [-v[0] * from.cos(), -v[0] * from.sin(), 0.0];
    }
    if !(0.0..=10.0).contains(&a.gust) {
        bail!("--gust must be within 0..10 m/s");
    }
    dist.gust_sigma_m_s = a.gust;
    if !(0.0..=0.3).contains(&a.param_spread) {
        bail!("--param-spread must be within 0..0.3");
    }
    dist.param_spread = a.param_spread;
    cfg.disturbances = dist;
    if let Some(json) = &a.gains {
        cfg.gains = gains_from_json(json)?;
    }
    cfg.sensors = match a.sensors.as_str() {
        "rtk" => SensorConfig::default(),
        "gps" => SensorConfig {
            pos_sigma_m: 0.05,
            vel_sigma_m_s: 0.02,
            att_sigma_rad: 0.1_f64.to_radians(),
            ..SensorConfig::default()
        },
        "perfect" => SensorConfig::perfect(),
        other => bail!("--sensors: expected rtk, gps or perfect, got {other:?}"),
    };
    Ok(cfg)
}

enum Transport {
    Tcp,
    Udp,
}

/// `--endpoint URL` in mavutil's syntax, from the vehicle's side.
fn endpoint(url: &str) -> Result<(Transport, SocketAddr)> {
    use ma_link::address::Address;
    let (kind, hostport) = match Address::for_vehicle(url).context("--endpoint")? {
        Address::TcpIn(hp) => (Transport::Tcp, hp),
        Address::UdpOut(hp) => (Transport::Udp, hp),
        other => bail!("--endpoint {url:?}: {other} is not a vehicle endpoint"),
    };
    let addr = hostport
        .parse()
        .with_context(|| format!("--endpoint {url:?}: {hostport:?} is not ADDR:PORT"))?;
    Ok((kind, addr))
}

/// `Gains` from JSON: the given fields over the defaults; unknown fields are refused.
pub fn gains_from_json(json: &str) -> Result<crate::autopilot::Gains> {
    use crate::autopilot::Gains;
    let over: serde_json::Value =
        serde_json::from_str(json).with_context(|| format!("--gains {json:?}: not JSON"))?;
    let Some(over) = over.as_object() else {
        bail!("--gains {json:?}: expected a JSON object of gain names and numbers");
    };
    let mut g = serde_json::to_value(Gains::default()).expect("gains to JSON");
    for (k, v) in over {
        if g.get(k).is_none() {
            bail!("--gains: unknown gain {k:?}");
        }
        if !v.as_f64().is_some_and(f64::is_finite) {
            bail!("--gains: {k} must be a finite number");
        }
        g[k] = v.clone();
    }
    serde_json::from_value(g).context("--gains")
}

fn run(a: RunArgs) -> Result<()> {
    if !(a.speedup > 0.0 && a.speedup <= 10_000.0) {
        bail!("--speedup must be within (0, 10000]");
    }
    let cfg = vehicle_config(&a)?;
    let mut vehicle = Vehicle::new(cfg);
    for p in &a.param {
        let (name, value) = p
            .split_once('=')
            .with_context(|| format!("--param: expected NAME=VALUE, got {p:?}"))?;
        let value: f32 = value
            .trim()
            .parse()
            .with_context(|| format!("--param {name}: not a number"))?;
        let Some(id) = crate::vehicle::params::Params::id(name.trim()) else {
            bail!("--param: unknown parameter {name:?}");
        };
        if !vehicle.params.set(id, value) {
            bail!("--param {name}: {value} is not a finite number");
        }
    }
    if let Some(id) = a.gcs_sysid {
        vehicle
            .params
            .set(crate::vehicle::params::P::MavGcsSysid, id as f32);
        vehicle
            .params
            .set(crate::vehicle::params::P::MavOptions, 1.0);
    }
    let (mut tcp, mut udp) = (a.tcp.clone(), a.udp.clone());
    for url in &a.endpoint {
        let (kind, addr) = endpoint(url)?;
        match kind {
            Transport::Tcp => tcp.push(addr),
            Transport::Udp => udp.push(addr),
        }
    }
    if tcp.is_empty() && udp.is_empty() {
        tcp.push("127.0.0.1:5760".parse().expect("valid address"));
    }
    let link = LinkConfig {
        tcp,
        udp,
        speedup: a.speedup,
        tlog: a.tlog.clone(),
        duration_s: a.duration,
        signing_key: ma_link::signing::key_from_args(
            a.signing_key.as_deref(),
            a.passphrase.as_deref(),
        )?,
        state_dir: a.state.clone(),
    };
    if a.exit_with_stdin {
        std::thread::spawn(|| {
            let mut sink = [0u8; 256];
            let mut stdin = std::io::stdin();
            while matches!(std::io::Read::read(&mut stdin, &mut sink), Ok(n) if n > 0) {}
            eprintln!("xcell-sim: standard input closed (--exit-with-stdin): exiting");
            std::process::exit(0);
        });
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the runtime")?;
    rt.block_on(serve(vehicle, link))
}

fn trim_cmd(a: TrimArgs) -> Result<()> {
    let m = Model::default();
    let t = trim(
        &m,
        TrimSpec {
            u_m_s: a.u,
            v_m_s: a.v,
            r_rad_s: a.r,
        },
    )?;
    let ms = modes(&m, &t);
    if a.json {
        let out = json!({
            "u_m_s": a.u, "v_m_s": a.v, "r_rad_s": a.r,
            "roll_deg": t.roll_rad.to_degrees(),
            "pitch_deg": t.pitch_rad.to_degrees(),
            "collective_rad": t.controls.col_rad,
            "tail_rad": t.controls.tail_rad,
            "lat_rad": t.controls.lat_rad,
            "lon_rad": t.controls.lon_rad,
            "throttle": t.throttle,
            "q_mr_nm": t.q_mr_nm,
            "thrust_n": t.thrust_n,
            "a1_rad": t.a1_rad,
            "b1_rad": t.b1_rad,
            "residual": t.residual,
            "modes": ms,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("trim u={} m/s v={} m/s r={} rad/s", a.u, a.v, a.r);
        println!(
            "  roll {:+.2} deg  pitch {:+.2} deg",
            t.roll_rad.to_degrees(),
            t.pitch_rad.to_degrees()
        );
        println!(
            "  collective {:.4} rad  tail {:.4} rad  lat {:+.4} rad  lon {:+.4} rad",
            t.controls.col_rad, t.controls.tail_rad, t.controls.lat_rad, t.controls.lon_rad
        );
        println!(
            "  throttle {:.3}  Q_mr {:.2} N m  thrust {:.1} N",
            t.throttle, t.q_mr_nm, t.thrust_n
        );
        println!("  rotor-body and rigid-body modes (open loop):");
        for md in ms {
            println!(
                "    {:+8.3} {:+8.3}j  wn {:6.2} rad/s  zeta {:.3}",
                md.re, md.im, md.wn_rad_s, md.zeta
            );
        }
    }
    Ok(())
}

const PAPER_SAMPLES: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../automaton/tests/fixtures/paper-samples.toml"
));

fn characterize_cmd(a: CharacterizeArgs) -> Result<()> {
    use crate::characterize::{
        characterize, comparison_markdown, summary_markdown, CampaignConfig,
    };
    if !(2..=10_000).contains(&a.runs) {
        bail!("--runs must be within 2..10000");
    }
    let Some(catalog) = automaton::catalog::Catalog::by_name(&a.catalog) else {
        bail!(
            "--catalog {:?}: expected paper, envelope or envelope-corners",
            a.catalog
        );
    };
    let paper_catalog = a.catalog == "paper";
    if let Some(t) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global()
            .context("--threads")?;
    }
    let cfg = CampaignConfig {
        runs: a.runs,
        seed: a.seed,
        catalog,
        ..Default::default()
    };
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} characterize [{bar:40}] {pos}/{len} runs ({eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let lib = characterize(&cfg, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&a.out, lib.to_toml())
        .with_context(|| format!("writing {}", a.out.display()))?;
    let stem = a
        .out
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("library");
    let (md_path, md) = if paper_catalog {
        let paper = automaton::library::Library::parse(
            PAPER_SAMPLES,
            std::path::Path::new("paper-samples.toml"),
        )?;
        (
            a.out.with_file_name(format!("{stem}-vs-paper.md")),
            comparison_markdown(&lib, &paper, &cfg),
        )
    } else {
        (
            a.out.with_file_name(format!("{stem}.md")),
            summary_markdown(&lib, &cfg),
        )
    };
    std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))?;
    let runs = (lib.trims.len() + lib.maneuvers.len()) * a.runs;
    eprintln!(
        "characterized {} trims and {} maneuvers ({runs} runs) in {wall:.1} s on {} threads; wrote {} and {}",
        lib.trims.len(),
        lib.maneuvers.len(),
        rayon::current_num_threads(),
        a.out.display(),
        md_path.display()
    );
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
    crate::bench::physics(a.seconds)
}

/// Errors print as one line with their cause chain (`{:#}`), whatever RUST_BACKTRACE says:
/// they are expected outcomes (a refused arming, a bad mission file), not crashes.
pub fn main_from<I, T>(args: I) -> std::process::ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    match real_main(Cli::parse_from(args)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xcell-sim: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn real_main(cli: Cli) -> Result<()> {
    // try_init: a host program (ma-agent) may have set a subscriber already.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .try_init();
    match cli.command {
        Some(Command::Trim(a)) => trim_cmd(a),
        Some(Command::Bench(a)) => bench(a),
        Some(Command::Characterize(a)) => characterize_cmd(a),
        None => run(cli.run),
    }
}
