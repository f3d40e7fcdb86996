//! `ma-agent characterize`.

use anyhow::{bail, Result};
use std::path::PathBuf;

/// `ma-agent characterize`'s arguments.
#[derive(clap::Args, Debug)]
pub struct CharacterizeArgs {
    /// Vehicle connection (as `fly --connect`). Without it, the bundled simulator.
    #[arg(long)]
    pub connect: Option<String>,
    /// The library to write (TOML); the report goes beside it as .md.
    #[arg(long, value_name = "LIB.toml")]
    pub out: PathBuf,
    /// Which primitives: `paper`, `envelope`, `course` (for a course-frame vehicle such
    /// as ArduPilot's GUIDED), `course-fast` (its turns at 4 m/s^2), `course-fine` (with
    /// course steps of 22.5 and 67.5 deg too), `course-wide` (course-fine with steps of
    /// 112.5 and 135 deg at 1-3 m/s), `course-starts` (starts from hover in 16
    /// directions) or a library file (its trims' commands and its maneuvers' links).
    #[arg(long, default_value = "paper", value_parser = catalog_arg)]
    pub catalog: String,
    /// The command frame the primitives are flown and measured in: `body` (body
    /// velocity and yaw rate) or `course` (NED velocity about a course heading the
    /// agent turns at r; the yaw follows). Default: `course` for the `course`
    /// catalogue, a library file's own, else `body`.
    #[arg(long)]
    pub frame: Option<automaton::frame::CommandFrame>,
    /// Course frame: every velocity set-point also carries the commanded velocity's
    /// acceleration (a turn's r x v) as feed-forward; the library records it and `fly`
    /// flies it so (ArduPilot GUIDED's velocity-acceleration input).
    #[arg(long)]
    pub accel_feedforward: bool,
    /// Course frame: the agent shapes every change of the commanded velocity itself,
    /// within ACCEL_M_S2 and JERK_M_S3, and sends it with its acceleration; the library
    /// records it (`[meta.command_shaping]`) and `fly` flies it so. For ArduPilot: a jerk
    /// under PSC_JERK_XY, an acceleration under the lean angle's (ANGLE_MAX).
    #[arg(long, value_name = "ACCEL_M_S2,JERK_M_S3", value_parser = shaping_arg)]
    pub shaping: Option<automaton::library::Shaping>,
    /// Only these trim ids (comma-separated) and the maneuvers between them.
    #[arg(long, value_delimiter = ',', value_name = "IDS")]
    pub only: Vec<u32>,
    /// Executions of each primitive.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Safety box around home: +/- N_M north, +/- E_M east, altitudes ALT_MIN_M to
    /// ALT_MAX_M above home (the campaign flies at the middle one). Leaving it commands
    /// a hover, then RTL.
    #[arg(
        long = "box",
        value_name = "N_M,E_M,ALT_MIN_M,ALT_MAX_M",
        default_value = "60,60,5,30"
    )]
    pub safety_box: agent::characterize::SafetyBox,
    /// Continue the journal of an interrupted campaign: finished runs are not flown again.
    #[arg(long)]
    pub resume: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Speed-up of the bundled simulator.
    #[arg(long)]
    pub speedup: Option<f64>,
    /// Seed of the bundled simulator.
    #[arg(long)]
    pub seed: Option<u64>,
    /// State rate asked of the vehicle, Hz (vehicle time).
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// Flight in the start trim before measuring or stepping, s.
    #[arg(long, default_value_t = 8.0)]
    pub settle: f64,
    /// Trim measurement window, s.
    #[arg(long, default_value_t = 10.0)]
    pub window: f64,
    /// Longest maneuver before a run counts as not settling, s.
    #[arg(long, default_value_t = 25.0)]
    pub max_maneuver: f64,
    /// Smallest half-width of a maneuver's settling band for u and v, m/s: a maneuver
    /// ends once (u, v) stay within this (or the end trim's own deviation, if larger) of
    /// the end trim's mean. 0.1 is the X-Cell's velocity control system
    /// (xcell-model.md 2.2); an autopilot whose velocity loop rings after a yaw swing
    /// (ArduPilot trad-heli GUIDED, about +/-0.25 m/s for 5 s) needs more, or every
    /// maneuver lasts as long as the ringing.
    #[arg(long, default_value_t = 0.1, value_name = "M_S")]
    pub band_uv: f64,
    /// How long a maneuver's centred 1-s average must stay in the end trim's band for it to
    /// count as settled, s (`automaton::steady::Rules::hold_s`). A settling is confirmed
    /// half a second (the average's half) plus this after its settling point, so the hold
    /// is part of every run's flight.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub hold: f64,
    /// Chain the runs: each maneuver steps from the trim the last one settled in (after
    /// `--dwell` in it) where the box has room for it and for braking, else flies its start
    /// trim from where the vehicle is until settled in its band (at most `--settle`), and
    /// repositions only when neither fits. A run not settled when the box runs out of room
    /// is flown again from a repositioned start.
    /// Without it every run starts from a hover repositioned to centre its path on home.
    #[arg(long)]
    pub chain: bool,
    /// Chained, the flight in the settled start trim before the step, s, counted from the
    /// settling point (confirming a settling takes 1.5 s of it with the default `--hold`:
    /// the 1-s hold and half the averaging window).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub dwell: f64,
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    #[arg(long, default_value_t = 191)]
    pub compid: u8,
    /// How long to wait for the vehicle to be flyable, s.
    #[arg(long, default_value_t = 120.0)]
    pub ready_timeout: f64,
    /// MAVLink 2 signing with the key in this file (32 bytes, or 64 hex digits): every
    /// frame sent is signed and only validly signed frames are heard (the vehicle must
    /// have the key: `xcell-sim --signing-key`, MAVProxy's `signing setup`).
    #[arg(long, value_name = "FILE", conflicts_with = "passphrase")]
    pub signing_key: Option<PathBuf>,
    /// MAVLink 2 signing with the SHA-256 of this passphrase as the key (as MAVProxy's
    /// `signing setup PASSPHRASE`).
    #[arg(long)]
    pub passphrase: Option<String>,
}

