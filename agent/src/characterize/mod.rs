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
//! a maneuver run still unsettled when a moment more and braking would leave the box is
//! cut short (chained, it is flown again from a start point that centres its path); leaving
//! the box (horizontally or in altitude) commands a hover and then RTL and ends
//! the campaign; any mode change (the pilot taking over) ends it without another command;
//! no state for 1 s commands a hover; SIGINT/SIGTERM hover and stop. The journal
//! (`LIB.toml.journal`, one JSON line per finished run, flushed) lets `--resume` go on
//! without flying finished runs again.

mod campaign;
mod chain;
use campaign::{write_library, Campaign, Runs};
mod flyer;
mod journal;
mod report;
mod safety;

pub use safety::SafetyBox;

use crate::fly::{estimate, shutdown_signal, SimSidecar};
use crate::ready::{on_ground, prepare, wait_ready, COMMAND_TIMEOUT};
use anyhow::{bail, Context, Result};
use automaton::catalog::{Catalog, CatalogManeuver, CatalogTrim};
use automaton::frame::CommandFrame;
use automaton::library::Library;
use automaton::steady::Rules;
use flyer::{Flyer, Halt};
use journal::{journal_path, read_journal};
use mavlink::dialects::ardupilotmega::MavCmd;
use safety::{start_point, MANEUVER_PATH_S};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// ArduCopter's RTL mode number.
const MODE_RTL: u32 = 6;

/// How to characterize.
#[derive(Clone, Debug)]
pub struct CharacterizeOptions {
    pub connect: Option<String>,
    pub out: PathBuf,
    /// `paper`, `envelope` or a library file whose trims and maneuvers are the catalogue.
    pub catalog: String,
    /// The command frame (None: the catalogue's, [`Catalog::frame`]).
    pub frame: Option<CommandFrame>,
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
    /// The settling band's smallest half-width for u and v, m/s (`Rules::tol_uv_m_s`).
    pub band_uv_m_s: f64,
    /// How long a settling must hold, s (`Rules::hold_s`).
    pub hold_s: f64,
    /// Chained runs (see `chain`): a maneuver steps from the trim the last one settled in
    /// where the box has room, instead of from a repositioned hover.
    pub chain: bool,
    /// Chained, the flight in the settled start trim before the step, s.
    pub dwell_s: f64,
    pub system_id: u8,
    pub component_id: u8,
    pub ready_timeout: Duration,
    /// MAVLink 2 signing (the bundled simulator gets the same key).
    pub signing: Option<crate::link::SigningArg>,
    /// Course frame: the set-points carry the turn's acceleration as feed-forward
    /// (`Meta::accel_feedforward`, written into the library).
    pub accel_feedforward: bool,
    /// Course frame: the agent's own velocity shaping (`Meta::command_shaping`, written
    /// into the library).
    pub shaping: Option<automaton::library::Shaping>,
}

impl CharacterizeOptions {
    /// The steady-state rules of this campaign: the defaults with its band and hold.
    pub fn rules(&self) -> Rules {
        Rules {
            tol_uv_m_s: self.band_uv_m_s,
            hold_s: self.hold_s,
            ..Rules::default()
        }
    }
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
    /// Maneuver runs cut short before settling, where a moment more in the end trim and
    /// braking would have left the box, and flown again from a repositioned start.
    pub runs_cut_for_room: usize,
    /// Trim runs whose block means were still not steady when the window had to end.
    pub trims_not_steady: usize,
    /// Repositionings to a run's start point (every run's, unchained).
    pub repositions: usize,
    pub vehicle_time_s: f64,
    /// Where the vehicle time went.
    pub vehicle_time_by_phase_s: PhaseTimes,
    /// How the maneuver runs started.
    pub maneuver_starts: Starts,
    pub wall_time_s: f64,
    /// Mean interval between state samples, s (the rules' sample time).
    pub sample_interval_s: f64,
}

