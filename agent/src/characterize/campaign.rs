//! The campaign: the runs measured so far (from the journal and this session), flying the
//! rest, and the library written from them.

use super::chain::{choose, trim_fits, Pose, Start, Todo};
use super::flyer::{Flyer, Halt, Lead, RunEnd};
use super::journal::Entry;
use super::report::{report_markdown, today_utc};
use super::safety::{start_point, MANEUVER_PATH_S};
use super::{CharacterizeOptions, CharacterizeSummary};
use anyhow::{Context, Result};
use automaton::catalog::{Catalog, CatalogManeuver, CatalogTrim};
use automaton::frame::CommandFrame;
use automaton::library::{Library, Meta};
use automaton::steady::{maneuver_row, trim_row, Band};
use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

/// The runs measured so far, by primitive id and run number: a trim's block means, a
/// maneuver's (T, dx, dy, dpsi) or None when it did not settle.
#[derive(Default)]
pub(super) struct Runs {
    pub(super) trims: BTreeMap<u32, BTreeMap<usize, Vec<[f64; 3]>>>,
    pub(super) maneuvers: BTreeMap<u32, BTreeMap<usize, Option<[f64; 4]>>>,
}

impl Runs {
    /// The runs of a journal.
    pub(super) fn add(&mut self, entries: Vec<Entry>) {
        for e in entries {
            match e {
                Entry::Trim { id, run, blocks } => {
                    self.trims.entry(id).or_default().insert(run, blocks);
                }
                Entry::Maneuver { id, run, result } => {
                    self.maneuvers.entry(id).or_default().insert(run, result);
                }
            }
        }
    }

    /// How many of the campaign's runs (the first `runs` of each primitive) are done.
    pub(super) fn done(&self, catalog: &Catalog, runs: usize) -> usize {
        let trims = catalog.trims.iter().filter_map(|t| self.trims.get(&t.id));
        let mans = catalog
            .maneuvers
            .iter()
            .filter_map(|m| self.maneuvers.get(&m.id));
        trims.map(|r| r.range(..runs).count()).sum::<usize>()
            + mans.map(|r| r.range(..runs).count()).sum::<usize>()
    }
}

/// The runs of `items` (each `runs` times, by `id`) not yet in `done`, in catalogue order.
fn runs_left<'a, T, V>(
    items: &'a [T],
    id: impl Fn(&T) -> u32,
    done: &BTreeMap<u32, BTreeMap<usize, V>>,
    runs: usize,
) -> Vec<(&'a T, usize)> {
    let left = |item: &'a T| {
        let done = done.get(&id(item));
        let runs = 0..runs;
        runs.filter(move |r| done.is_none_or(|d| !d.contains_key(r)))
            .map(move |r| (item, r))
    };
    items.iter().flat_map(left).collect()
}

/// The campaign's flight: every run not yet in the journal, trims first (a maneuver ends in
/// its end trim's measured band), each written to the journal as it ends.
pub(super) struct Campaign<'c> {
    pub(super) catalog: &'c Catalog,
    pub(super) opts: &'c CharacterizeOptions,
    pub(super) runs: Runs,
    pub(super) journal: &'c mut std::fs::File,
    pub(super) summary: &'c mut CharacterizeSummary,
    pub(super) bar: &'c indicatif::ProgressBar,
    /// The trim the vehicle is settled in (a chained run may step from it).
    pub(super) settled_in: Option<u32>,
}

impl<'c> Campaign<'c> {
    /// Flies the runs; returns why it stopped early (None: every run flown) and the trims'
    /// rows once every trim is measured (the maneuvers end in their end trim's band).
    pub(super) async fn fly(
        &mut self,
        fl: &mut Flyer<'_>,
    ) -> Result<(Option<Halt>, Vec<automaton::library::Trim>)> {
        if let Some(h) = self.fly_trims(fl).await? {
            return Ok((Some(h), Vec::new()));
        }
        let trims = self.trim_rows();
        Ok((self.fly_maneuvers(fl, &trims).await?, trims))
    }

