//! `ma-agent characterize`: the paper's characterization flown on a MAVLink vehicle. Every
//! trim and maneuver of a catalogue is flown `runs` times in GUIDED with the body-velocity
//! and yaw-rate set-points `ma-agent fly` sends, from a hover inside a safety box around
//! home, and measured from telemetry (LOCAL_POSITION_NED, ATTITUDE) with the rules of
//! `xcell-sim characterize` ([`automaton::steady`], one implementation).
//!
//! One run: reposition (a GUIDED position target, heading north) to a start point chosen
//! so that the run's nominal path stays in the box, hover there, fly the start trim for
//! `settle_s`, then either measure the trim (1-s block means over `window_s`) or step to
//! the end trim and wait for it to settle (T_p, dx, dy in the heading frame at the step,
//! dpsi). Trims come first: a maneuver ends in its end trim's measured band.
//!
//! Safety: a primitive whose nominal path does not fit the box is refused before take-off;
//! leaving the box (horizontally or in altitude) commands a hover and then RTL and ends
//! the campaign; any mode change (the pilot taking over) ends it without another command;
//! no state for 1 s commands a hover; SIGINT/SIGTERM hover and stop. The journal
//! (`LIB.toml.journal`, one JSON line per finished run, flushed) lets `--resume` go on
//! without flying finished runs again.

use crate::fly::{estimate, shutdown_signal, start_bundled_sim, SimSidecar, GIVE_UP_LINK};
use crate::guidance::Estimate;
use crate::link::{Link, MODE_GUIDED};
use crate::ready::{prepare, wait_ready, COMMAND_TIMEOUT};
use anyhow::{bail, Context, Result};
use automaton::catalog::{Catalog, CatalogManeuver, CatalogTrim};
use automaton::frame::wrap_pi;
use automaton::library::{Library, Meta};
use automaton::steady::{maneuver_row, trim_row, Band, BlockMeans, Rules, Settle};
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Flight after a maneuver's step that its start point allows for, s: maneuvers settle
/// within a few seconds, and the rules then hold 1 s and look 0.5 s on.
const MANEUVER_PATH_S: f64 = 8.0;

/// ArduCopter's RTL mode number.
const MODE_RTL: u32 = 6;

/// The box the campaign stays in: +/- `north_m`, +/- `east_m` around home, altitudes
/// between `alt_min_m` and `alt_max_m` above home.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyBox {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_min_m: f64,
    pub alt_max_m: f64,
}

/// Room kept between a run's nominal path and the box's walls, m.
const BOX_MARGIN_M: f64 = 5.0;

impl std::str::FromStr for SafetyBox {
    type Err = String;
    /// `N_M,E_M,ALT_MIN_M,ALT_MAX_M`.
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("{s:?}: expected N_M,E_M,ALT_MIN_M,ALT_MAX_M (numbers)"))?;
        let [n, e, lo, hi] = v[..] else {
            return Err(format!(
                "{s:?}: expected 4 numbers N_M,E_M,ALT_MIN_M,ALT_MAX_M"
            ));
        };
        if !(v.iter().all(|x| x.is_finite()) && n > BOX_MARGIN_M && e > BOX_MARGIN_M) {
            return Err(format!(
                "{s:?}: the half-sizes must be finite and above {BOX_MARGIN_M} m"
            ));
        }
        if !(lo >= 2.0 && hi >= lo + 4.0) {
            return Err(format!(
                "{s:?}: the altitudes need ALT_MIN_M >= 2 and ALT_MAX_M >= ALT_MIN_M + 4"
            ));
        }
        Ok(SafetyBox {
            north_m: n,
            east_m: e,
            alt_min_m: lo,
            alt_max_m: hi,
        })
    }
}

impl SafetyBox {
    fn contains(&self, e: &Estimate) -> bool {
        e.north_m.abs() <= self.north_m
            && e.east_m.abs() <= self.east_m
            && (self.alt_min_m..=self.alt_max_m).contains(&e.alt_m)
    }
    fn altitude_m(&self) -> f64 {
        0.5 * (self.alt_min_m + self.alt_max_m)
    }
}