/// A campaign's vehicle time by what it was spent on, s (`--json`:
/// `vehicle_time_by_phase_s`); the rest of `vehicle_time_s` is the take-off's last samples.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PhaseTimes {
    /// Flying to run start points.
    pub reposition: f64,
    /// Trim runs: in the trim before the window (`--settle`).
    pub trim_settle: f64,
    /// Trim runs: the window of block means (`--window`, slid on while not steady).
    pub trim_window: f64,
    /// Maneuver runs: in the start trim until settled in its band (runs started from here).
    pub start_settle: f64,
    /// Maneuver runs: in the start trim before the step (what `--dwell` asks beyond the
    /// settling's confirmation, or `--settle` after a repositioning).
    pub start_hold: f64,
    /// Maneuver runs: from the step to the settling point (the maneuvers' T).
    pub maneuver: f64,
    /// Maneuver runs: from the settling point until it is confirmed (the averaging
    /// window's half and the hold of `automaton::steady::Rules`; it counts towards the next
    /// run's dwell), or the run given up or cut short for room.
    pub confirm: f64,
}

/// How the maneuver runs started (`--json`: `maneuver_starts`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Starts {
    /// From the trim the last run settled in, after the dwell.
    pub chained: usize,
    /// From here: the start trim flown until settled in its band, then the dwell.
    pub from_here: usize,
    /// From a repositioned hover.
    pub repositioned: usize,
}

impl CharacterizeSummary {
    /// Before the first run of this session: `runs_resumed` already in `journal`.
    fn starting(journal: PathBuf, runs_resumed: usize, opts: &CharacterizeOptions) -> Self {
        CharacterizeSummary {
            complete: false,
            message: String::new(),
            library: None,
            report: None,
            journal,
            runs_flown: 0,
            runs_resumed,
            runs_not_settled: 0,
            runs_cut_for_room: 0,
            trims_not_steady: 0,
            repositions: 0,
            vehicle_time_s: 0.0,
            vehicle_time_by_phase_s: PhaseTimes::default(),
            maneuver_starts: Starts::default(),
            wall_time_s: 0.0,
            sample_interval_s: 1.0 / opts.rate_hz,
        }
    }
}

/// The catalogue to fly: a named one, or a library file's trims, maneuvers and frame.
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
                        course_step_deg: m.course_step_deg,
                    })
                    .collect(),
                frame: lib.meta.command_frame,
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

/// Run a campaign (see the module doc).
pub async fn characterize(opts: CharacterizeOptions) -> Result<CharacterizeSummary> {
    let wall = std::time::Instant::now();
    let catalog = resolve_catalog(&opts.catalog, &opts.only)?;
    let frame = opts.frame.unwrap_or(catalog.frame);
    check_frame_extras(frame, &opts)?;
    check_fits(&catalog, &opts)?;
    let journal = journal_path(&opts.out);
    let mut runs = Runs::default();
    if opts.resume {
        runs.add(read_journal(&journal)?);
    }
    let runs_resumed = runs.done(&catalog, opts.runs);
    let total = (catalog.trims.len() + catalog.maneuvers.len()) * opts.runs;
    if opts.resume {
        eprintln!(
            "ma-agent: resuming: {runs_resumed} of {total} runs already in {}",
            journal.display()
        );
    }
    let mut jfile = open_journal(&journal, opts.resume)?;
    let mut summary = CharacterizeSummary::starting(journal.clone(), runs_resumed, &opts);

    let (_sim, link, url) = take_off(&opts, &catalog).await?;
    let alt_m = opts.safety_box.altitude_m();
    let ff = (frame, opts.accel_feedforward, opts.shaping);
    let mut fl = Flyer::new(&link, opts.safety_box, alt_m, shutdown_signal(), ff);
    let bar = progress_bar(total, runs_resumed);
    let t_first = estimate(&link).map_or(0.0, |e| e.t_s);
    let mut campaign = Campaign {
        catalog: &catalog,
        opts: &opts,
        runs,
        journal: &mut jfile,
        summary: &mut summary,
        bar: &bar,
        settled_in: None,
    };
    let (halt, trims) = campaign.fly(&mut fl).await?;
    let runs = campaign.runs;
    bar.finish_and_clear();
    summary.vehicle_time_s = fl.last_t.map_or(0.0, |t| t - t_first);
    summary.sample_interval_s = fl.dt_s(1.0 / opts.rate_hz);
    summary.repositions = fl.repositions;
    summary.vehicle_time_by_phase_s = fl.phases.clone();
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    if !matches!(halt, Some(Halt::ModeChanged(_))) {
        let _ = link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
    }
    if let Some(h) = halt {
        if matches!(h, Halt::LeftBox(_)) {
            let rtl = [1.0, MODE_RTL as f32, 0.0, 0.0, 0.0, 0.0, 0.0];
            let _ = link
                .command(MavCmd::MAV_CMD_DO_SET_MODE, rtl, COMMAND_TIMEOUT)
                .await;
        }
        let done = runs.done(&catalog, opts.runs);
        summary.message = format!(
            "{h}; {done} of {total} runs in {}: --resume goes on from there",
            journal.display()
        );
        link.shutdown();
        return Ok(summary);
    }
    let done = write_library(
        &catalog,
        &opts,
        frame,
        &runs,
        trims,
        &mut summary,
        (&link, &url),
    )
    .await;
    link.shutdown();
    done?;
    Ok(summary)
}

