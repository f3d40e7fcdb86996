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

mod flyer;
mod journal;
mod report;
mod safety;

pub use safety::SafetyBox;

use crate::fly::{estimate, shutdown_signal, SimSidecar};
use crate::ready::{prepare, wait_ready, COMMAND_TIMEOUT};
use anyhow::{bail, Context, Result};
use automaton::catalog::{Catalog, CatalogManeuver, CatalogTrim};
use automaton::frame::CommandFrame;
use automaton::library::{Library, Meta};
use automaton::steady::{maneuver_row, trim_row, Band, Rules};
use flyer::{Flyer, Halt};
use journal::{journal_path, read_journal, Entry};
use mavlink::dialects::ardupilotmega::MavCmd;
use report::{report_markdown, today_utc};
use safety::{start_point, MANEUVER_PATH_S};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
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
    pub system_id: u8,
    pub component_id: u8,
    pub ready_timeout: Duration,
    /// MAVLink 2 signing (the bundled simulator gets the same key).
    pub signing: Option<crate::link::SigningArg>,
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
    let side = SimSidecar {
        seed: opts.seed,
        signing: opts.signing.clone(),
        ..SimSidecar::default()
    };
    let ready_by = tokio::time::Instant::now() + opts.ready_timeout;
    let (_sim, mut link, url) = crate::fly::open_vehicle(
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
    let alt_m = opts.safety_box.altitude_m();
    prepare(&link, alt_m, ready_by).await?;
    let mut fl = Flyer::new(&link, opts.safety_box, alt_m, shutdown_signal(), frame);
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} runs, ETA {eta} {msg}",
        )
        .expect("progress template"),
    );
    bar.set_position(runs_resumed as u64);
    let t_first = estimate(&link).map_or(0.0, |e| e.t_s);
    let mut trims: Vec<automaton::library::Trim> = Vec::new();
    let halt = 'campaign: {
        for t in &catalog.trims {
            for run in 0..opts.runs {
                if trim_runs.get(&t.id).is_some_and(|r| r.contains_key(&run)) {
                    continue;
                }
                bar.set_message(format!("trim {} ({}) run {}", t.id, t.description, run + 1));
                let start = start_point(t, t, opts.settle_s, opts.window_s, &opts.safety_box)
                    .expect("checked before take-off");
                let blocks = match fl.trim_run(t, start, &opts).await? {
                    Ok(b) => b,
                    Err(h) => break 'campaign Some(h),
                };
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
        // Every trim measured: their rows, for the maneuvers' bands and the library.
        trims = catalog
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
        for m in &catalog.maneuvers {
            let (a, b) = (trim_of(m.from), trim_of(m.to));
            let end = trims
                .iter()
                .find(|t| t.id == m.to)
                .expect("rows of every trim");
            let band = Band::of(end, &rules);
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
                let start = start_point(a, b, opts.settle_s, MANEUVER_PATH_S, &opts.safety_box)
                    .expect("checked before take-off");
                let result = match fl.maneuver_run(a, b, band, start, &opts).await? {
                    Ok(r) => r,
                    Err(h) => break 'campaign Some(h),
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
    summary.vehicle_time_s = fl.last_t.map_or(0.0, |t| t - t_first);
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
        let end = trims
            .iter()
            .find(|t| t.id == m.to)
            .expect("rows of every trim");
        maneuvers.push(maneuver_row(m, &ok, end, summary.sample_interval_s));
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
    // What the vehicle reports, so that `fly` knows the library is this vehicle's.
    let identity = crate::identity::read(&link, Duration::from_secs(5)).await;
    extra.insert("identity".into(), identity.to_toml());
    let vehicle = match &opts.connect {
        Some(u) => format!("MAVLink system {} on {u}", link.target()),
        None => "the bundled xcell-sim over MAVLink".into(),
    };
    let meta = Meta {
        name: format!("{}-characterized", catalog.name),
        vehicle,
        complete: true,
        provisional: false,
        command_frame: frame,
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