/// How to characterize.
#[derive(Clone, Debug)]
pub struct CharacterizeOptions {
    pub connect: Option<String>,
    pub out: PathBuf,
    /// `paper`, `envelope` or a library file whose trims and maneuvers are the catalogue.
    pub catalog: String,
    /// Only these trims (and the maneuvers between them); empty: all.
    pub only: Vec<u32>,
    pub runs: usize,
    pub safety_box: SafetyBox,
    pub resume: bool,
    pub speedup: Option<f64>,
    pub seed: Option<u64>,
    /// State rate asked of the vehicle, Hz.
    pub rate_hz: f64,
    pub settle_s: f64,
    pub window_s: f64,
    pub max_maneuver_s: f64,
    pub system_id: u8,
    pub component_id: u8,
    pub ready_timeout: Duration,
}

/// What a campaign did (`--json`).
#[derive(Clone, Debug, Serialize)]
pub struct CharacterizeSummary {
    pub complete: bool,
    pub message: String,
    pub library: Option<PathBuf>,
    pub report: Option<PathBuf>,
    pub journal: PathBuf,
    pub runs_flown: usize,
    pub runs_resumed: usize,
    pub runs_not_settled: usize,
    pub vehicle_time_s: f64,
    pub wall_time_s: f64,
    /// Mean interval between state samples, s (the rules' sample time).
    pub sample_interval_s: f64,
}

/// One journal line.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Entry {
    Trim {
        id: u32,
        run: usize,
        blocks: Vec<[f64; 3]>,
    },
    Maneuver {
        id: u32,
        run: usize,
        /// (T_p s, dx m, dy m, dpsi rad); None: did not settle within the limit.
        result: Option<[f64; 4]>,
    },
}

/// The catalogue to fly.
fn resolve_catalog(name: &str, only: &[u32]) -> Result<Catalog> {
    let mut c = match Catalog::by_name(name) {
        Some(c) => c,
        None => {
            let lib = Library::load(name)?;
            Catalog {
                name: lib.meta.name.clone(),
                trims: lib
                    .trims
                    .iter()
                    .map(|t| CatalogTrim {
                        id: t.id,
                        description: t.description.clone(),
                        u_cmd: t.u_cmd,
                        v_cmd: t.v_cmd,
                        r_cmd: t.r_cmd,
                    })
                    .collect(),
                maneuvers: lib
                    .maneuvers
                    .iter()
                    .map(|m| CatalogManeuver {
                        id: m.id,
                        description: m.description.clone(),
                        from: m.from,
                        to: m.to,
                    })
                    .collect(),
            }
        }
    };
    if !only.is_empty() {
        for id in only {
            if c.trim(*id).is_none() {
                bail!("--only: catalogue {} has no trim {id}", c.name);
            }
        }
        c.trims.retain(|t| only.contains(&t.id));
        c.maneuvers
            .retain(|m| only.contains(&m.from) && only.contains(&m.to));
        c.name = format!("{}-part", c.name);
    }
    Ok(c)
}

/// The nominal path of a run from the origin heading north: the start command for
/// `settle_s`, then the end command for `rest_s`; returns its bounding box
/// (north min, north max, east min, east max).
fn path_bounds(a: &CatalogTrim, b: &CatalogTrim, settle_s: f64, rest_s: f64) -> [f64; 4] {
    let dt = 0.05;
    let (mut n, mut e, mut psi) = (0.0f64, 0.0f64, 0.0f64);
    let mut bb = [0.0f64; 4];
    let mut t = 0.0;
    while t < settle_s + rest_s {
        let c = if t < settle_s { a } else { b };
        let (s, co) = psi.sin_cos();
        n += (co * c.u_cmd - s * c.v_cmd) * dt;
        e += (s * c.u_cmd + co * c.v_cmd) * dt;
        psi += c.r_cmd * dt;
        bb = [bb[0].min(n), bb[1].max(n), bb[2].min(e), bb[3].max(e)];
        t += dt;
    }
    bb
}