/// The journal, appended to on `--resume`, else started anew.
fn open_journal(path: &std::path::Path, resume: bool) -> Result<std::fs::File> {
    std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(resume)
        .truncate(!resume)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))
}

/// The campaign's progress bar: `done` of `total` runs, with an ETA.
fn progress_bar(total: usize, done: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} runs, ETA {eta} {msg}",
        )
        .expect("progress template"),
    );
    bar.set_position(done as u64);
    bar
}

/// Connects (or starts the bundled simulator), bounds the set-points to the catalogue's
/// commands, waits until the vehicle is ready and takes off to the box's middle altitude.
async fn take_off(
    opts: &CharacterizeOptions,
    catalog: &Catalog,
) -> Result<(Option<crate::fly::BundledSim>, crate::link::Link, String)> {
    let side = SimSidecar {
        seed: opts.seed,
        signing: opts.signing.clone(),
        ..SimSidecar::default()
    };
    let ready_by = tokio::time::Instant::now() + opts.ready_timeout;
    let (sim, mut link, url) = crate::fly::open_vehicle(
        opts.connect.as_deref(),
        &side,
        opts.speedup.unwrap_or(10.0),
        (opts.system_id, opts.component_id),
        opts.ready_timeout,
    )
    .await?;
    link.set_limits(crate::telemetry::SetpointLimits::of_commands(
        catalog.trims.iter().map(|t| (t.u_cmd, t.v_cmd, t.r_cmd)),
    ));
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    wait_ready(&link, period, ready_by, opts.ready_timeout).await?;
    let landed = on_ground(&link).await;
    prepare(&link, opts.safety_box.altitude_m(), landed, ready_by).await?;
    Ok((sim, link, url))
}

/// Every run must fit the box: refused before take-off, all misfits listed.
/// `--accel-feedforward` and `--shaping` outside the course frame are refused before any
/// flight: the library would be refused when written (`needs_course_frame`).
fn check_frame_extras(frame: CommandFrame, opts: &CharacterizeOptions) -> Result<()> {
    let extras = (opts.accel_feedforward, opts.shaping.is_some());
    if automaton::library::needs_course_frame(frame, extras).is_some() {
        bail!("--accel-feedforward and --shaping are for the course frame (--frame course, or a course catalogue)");
    }
    Ok(())
}

fn check_fits(catalog: &Catalog, opts: &CharacterizeOptions) -> Result<()> {
    let trim_of = |id: u32| {
        catalog
            .trim(id)
            .expect("catalogue maneuvers name its trims")
    };
    let mut misfits = Vec::new();
    for t in &catalog.trims {
        if let Err(why) = start_point(t, t, 0.0, opts.settle_s, opts.window_s, &opts.safety_box) {
            misfits.push(format!("trim {} ({}): {why}", t.id, t.description));
        }
    }
    for m in &catalog.maneuvers {
        let (a, b) = (trim_of(m.from), trim_of(m.to));
        let step_rad = m.course_step_deg.to_radians();
        let fits = start_point(
            a,
            b,
            step_rad,
            opts.settle_s,
            MANEUVER_PATH_S,
            &opts.safety_box,
        );
        if let Err(why) = fits {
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

    Ok(())
}