    /// Every trim run not yet done, each written to the journal as it ends. Chained, the
    /// first that fits from here is flown from here; else the first, repositioned for.
    async fn fly_trims(&mut self, fl: &mut Flyer<'_>) -> Result<Option<Halt>> {
        let opts = self.opts;
        let mut todo = runs_left(&self.catalog.trims, |t| t.id, &self.runs.trims, opts.runs);
        while !todo.is_empty() {
            let pose = fl.last_e.as_ref().map(Pose::of);
            let secs = opts.settle_s + opts.window_s;
            let fits = |t: &CatalogTrim| trim_fits(&opts.safety_box, pose, t, secs);
            let here = if opts.chain {
                todo.iter().position(|(t, _)| fits(t))
            } else {
                None
            };
            let (t, run) = todo.remove(here.unwrap_or(0));
            self.bar
                .set_message(format!("trim {} ({}) run {}", t.id, t.description, run + 1));
            let start = match here {
                Some(_) => None,
                None => Some(
                    start_point(t, t, 0.0, opts.settle_s, opts.window_s, &opts.safety_box)
                        .expect("checked before take-off"),
                ),
            };
            let blocks = match fl.trim_run(t, start, opts).await? {
                Ok((b, true)) => b,
                Ok((b, false)) => {
                    self.summary.trims_not_steady += 1;
                    eprintln!(
                        "ma-agent: trim {} run {}: its block means were still not steady \
                         after {} s more (or at the box's edge); kept",
                        t.id,
                        run + 1,
                        opts.max_maneuver_s
                    );
                    b
                }
                Err(h) => return Ok(Some(h)),
            };
            self.record(&Entry::Trim {
                id: t.id,
                run,
                blocks: blocks.clone(),
            })?;
            self.runs.trims.entry(t.id).or_default().insert(run, blocks);
            self.settled_in = Some(t.id);
        }
        Ok(None)
    }

    /// Every trim's row from its runs (all measured).
    fn trim_rows(&self) -> Vec<automaton::library::Trim> {
        let runs = self.opts.runs;
        let rows_of = |id: u32| -> Vec<[f64; 3]> {
            let r = &self.runs.trims[&id];
            r.range(..runs)
                .flat_map(|(_, b)| b.iter().copied())
                .collect()
        };
        let trims = self.catalog.trims.iter();
        trims.map(|t| trim_row(t, &rows_of(t.id))).collect()
    }

    /// Every maneuver run not yet done, each ending in its end trim's band (`trims`), each
    /// written to the journal as it ends; chained, in the order [`choose`] picks.
    async fn fly_maneuvers(
        &mut self,
        fl: &mut Flyer<'_>,
        trims: &[automaton::library::Trim],
    ) -> Result<Option<Halt>> {
        let (opts, catalog) = (self.opts, self.catalog);
        let rules = opts.rules();
        let mut todo = runs_left(
            &catalog.maneuvers,
            |m| m.id,
            &self.runs.maneuvers,
            opts.runs,
        );
        while let Some((i, how)) = self.next_maneuver(&todo, fl) {
            let (m, run) = todo.remove(i);
            let (a, b) = (self.trim_of(m.from), self.trim_of(m.to));
            let band = trim_band(trims, m.to, &rules);
            let what = format!("maneuver {} ({}) run {}", m.id, m.description, run + 1);
            self.bar.set_message(what);
            let step_rad = m.course_step_deg.to_radians();
            let mut how = how;
            let result = loop {
                let lead = self.lead(how, (a, b), step_rad, trims);
                match fl.maneuver_run((a, b), step_rad, band, lead, opts).await? {
                    Err(h) => return Ok(Some(h)),
                    Ok(RunEnd::Settled(r)) => break Some(r),
                    Ok(RunEnd::NotSettled) => break None,
                    Ok(RunEnd::NoRoom) if how != Start::Reposition => {
                        self.summary.runs_cut_for_room += 1;
                        eprintln!(
                            "ma-agent: maneuver {} run {}: not settled when the box ran out of \
                             room; flying it again from a start point that centres its path",
                            m.id,
                            run + 1
                        );
                        how = Start::Reposition;
                    }
                    Ok(RunEnd::NoRoom) => break None,
                }
            };
            self.settled_in = result.is_some().then_some(m.to);
            if result.is_none() {
                self.summary.runs_not_settled += 1;
                eprintln!(
                    "ma-agent: maneuver {} run {}: did not settle in trim {} within {} s",
                    m.id,
                    run + 1,
                    m.to,
                    opts.max_maneuver_s
                );
            }
            self.record(&Entry::Maneuver {
                id: m.id,
                run,
                result,
            })?;
            self.runs
                .maneuvers
                .entry(m.id)
                .or_default()
                .insert(run, result);
        }
        Ok(None)
    }