/// Where a run starts (north, east) so that its nominal path is centred on home, or why
/// it does not fit the box.
fn start_point(
    a: &CatalogTrim,
    b: &CatalogTrim,
    settle_s: f64,
    rest_s: f64,
    bx: &SafetyBox,
) -> Result<(f64, f64), String> {
    let bb = path_bounds(a, b, settle_s, rest_s);
    let (len_n, len_e) = (bb[1] - bb[0], bb[3] - bb[2]);
    if len_n > 2.0 * (bx.north_m - BOX_MARGIN_M) || len_e > 2.0 * (bx.east_m - BOX_MARGIN_M) {
        return Err(format!(
            "its nominal path spans {len_n:.0} m north and {len_e:.0} m east; the box gives \
             {:.0} x {:.0} m less {BOX_MARGIN_M} m margins",
            2.0 * bx.north_m,
            2.0 * bx.east_m
        ));
    }
    Ok((-0.5 * (bb[0] + bb[1]), -0.5 * (bb[2] + bb[3])))
}

/// The flight-side state of a campaign.
struct Flyer<'a> {
    link: &'a Link,
    bx: SafetyBox,
    alt_m: f64,
    stop: tokio::sync::watch::Receiver<bool>,
    ticks: tokio::sync::watch::Receiver<u64>,
    /// Unwrapped heading and the raw one it was unwrapped from.
    heading: f64,
    last_yaw: Option<f64>,
    /// Sum and count of state-sample intervals.
    intervals: (f64, u64),
    last_t: Option<f64>,
}

/// Why a campaign stopped early.
#[derive(Debug)]
enum Halt {
    Interrupted,
    LeftBox(String),
    ModeChanged(Option<u32>),
    LinkLost,
}

impl std::fmt::Display for Halt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Halt::Interrupted => write!(f, "interrupted: commanded hover"),
            Halt::LeftBox(w) => write!(f, "left the safety box ({w}): commanded hover, then RTL"),
            Halt::ModeChanged(m) => write!(
                f,
                "the vehicle left GUIDED (mode {m:?}; the pilot took over?): stopped, no further commands"
            ),
            Halt::LinkLost => write!(f, "link lost for {:.0} s", GIVE_UP_LINK.as_secs_f64()),
        }
    }
}

impl<'a> Flyer<'a> {
    /// The next state sample (the set-point answering it is the caller's), or why not.
    async fn next(&mut self) -> Result<Estimate, Halt> {
        loop {
            tokio::select! {
                _ = self.stop.wait_for(|&s| s) => {
                    let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                    return Err(Halt::Interrupted);
                }
                r = tokio::time::timeout(crate::fly::STALE_STATE, self.ticks.changed()) => {
                    let hb_age = self.link.state.lock().expect("state lock").heartbeat_at
                        .map_or(Duration::MAX, |t| t.elapsed());
                    if hb_age > GIVE_UP_LINK {
                        return Err(Halt::LinkLost);
                    }
                    if r.is_err() {
                        eprintln!("ma-agent: no state for 1 s: commanding hover");
                        let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                        continue;
                    }
                }
            }
            let mode = self.link.state.lock().expect("state lock").mode();
            if mode != Some(MODE_GUIDED) {
                return Err(Halt::ModeChanged(mode));
            }
            let Some(e) = estimate(self.link) else {
                continue;
            };
            if !self.bx.contains(&e) {
                let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                return Err(Halt::LeftBox(format!(
                    "at N {:.1} E {:.1} m, altitude {:.1} m",
                    e.north_m, e.east_m, e.alt_m
                )));
            }
            self.heading += match self.last_yaw {
                Some(y) => wrap_pi(e.heading_rad - y),
                None => e.heading_rad,
            };
            self.last_yaw = Some(e.heading_rad);
            if let Some(t) = self.last_t {
                if e.t_s > t {
                    self.intervals.0 += e.t_s - t;
                    self.intervals.1 += 1;
                }
            }
            self.last_t = Some(e.t_s);
            return Ok(e);
        }
    }

    fn dt_s(&self, nominal: f64) -> f64 {
        if self.intervals.1 < 20 {
            nominal
        } else {
            self.intervals.0 / self.intervals.1 as f64
        }
    }

    async fn velocity(&self, c: &CatalogTrim, e: &Estimate) -> Result<()> {
        let vz = -(1.0 * (self.alt_m - e.alt_m)).clamp(-1.5, 1.5);
        self.link.velocity_body(c.u_cmd, c.v_cmd, vz, c.r_cmd).await
    }