impl CharacterizeArgs {
    /// The options of the characterization, checked.
    fn options(self) -> Result<agent::characterize::CharacterizeOptions> {
        if self.runs == 0 {
            bail!("--runs must be at least 1");
        }
        super::check_rate(self.rate)?;
        for (name, v) in [
            ("--settle", self.settle),
            ("--window", self.window),
            ("--max-maneuver", self.max_maneuver),
        ] {
            if !(v.is_finite() && v >= 1.0) {
                bail!("{name} must be at least 1 s");
            }
        }
        if !(self.dwell.is_finite() && (0.0..=60.0).contains(&self.dwell)) {
            bail!("--dwell must be within 0..60 s");
        }
        if !(self.band_uv.is_finite() && (0.01..=2.0).contains(&self.band_uv)) {
            bail!("--band-uv must be within 0.01..2 m/s");
        }
        if !(self.hold.is_finite() && (0.1..=10.0).contains(&self.hold)) {
            bail!("--hold must be within 0.1..10 s");
        }
        Ok(agent::characterize::CharacterizeOptions {
            connect: self.connect,
            out: self.out,
            catalog: self.catalog,
            frame: self.frame,
            only: self.only,
            runs: self.runs,
            safety_box: self.safety_box,
            resume: self.resume,
            speedup: self.speedup,
            seed: self.seed,
            rate_hz: self.rate,
            settle_s: self.settle,
            window_s: self.window,
            max_maneuver_s: self.max_maneuver,
            band_uv_m_s: self.band_uv,
            hold_s: self.hold,
            chain: self.chain,
            dwell_s: self.dwell,
            system_id: self.sysid,
            component_id: self.compid,
            ready_timeout: super::ready_timeout(self.ready_timeout)?,
            signing: agent::link::SigningArg::from_options(self.signing_key, self.passphrase),
            accel_feedforward: self.accel_feedforward,
            shaping: self.shaping,
        })
    }
}

/// Characterizes, prints what was written (or `--json`); exit status 2 when stopped
/// before the catalogue was complete.
pub fn run(args: CharacterizeArgs) -> Result<()> {
    let json = args.json;
    let summary = super::runtime()?.block_on(agent::characterize::characterize(args.options()?))?;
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
    Ok(())
}

/// `--catalog`: a catalogue name or a library file that exists, checked when the command
/// line is parsed (a typo is refused with the names it could have meant).
fn catalog_arg(s: &str) -> Result<String, String> {
    use automaton::catalog::Catalog;
    if Catalog::NAMES.contains(&s) || std::path::Path::new(s).is_file() {
        Ok(s.to_string())
    } else {
        Err(format!(
            "`{s}` is neither a catalogue ({}) nor a library file",
            Catalog::NAMES.join(", ")
        ))
    }
}

/// `--shaping ACCEL_M_S2,JERK_M_S3`.
fn shaping_arg(s: &str) -> Result<automaton::library::Shaping, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, j] = parts[..] else {
        return Err(format!("`{s}`: want ACCEL_M_S2,JERK_M_S3 (e.g. 4.5,4.5)"));
    };
    let num = |x: &str| x.parse::<f64>().map_err(|e| format!("`{x}`: {e}"));
    let shaping = automaton::library::Shaping {
        accel_m_s2: num(a)?,
        jerk_m_s3: num(j)?,
    };
    shaping
        .check()
        .map_err(|(field, reason)| format!("{field}: {reason}"))?;
    Ok(shaping)
}