    /// How a maneuver run from `a` to `b` starts, counted. Chained: `dwell_s` in the trim
    /// the last run settled in, from its settling point. From here: the start trim until
    /// settled in its measured band (as a chained run's is), then the same dwell, or
    /// `settle_s` if it has not settled by then (the flight [`choose`] checked against the
    /// box; a settling confirmed by then already holds the dwell).
    /// Repositioned: the hover at the run's start point, then `settle_s` in the start trim.
    fn lead(
        &mut self,
        how: Start,
        (a, b): (&CatalogTrim, &CatalogTrim),
        step_rad: f64,
        trims: &[automaton::library::Trim],
    ) -> Lead {
        let opts = self.opts;
        let starts = &mut self.summary.maneuver_starts;
        let (reposition_to, settle_in, hold_s) = match how {
            Start::Chained => {
                starts.chained += 1;
                (None, None, opts.dwell_s)
            }
            Start::FromHere => {
                starts.from_here += 1;
                let band = trim_band(trims, a.id, &opts.rules());
                (None, Some((band, opts.settle_s)), opts.dwell_s)
            }
            Start::Reposition => {
                starts.repositioned += 1;
                let (settle, path) = (opts.settle_s, MANEUVER_PATH_S);
                let at = start_point(a, b, step_rad, settle, path, &opts.safety_box);
                (Some(at.expect("checked before take-off")), None, settle)
            }
        };
        Lead {
            reposition_to,
            settle_in,
            hold_s,
        }
    }

    /// The catalogue's trim `id`.
    fn trim_of(&self, id: u32) -> &'c CatalogTrim {
        self.catalog
            .trim(id)
            .expect("catalogue maneuvers name its trims")
    }

    /// The next of the maneuver runs `todo` and how it starts: chained, as [`choose`] picks
    /// from where the vehicle is; else the first, repositioned for.
    fn next_maneuver(
        &self,
        todo: &[(&CatalogManeuver, usize)],
        fl: &Flyer<'_>,
    ) -> Option<(usize, Start)> {
        if !self.opts.chain {
            return (!todo.is_empty()).then_some((0, Start::Reposition));
        }
        let todos: Vec<Todo> = todo
            .iter()
            .map(|(m, _)| Todo {
                from: self.trim_of(m.from),
                to: self.trim_of(m.to),
                step_rad: m.course_step_deg.to_radians(),
            })
            .collect();
        let pose = fl.last_e.as_ref().map(Pose::of);
        let times = (self.opts.dwell_s, self.opts.settle_s);
        choose(&todos, self.settled_in, pose, &self.opts.safety_box, times)
    }

    /// A finished run: a journal line (flushed), counted and shown.
    fn record(&mut self, entry: &Entry) -> Result<()> {
        let line = serde_json::to_string(entry)?;
        writeln!(self.journal, "{line}").and_then(|()| self.journal.flush())?;
        self.summary.runs_flown += 1;
        self.bar.inc(1);
        Ok(())
    }
}

/// Trim `id`'s measured row among `trims` (every trim is measured before any maneuver).
fn row_of(trims: &[automaton::library::Trim], id: u32) -> &automaton::library::Trim {
    let row = trims.iter().find(|t| t.id == id);
    row.expect("rows of every trim")
}