    /// Fly to (north, east) at the campaign altitude, heading north, and hover there:
    /// within 1 m, under 0.3 m/s and 3 deg of heading for 1 s (vehicle time).
    async fn reposition(&mut self, north_m: f64, east_m: f64) -> Result<Result<(), Halt>> {
        use PositionTargetTypemask as M;
        let mask = M::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
        let target =
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                target_system: self.link.target(),
                target_component: 1,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                type_mask: mask,
                x: north_m as f32,
                y: east_m as f32,
                z: -self.alt_m as f32,
                yaw: 0.0,
                ..Default::default()
            });
        let mut since: Option<f64> = None;
        let mut started: Option<f64> = None;
        let mut last_sent = f64::NEG_INFINITY;
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            let t0 = *started.get_or_insert(e.t_s);
            if e.t_s - last_sent >= 0.2 {
                self.link.send(&target).await?;
                last_sent = e.t_s;
            }
            let close = (e.north_m - north_m).hypot(e.east_m - east_m) < 1.0
                && e.u_m_s.hypot(e.v_m_s) < 0.3
                && (e.alt_m - self.alt_m).abs() < 1.0
                && wrap_pi(e.heading_rad).abs() < 3f64.to_radians();
            match (close, since) {
                (true, None) => since = Some(e.t_s),
                (true, Some(s)) if e.t_s - s >= 1.0 => return Ok(Ok(())),
                (false, _) => since = None,
                _ => {}
            }
            if e.t_s - t0 > 120.0 {
                bail!("could not hover at the run's start N {north_m:.1} E {east_m:.1} m within 120 s");
            }
        }
    }

    /// Fly `c` for `secs` of vehicle time.
    async fn hold(&mut self, c: &CatalogTrim, secs: f64) -> Result<Result<Estimate, Halt>> {
        let mut t0 = None;
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            self.velocity(c, &e).await?;
            if e.t_s - *t0.get_or_insert(e.t_s) >= secs {
                return Ok(Ok(e));
            }
        }
    }
}

/// (u, v, r) of a state sample.
fn sample(e: &Estimate) -> [f64; 3] {
    [e.u_m_s, e.v_m_s, e.r_rad_s]
}

fn journal_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".journal");
    PathBuf::from(p)
}

/// The journal's finished runs; a last line cut short by a crash is dropped with a word.
fn read_journal(path: &Path) -> Result<Vec<Entry>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<Entry>(l) {
            Ok(e) => out.push(e),
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {
                eprintln!(
                    "ma-agent: {}: ignoring its last line, cut short",
                    path.display()
                );
            }
            Err(e) => bail!("{}: line {}: {e}", path.display(), i + 1),
        }
    }
    Ok(out)
}

/// Days since 1970-01-01 to a civil (year, month, day), Howard Hinnant's `civil_from_days`.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    format!("{y:04}-{m:02}-{d:02}")
}

/// Run a campaign (see the module doc).
pub async fn characterize(opts: CharacterizeOptions) -> Result<CharacterizeSummary> {
    let wall = std::time::Instant::now();
    let catalog = resolve_catalog(&opts.catalog, &opts.only)?;
    let rules = Rules::default();
    // Every run must fit the box: refuse before take-off.
    let trim_of = |id: u32| {
        catalog
            .trim(id)
            .expect("catalogue maneuvers name its trims")
    };
    let mut misfits = Vec::new();
    for t in &catalog.trims {
        if let Err(why) = start_point(t, t, opts.settle_s, opts.window_s, &opts.safety_box) {
            misfits.push(format!("trim {} ({}): {why}", t.id, t.description));
        }
    }
    for m in &catalog.maneuvers {
        let (a, b) = (trim_of(m.from), trim_of(m.to));
        if let Err(why) = start_point(a, b, opts.settle_s, MANEUVER_PATH_S, &opts.safety_box) {
            misfits.push(format!("maneuver {} ({}): {why}", m.id, m.description));
        }
    }
    if !misfits.is_empty() {
        bail!(
            "{} primitives do not fit the safety box (--box, or --only to leave them out):\n  {}",
            misfits.len(),
            misfits.join("\n  ")
        );
    }

    let journal = journal_path(&opts.out);
    let earlier = if opts.resume {
        read_journal(&journal)?
    } else {
        Vec::new()
    };
    let mut trim_runs: BTreeMap<u32, BTreeMap<usize, Vec<[f64; 3]>>> = BTreeMap::new();
    let mut man_runs: BTreeMap<u32, BTreeMap<usize, Option<[f64; 4]>>> = BTreeMap::new();
    for e in earlier {
        match e {
            Entry::Trim { id, run, blocks } => {
                trim_runs.entry(id).or_default().insert(run, blocks);
            }
            Entry::Maneuver { id, run, result } => {
                man_runs.entry(id).or_default().insert(run, result);
            }
        }
    }
    let done = |trims: &BTreeMap<u32, BTreeMap<usize, Vec<[f64; 3]>>>,
                mans: &BTreeMap<u32, BTreeMap<usize, Option<[f64; 4]>>>| {
        catalog
            .trims
            .iter()
            .map(|t| {
                trims
                    .get(&t.id)
                    .map_or(0, |r| r.keys().filter(|&&k| k < opts.runs).count())
            })
            .sum::<usize>()
            + catalog
                .maneuvers
                .iter()
                .map(|m| {
                    mans.get(&m.id)
                        .map_or(0, |r| r.keys().filter(|&&k| k < opts.runs).count())
                })
                .sum::<usize>()
    };
    let runs_resumed = done(&trim_runs, &man_runs);
    let total = (catalog.trims.len() + catalog.maneuvers.len()) * opts.runs;
    if opts.resume {
        eprintln!(
            "ma-agent: resuming: {runs_resumed} of {total} runs already in {}",
            journal.display()
        );
    }
    let mut jfile = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(opts.resume)
        .truncate(!opts.resume)
        .open(&journal)
        .with_context(|| format!("opening {}", journal.display()))?;
    let mut summary = CharacterizeSummary {
        complete: false,
        message: String::new(),
        library: None,
        report: None,
        journal: journal.clone(),
        runs_flown: 0,
        runs_resumed,
        runs_not_settled: 0,
        vehicle_time_s: 0.0,
        wall_time_s: 0.0,
        sample_interval_s: 1.0 / opts.rate_hz,
    };

    // Connect, take off to the box's middle altitude.
    let (_sim, url) = match &opts.connect {
        Some(u) => (None, u.clone()),
        None => {
            let side = SimSidecar {
                seed: opts.seed,
                ..SimSidecar::default()
            };
            let speedup = opts.speedup.unwrap_or(10.0);
            let (sim, url) = start_bundled_sim(&side, speedup).await?;
            eprintln!("ma-agent: started the bundled simulator on {url} (speed-up {speedup})");
            (Some(sim), url)
        }
    };
    let ready_by = tokio::time::Instant::now() + opts.ready_timeout;
    let mut link =
        Link::connect(&url, opts.system_id, opts.component_id, opts.ready_timeout).await?;
    let most =
        |f: fn(&CatalogTrim) -> f64| catalog.trims.iter().map(f).fold(0.0f64, f64::max) * 1.2 + 0.1;
    link.set_limits(crate::telemetry::SetpointLimits {
        u_m_s: most(|t| t.u_cmd.abs()),
        v_m_s: most(|t| t.v_cmd.abs()),
        vz_m_s: 1.5,
        r_rad_s: most(|t| t.r_cmd.abs()),
    });
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    wait_ready(&link, period, ready_by, opts.ready_timeout).await?;
    let alt_m = opts.safety_box.altitude_m();
    prepare(&link, alt_m, ready_by).await?;
    let mut fl = Flyer {
        link: &link,
        bx: opts.safety_box,
        alt_m,
        stop: shutdown_signal(),
        ticks: link.ticks.clone(),
        heading: 0.0,
        last_yaw: None,
        intervals: (0.0, 0),
        last_t: None,
    };
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} runs, ETA {eta} {msg}",
        )
        .expect("progress template"),
    );
    bar.set_position(runs_resumed as u64);
    let t_first = estimate(&link).map_or(0.0, |e| e.t_s);
    let mut last_t = t_first;
    let halt = 'campaign: {
        for t in &catalog.trims {
            for run in 0..opts.runs {
                if trim_runs.get(&t.id).is_some_and(|r| r.contains_key(&run)) {
                    continue;
                }
                bar.set_message(format!("trim {} ({}) run {}", t.id, t.description, run + 1));
                let (n0, e0) = start_point(t, t, opts.settle_s, opts.window_s, &opts.safety_box)
                    .expect("checked before take-off");
                if let Err(h) = fl.reposition(n0, e0).await? {
                    break 'campaign Some(h);
                }
                let e = match fl.hold(t, opts.settle_s).await? {
                    Ok(e) => e,
                    Err(h) => break 'campaign Some(h),
                };
                let mut means = BlockMeans::new(fl.dt_s(1.0 / opts.rate_hz));
                let t_end = e.t_s + opts.window_s;
                loop {
                    let e = match fl.next().await {
                        Ok(e) => e,
                        Err(h) => break 'campaign Some(h),
                    };
                    fl.velocity(t, &e).await?;
                    if e.t_s > t_end {
                        last_t = e.t_s;
                        break;
                    }
                    means.push(sample(&e));
                }
                let blocks = means.blocks().to_vec();
                let line = serde_json::to_string(&Entry::Trim {
                    id: t.id,
                    run,
                    blocks: blocks.clone(),
                })?;
                writeln!(jfile, "{line}").and_then(|()| jfile.flush())?;
                trim_runs.entry(t.id).or_default().insert(run, blocks);
                summary.runs_flown += 1;
                bar.inc(1);
            }
        }
        let trims: BTreeMap<u32, automaton::library::Trim> = catalog
            .trims
            .iter()
            .map(|t| {
                let rows: Vec<[f64; 3]> = trim_runs[&t.id]
                    .range(..opts.runs)
                    .flat_map(|(_, b)| b.iter().copied())
                    .collect();
                (t.id, trim_row(t, &rows))
            })
            .collect();
        for m in &catalog.maneuvers {
            let (a, b) = (trim_of(m.from), trim_of(m.to));
            let band = Band::of(&trims[&m.to], &rules);
            for run in 0..opts.runs {
                if man_runs.get(&m.id).is_some_and(|r| r.contains_key(&run)) {
                    continue;
                }
                bar.set_message(format!(
                    "maneuver {} ({}) run {}",
                    m.id,
                    m.description,
                    run + 1
                ));
                let (n0, e0) = start_point(a, b, opts.settle_s, MANEUVER_PATH_S, &opts.safety_box)
                    .expect("checked before take-off");
                if let Err(h) = fl.reposition(n0, e0).await? {
                    break 'campaign Some(h);
                }
                let e0 = match fl.hold(a, opts.settle_s).await? {
                    Ok(e) => e,
                    Err(h) => break 'campaign Some(h),
                };
                // The step: the end trim's set-point answers the sample e0.
                fl.velocity(b, &e0).await?;
                let (psi0, t0) = (fl.heading, e0.t_s);
                let (s0, c0) = psi0.sin_cos();
                let dt = fl.dt_s(1.0 / opts.rate_hz);
                let n_max = (opts.max_maneuver_s / dt).round() as usize;
                let mut settle = Settle::new(band, dt, &rules, n_max + 400);
                let mut poses: Vec<[f64; 4]> = Vec::with_capacity(n_max + 400);
                let result = loop {
                    let e = match fl.next().await {
                        Ok(e) => e,
                        Err(h) => break 'campaign Some(h),
                    };
                    fl.velocity(b, &e).await?;
                    let (dn, de) = (e.north_m - e0.north_m, e.east_m - e0.east_m);
                    poses.push([
                        e.t_s - t0,
                        c0 * dn + s0 * de,
                        -s0 * dn + c0 * de,
                        fl.heading - psi0,
                    ]);
                    if let Some(k) = settle.push(sample(&e)) {
                        break Some(poses[k]);
                    }
                    last_t = e.t_s;
                    if settle.gave_up(n_max) || poses.len() > n_max + settle.lookahead() + 10 {
                        break None;
                    }
                };
                if result.is_none() {
                    summary.runs_not_settled += 1;
                    eprintln!(
                        "ma-agent: maneuver {} run {}: did not settle in trim {} within {} s",
                        m.id,
                        run + 1,
                        m.to,
                        opts.max_maneuver_s
                    );
                }
                let line = serde_json::to_string(&Entry::Maneuver {
                    id: m.id,
                    run,
                    result,
                })?;
                writeln!(jfile, "{line}").and_then(|()| jfile.flush())?;
                man_runs.entry(m.id).or_default().insert(run, result);
                summary.runs_flown += 1;
                bar.inc(1);
            }
        }
        None
    };
    bar.finish_and_clear();
    summary.vehicle_time_s = last_t - t_first;
    summary.sample_interval_s = fl.dt_s(1.0 / opts.rate_hz);
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    if !matches!(halt, Some(Halt::ModeChanged(_))) {
        let _ = link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
    }
    if let Some(h) = halt {
        if matches!(h, Halt::LeftBox(_)) {
            let _ = link
                .command(
                    MavCmd::MAV_CMD_DO_SET_MODE,
                    [1.0, MODE_RTL as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
                    COMMAND_TIMEOUT,
                )
                .await;
        }
        summary.message = format!(
            "{h}; {} of {total} runs in {}: --resume goes on from there",
            done(&trim_runs, &man_runs),
            journal.display()
        );
        link.shutdown();
        return Ok(summary);
    }
    // Every run flown: the library and its report.
    let trims: Vec<automaton::library::Trim> = catalog
        .trims
        .iter()
        .map(|t| {
            let rows: Vec<[f64; 3]> = trim_runs[&t.id]
                .range(..opts.runs)
                .flat_map(|(_, b)| b.iter().copied())
                .collect();
            trim_row(t, &rows)
        })
        .collect();
    let mut maneuvers = Vec::with_capacity(catalog.maneuvers.len());
    let mut unsettled = Vec::new();
    for m in &catalog.maneuvers {
        let ok: Vec<[f64; 4]> = man_runs[&m.id]
            .range(..opts.runs)
            .filter_map(|(_, r)| *r)
            .collect();
        if ok.is_empty() {
            unsettled.push(format!("maneuver {} ({})", m.id, m.description));
            continue;
        }
        maneuvers.push(maneuver_row(m, &ok, summary.sample_interval_s));
    }
    if !unsettled.is_empty() {
        summary.message = format!(
            "no run of {} settled: no library written (journal kept)",
            unsettled.join(", ")
        );
        link.shutdown();
        return Ok(summary);
    }
    let s = |x: String| toml::Value::String(x);
    let mut extra = BTreeMap::new();
    extra.insert("generator".into(), s("ma-agent characterize".into()));
    extra.insert("date".into(), s(today_utc()));
    extra.insert("link".into(), s(url.clone()));
    extra.insert("runs".into(), toml::Value::Integer(opts.runs as i64));
    extra.insert(
        "rules".into(),
        s(
            "automaton::steady: trims from 1-s block means, maneuvers from command steps until \
           the centred 1-s average stays in the end trim's band for 1 s; from telemetry \
           (LOCAL_POSITION_NED, ATTITUDE)"
                .into(),
        ),
    );
    let vehicle = match &opts.connect {
        Some(u) => format!("MAVLink system {} on {u}", link.target()),
        None => "the bundled xcell-sim over MAVLink".into(),
    };
    let meta = Meta {
        name: format!("{}-characterized", catalog.name),
        vehicle,
        complete: true,
        provisional: false,
        extra,
    };
    let lib = Library::from_parts(meta, trims, maneuvers, &opts.out)?;
    std::fs::write(&opts.out, lib.to_toml())
        .with_context(|| format!("writing {}", opts.out.display()))?;
    let report = opts.out.with_extension("md");
    std::fs::write(&report, report_markdown(&lib, &summary, opts.runs))
        .with_context(|| format!("writing {}", report.display()))?;
    summary.complete = true;
    summary.library = Some(opts.out.clone());
    summary.report = Some(report);
    summary.message = format!(
        "{} trims and {} maneuvers, {} runs each ({} flown now, {} from the journal)",
        lib.trims.len(),
        lib.maneuvers.len(),
        opts.runs,
        summary.runs_flown,
        summary.runs_resumed
    );
    link.shutdown();
    Ok(summary)
}