/// The settling band of trim `id`, from its measured row among `trims`.
fn trim_band(
    trims: &[automaton::library::Trim],
    id: u32,
    rules: &automaton::steady::Rules,
) -> Band {
    Band::of(row_of(trims, id), rules)
}

/// Every run flown: the library (trims, and maneuvers from the runs that settled) with the
/// vehicle's identity, and its report, written beside each other.
pub(super) async fn write_library(
    catalog: &Catalog,
    opts: &CharacterizeOptions,
    frame: CommandFrame,
    runs: &Runs,
    trims: Vec<automaton::library::Trim>,
    summary: &mut CharacterizeSummary,
    (link, url): (&crate::link::Link, &str),
) -> Result<()> {
    // Every run flown: the library and its report.
    let mut maneuvers = Vec::with_capacity(catalog.maneuvers.len());
    let mut unsettled = Vec::new();
    for m in &catalog.maneuvers {
        let ok: Vec<[f64; 4]> = runs.maneuvers[&m.id]
            .range(..opts.runs)
            .filter_map(|(_, r)| *r)
            .collect();
        if ok.is_empty() {
            unsettled.push(format!("maneuver {} ({})", m.id, m.description));
            continue;
        }
        let end = row_of(&trims, m.to);
        maneuvers.push(maneuver_row(m, &ok, end, summary.sample_interval_s));
    }
    if !unsettled.is_empty() {
        summary.message = format!(
            "no run of {} settled: no library written (journal kept)",
            unsettled.join(", ")
        );
        return Ok(());
    }
    let meta = library_meta(catalog, opts, frame, (link, url)).await;
    let lib = Library::from_parts(meta, trims, maneuvers, &opts.out)?;
    std::fs::write(&opts.out, lib.to_toml())
        .with_context(|| format!("writing {}", opts.out.display()))?;
    let report = opts.out.with_extension("md");
    std::fs::write(&report, report_markdown(&lib, summary, opts.runs))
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
    Ok(())
}

/// The characterized library's meta: what made it, when, over which link, by which rules,
/// and the vehicle's identity (so that `fly` knows the library is this vehicle's).
async fn library_meta(
    catalog: &Catalog,
    opts: &CharacterizeOptions,
    frame: CommandFrame,
    (link, url): (&crate::link::Link, &str),
) -> Meta {
    let s = |x: String| toml::Value::String(x);
    let mut extra = BTreeMap::new();
    extra.insert("generator".into(), s("ma-agent characterize".into()));
    extra.insert("date".into(), s(today_utc()));
    extra.insert("link".into(), s(url.to_owned()));
    extra.insert("runs".into(), toml::Value::Integer(opts.runs as i64));
    let protocol = if opts.chain {
        format!(
            "chained: a maneuver steps from the trim the last settled in {} s after its \
             settling point where the box has room, else from its start trim flown from where \
             the vehicle is until settled (at most {} s), else from a repositioned hover",
            opts.dwell_s, opts.settle_s
        )
    } else {
        format!(
            "every run from a hover repositioned to centre its path, {} s in the start trim",
            opts.settle_s
        )
    };
    extra.insert("protocol".into(), s(protocol));
    extra.insert(
        "rules".into(),
        s(format!(
            "automaton::steady: trims from 1-s block means, maneuvers from command steps until \
             the centred 1-s average stays in the end trim's band (at least +/-{} m/s) for {} s; \
             from telemetry (LOCAL_POSITION_NED, ATTITUDE)",
            opts.band_uv_m_s, opts.hold_s
        )),
    );
    let identity = crate::identity::read(link, Duration::from_secs(5)).await;
    extra.insert("identity".into(), identity.to_toml());
    let vehicle = match &opts.connect {
        Some(u) => format!("MAVLink system {} on {u}", link.target()),
        None => "the bundled xcell-sim over MAVLink".into(),
    };
    Meta {
        name: format!("{}-characterized", catalog.name),
        vehicle,
        complete: true,
        provisional: false,
        command_frame: frame,
        accel_feedforward: opts.accel_feedforward,
        command_shaping: opts.shaping,
        extra,
    }
}