/// The report beside the library: what each primitive was commanded and what it flew.
fn report_markdown(lib: &Library, s: &CharacterizeSummary, runs: usize) -> String {
    let mut md = format!(
        "# Library `{}` characterized over MAVLink\n\nVehicle: {}. {runs} runs per primitive \
         ({} flown in this session, {} from the journal, {} maneuver runs that did not \
         settle left out), {:.0} s of vehicle time, {:.0} s wall, state every {:.3} s. \
         Rules: `automaton::steady` (as `xcell-sim characterize`).\n\n## Trims (commands; \
         means; maximal deviations)\n\n| id | trim | u_cmd | v_cmd | r_cmd | u | v | r | eps_u \
         | eps_v | eps_r |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        lib.meta.name,
        lib.meta.vehicle,
        s.runs_flown,
        s.runs_resumed,
        s.runs_not_settled,
        s.vehicle_time_s,
        s.wall_time_s,
        s.sample_interval_s
    );
    for t in &lib.trims {
        md.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {:.4} | {:.3} | {:.3} | {:.4} |\n",
            t.id,
            t.description,
            t.u_cmd,
            t.v_cmd,
            t.r_cmd,
            t.u,
            t.v,
            t.r,
            t.eps_u,
            t.eps_v,
            t.eps_r
        ));
    }
    md.push_str(
        "\n## Maneuvers (T s; dx, dy m; dpsi deg; and maximal deviations)\n\n| id | maneuver | \
         from-to | T | dx | dy | dpsi | eps_T | eps_dx | eps_dy | eps_dpsi |\n|---|---|---|---|\
         ---|---|---|---|---|---|---|\n",
    );
    for m in &lib.maneuvers {
        md.push_str(&format!(
            "| {} | {} | {}-{} | {:.2} | {:.2} | {:.2} | {:.1} | {:.2} | {:.2} | {:.2} | {:.1} |\n",
            m.id,
            m.description,
            m.from,
            m.to,
            m.duration,
            m.dx,
            m.dy,
            m.dpsi_deg,
            m.eps_duration,
            m.eps_dx,
            m.eps_dy,
            m.eps_dpsi_deg
        ));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trim(u: f64, r: f64) -> CatalogTrim {
        CatalogTrim {
            id: 1,
            description: String::new(),
            u_cmd: u,
            v_cmd: 0.0,
            r_cmd: r,
        }
    }

    #[test]
    fn the_box_parses_and_refuses_nonsense() {
        let b: SafetyBox = "60,40,5,30".parse().unwrap();
        assert_eq!(
            (b.north_m, b.east_m, b.alt_min_m, b.alt_max_m),
            (60.0, 40.0, 5.0, 30.0)
        );
        assert_eq!(b.altitude_m(), 17.5);
        for bad in [
            "60,40,5",
            "a,40,5,30",
            "60,40,30,5",
            "3,40,5,30",
            "60,NaN,5,30",
        ] {
            assert!(bad.parse::<SafetyBox>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_run_starts_so_that_its_path_is_centred_and_too_long_a_run_is_refused() {
        let b: SafetyBox = "60,60,5,30".parse().unwrap();
        // 3 m/s for 18 s: 54 m north, centred on home.
        let (n, e) = start_point(&trim(3.0, 0.0), &trim(3.0, 0.0), 8.0, 10.0, &b).unwrap();
        assert!((n + 27.0).abs() < 0.3 && e.abs() < 1e-9, "{n} {e}");
        // 10 m/s for 18 s: 180 m does not fit 120 m less the margins.
        let why = start_point(&trim(10.0, 0.0), &trim(10.0, 0.0), 8.0, 10.0, &b).unwrap_err();
        assert!(why.contains("180 m north"), "{why}");
        // A turn circles: 3 m/s at 1.2 rad/s stays within a 5 m circle.
        let (n, e) = start_point(&trim(3.0, 1.2), &trim(3.0, 1.2), 8.0, 10.0, &b).unwrap();
        assert!(n.abs() < 5.0 && e.abs() < 5.0, "{n} {e}");
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_803), (2026, 12, 16));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn a_journal_cut_short_keeps_its_whole_lines() {
        let dir = std::env::temp_dir().join(format!("ma-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("lib.toml.journal");
        std::fs::write(
            &p,
            "{\"kind\":\"trim\",\"id\":1,\"run\":0,\"blocks\":[[0.0,0.0,0.0]]}\n{\"kind\":\"man",
        )
        .unwrap();
        let got = read_journal(&p).unwrap();
        assert_eq!(got.len(), 1);
        std::fs::write(
            &p,
            "garbage\n{\"kind\":\"trim\",\"id\":1,\"run\":0,\"blocks\":[]}\n",
        )
        .unwrap();
        let e = read_journal(&p).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
