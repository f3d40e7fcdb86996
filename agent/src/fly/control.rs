//! The control loop: the link's state becomes supervisor events, and the supervisor's
//! actions go out (set-points, reached waypoints, DO commands, progress, the record). The
//! rules are the supervisor's; this is the async edge around them.

use super::actions::{self, Actions};
use super::current::{self, CurrentWatch};
use super::setup::first_plan;
use super::setup::Flight;
use super::speed::Cores;
use super::summary::{FlightSummary, FlyOptions, SetupTimings, StartPlan, WaypointSummary};
use super::tables::{finish_building, PassLater, PassUpdate};
use super::{estimate, since};
use crate::frame::Commander;
use crate::guidance::{LegResult, Output};
use crate::link::Link;
use crate::pass_tables::PassTables;
use crate::ready::{StateRate, COMMAND_TIMEOUT};
use crate::record::Record;
use crate::supervisor::{Action, Event, Supervisor, STALE_STATE};
use anyhow::Result;
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// What the loop keeps between steps, besides the supervisor.
struct Control<'f> {
    link: &'f Link,
    opts: &'f FlyOptions,
    cores: Cores<'f, 'f>,
    commander: Commander,
    runner: Actions,
    journal: crate::journal::Journal,
    record: Option<Record>,
    timings: SetupTimings,
    started: Instant,
    /// Legs an earlier run reached (not flown again); legs of the flight and laps.
    skip: usize,
    n_legs: usize,
    laps: Vec<u32>,
    /// A `--from-vehicle` mission: per leg its item on the vehicle, and its DO_JUMP items.
    items: Option<(&'f [u16], &'f [u16])>,
    speed_caps: &'f [Option<f64>],
    /// The DO_CHANGE_SPEED limit whose core flies now.
    active_cap: Option<f64>,
    /// The pass-through tables of the library's own core (they may arrive in flight).
    main_pass: &'f PassTables,
    /// A ground station's change of the vehicle's current item (`current`).
    watch: CurrentWatch,
    /// The number of the next MISSION_CURRENT change to read (None: none read yet).
    watched_from: Option<u64>,
    current_leg: Option<usize>,
    message: String,
    /// The start `fly::align` chose, for the summary.
    start_plan: Option<StartPlan>,
}

/// Flies the set-up flight until the supervisor ends it; returns the summary.
pub(super) async fn run(
    flight: Flight,
    opts: &FlyOptions,
    stop: &mut watch::Receiver<bool>,
    record: Option<Record>,
    timings: SetupTimings,
    started: Instant,
) -> Result<FlightSummary> {
    let (lib, legs, link, pass) = (&flight.lib, &flight.legs, &flight.link, &flight.pass);
    let laps: Vec<u32> = flight.leg_actions.iter().map(|(_, lap)| *lap).collect();
    let skip = flight.journal.reached(); // waypoints an earlier run reached: not flown again
    let mut commander = Commander::of_library(&lib.meta);
    let cores = Cores {
        lib,
        policy: flight.policy.as_ref(),
        classes: &flight.classes,
        legs,
        skip,
        headings: &flight.headings,
        policy_name: opts.policy,
        max_speed_m_s: opts.max_speed_m_s,
        dt_s: flight.period.as_secs_f64(),
        tuning: super::speed::Tuning::of(opts),
    };
    let active_cap = flight.speed_caps.get(skip).copied().flatten();
    let (guidance, core_lib) = cores.core(active_cap, pass);
    let mut supervisor = Supervisor::new(guidance, core_lib, skip, legs.len(), opts.timeout_s)
        .with_laps(laps.clone());
    let start_plan =
        super::align::start_course(opts, &mut commander, supervisor.guidance_mut(), lib, link);
    let first_plan = first_plan(&flight, skip, &mut commander);
    // Moved out: the journal, the tables building, the DO commands; the rest is borrowed.
    let (journal, mut pass_later) = (flight.journal, flight.pass_later);
    // The DO commands of the legs still to fly, run at their place (`actions`).
    let runner = Actions::new(
        flight.leg_actions.into_iter().skip(skip).collect(),
        flight.after,
        (link.target(), 1),
        (opts.system_id, opts.component_id),
    );
    let mut c = Control {
        link,
        opts,
        cores,
        commander,
        runner,
        journal,
        record,
        timings,
        started,
        skip,
        n_legs: legs.len(),
        laps,
        items: (flight.leg_seqs.as_deref()).map(|s| (s, &flight.jump_items[..])),
        speed_caps: &flight.speed_caps,
        active_cap,
        main_pass: pass,
        watch: CurrentWatch::starting_at(
            flight.leg_seqs.as_ref().and_then(|s| s.get(skip).copied()),
        ),
        watched_from: None,
        current_leg: None,
        message: String::new(),
        start_plan,
    };
    let t_start = estimate(link).map_or(0.0, |e| e.t_s);
    supervisor.start_at(t_start);
    c.fly_until_done(&mut supervisor, &mut pass_later, stop, flight.period)
        .await?;
    let reached = supervisor.all_reached();
    let t_end = estimate(link).map_or(t_start, |e| e.t_s);
    c.end(reached, t_end, flight.land_at_end, first_plan.as_ref())
        .await?;
    // After the flight (its time is taken above): tables still building finish, for the
    // next flight.
    finish_building(pass_later, stop).await;
    link.shutdown();
    Ok(c.summary(&mut supervisor, reached, t_end - t_start))
}

impl<'f> Control<'f> {
    /// The loop: the link's state becomes events, the supervisor's actions go out, until
    /// it ends the flight.
    async fn fly_until_done(
        &mut self,
        supervisor: &mut Supervisor<'f>,
        pass_later: &mut Option<PassLater>,
        stop: &mut watch::Receiver<bool>,
        period: Duration,
    ) -> Result<()> {
        let link = self.link;
        let mut ticks = link.ticks.clone();
        let mut state_rate = StateRate::new(link, period);
        while !supervisor.finished() {
            let event = tokio::select! {
                _ = stop.wait_for(|&s| s) => Event::Interrupt,
                update = async { pass_later.as_mut().expect("guarded").recv().await }, if pass_later.is_some() => {
                    if !self.take_pass_tables(supervisor, update) {
                        *pass_later = None;
                    }
                    continue;
                }
                r = tokio::time::timeout(STALE_STATE, ticks.changed()) => {
                    let heartbeat_age = link.heartbeat_age();
                    match r {
                        Err(_) => Event::Stale { heartbeat_age },
                        Ok(_) => Event::State {
                            estimate: self.commander.estimate_opt(estimate(link)),
                            mode: link.mode(),
                            heartbeat_age,
                        },
                    }
                }
            };
            self.follow_ground_station(supervisor);
            let mut streamed = false;
            for action in supervisor.on(event) {
                let in_loop = matches!(event, Event::State { .. }) && !supervisor.finished();
                streamed |= self.carry_out(action, in_loop, supervisor).await?;
            }
            if streamed {
                state_rate.check(link).await?;
            }
        }
        Ok(())
    }

    /// Pass-through tables built during the flight (a family member, or a mission's own
    /// tables): from now on the library's own core flies with them. Returns false once
    /// the builder is done (the channel closed, or it failed).
    fn take_pass_tables(
        &mut self,
        supervisor: &mut Supervisor<'f>,
        update: Option<Result<PassUpdate>>,
    ) -> bool {
        let tables = match update {
            Some(Ok(PassUpdate::Member(key, policy))) => {
                // The family so far and this member (the members are shared, not copied).
                let mut family = match self.main_pass {
                    PassTables::Family(f) => f.clone(),
                    PassTables::Exact(_) => crate::pass_tables::Family::default(),
                };
                family.insert(key, policy);
                eprintln!(
                    "ma-agent: pass-through family member ready (next {:.0} m, turn {:.0} deg): {} in use",
                    key.0.next_m(),
                    key.0.turn_rad().to_degrees(),
                    family.len()
                );
                PassTables::Family(family)
            }
            Some(Ok(PassUpdate::Exact(t))) => PassTables::Exact(t),
            None => {
                self.timings.pass_tables_ready_s = since(self.started);
                eprintln!("ma-agent: every pass-through table is ready");
                return false;
            }
            Some(Err(e)) => {
                eprintln!(
                    "ma-agent: warning: building the pass-through tables failed ({e:#}): flying on with those ready"
                );
                return false;
            }
        };
        // Built during the flight: they live until the process ends.
        let tables: &'static PassTables = Box::leak(Box::new(tables));
        self.main_pass = tables;
        if self.active_cap.is_none() {
            let legs = self.cores.legs;
            supervisor.guidance_mut().set_pass_tables(
                tables.tables(legs).into_iter().skip(self.skip).collect(),
                tables.choices(legs).into_iter().skip(self.skip).collect(),
            );
        }
        true
    }

    /// A ground station set the vehicle's current item (MISSION_CURRENT): see `current`.
    fn follow_ground_station(&mut self, supervisor: &mut Supervisor<'f>) {
        let Some(items) = self.items else {
            return;
        };
        // Every change since the last step, in order (the first step: the newest alone).
        let (changes, next) = self
            .link
            .read(|s| s.current_changes_from(self.watched_from));
        self.watched_from = Some(next);
        for seq in changes.into_iter().flatten() {
            let jump = self.watch.reported(seq).and_then(|seq| {
                current::ground_station_jump(supervisor.guidance_mut(), items, self.skip, seq)
            });
            if let Some(to) = jump {
                supervisor.jump(to);
                let t_s = estimate(self.link).map_or(0.0, |e| e.t_s);
                self.runner.jump_to(to - self.skip, t_s);
            }
        }
    }

    /// Carries out one supervisor action; `in_loop`: a set-point of the control loop,
    /// whose failure to send is an error. Returns whether a set-point was streamed.
    async fn carry_out(
        &mut self,
        action: Action,
        in_loop: bool,
        supervisor: &mut Supervisor<'f>,
    ) -> Result<bool> {
        let link = self.link;
        match action {
            Action::Velocity {
                u_m_s,
                v_m_s,
                vz_m_s,
                r_rad_s,
            } => {
                let sent = self
                    .commander
                    .velocity(link, u_m_s, v_m_s, vz_m_s, r_rad_s)
                    .await;
                if self.timings.first_setpoint_s.is_none() {
                    self.timings.first_setpoint_s = since(self.started);
                }
                if in_loop {
                    sent?;
                    return Ok(true);
                }
            }
            Action::CourseStep(step_rad) => self.commander.step_course(step_rad),
            Action::Position(target) => {
                self.commander.hold_course();
                let sent = link.position_target(target).await;
                if in_loop {
                    sent?;
                    return Ok(true);
                }
            }
            Action::Say(line) => eprintln!("ma-agent: {line}"),
            Action::Reached(r) => {
                self.journal.record(r.index + 1)?;
                if let Some(&seq) = self.items.and_then(|(s, _)| s.get(r.index)) {
                    link.mission_item_reached(seq).await?;
                }
                let lap = self.lap_of(r.index);
                let text = if self.laps.last().is_some_and(|&l| l > 1) {
                    format!("ma-agent: waypoint {} reached (lap {lap})", r.index + 1)
                } else {
                    format!("ma-agent: waypoint {} reached", r.index + 1)
                };
                link.statustext(&text).await?;
            }
            Action::Record {
                estimate: est,
                output: out,
            } => self.step_taken(&est, &out, supervisor).await?,
            Action::Progress {
                time_to_go_s,
                distance_m,
                waypoint,
                time_boot_ms,
            } => {
                if let Some(rec) = self.record.as_mut() {
                    rec.flush()?;
                }
                let _ = link.named_value("MA_TTG", time_to_go_s, time_boot_ms).await;
                let _ = link.named_value("MA_DIST", distance_m, time_boot_ms).await;
                let _ = link
                    .named_value("MA_WP", waypoint as f64, time_boot_ms)
                    .await;
            }
            Action::Finish(m) => self.message = m,
        }
        Ok(false)
    }

    /// After a control step: the leg's speed limit, the vehicle's current item, the DO
    /// commands due, and the record's row.
    async fn step_taken(
        &mut self,
        est: &crate::guidance::Estimate,
        out: &Output,
        supervisor: &mut Supervisor<'f>,
    ) -> Result<()> {
        let link = self.link;
        let acks = link.take_acks();
        let leg = self.skip + out.leg;
        // DO_CHANGE_SPEED: the leg's speed limit flies with its own core.
        let cap = self.speed_caps.get(leg).copied().flatten();
        if cap != self.active_cap && leg < self.n_legs {
            self.active_cap = cap;
            let (g, l) = self.cores.core(cap, self.main_pass);
            supervisor.replace_guidance(g.starting_at_leg(out.leg), l);
            let speed = cap.map_or("the library's own speeds".to_string(), |v| {
                format!("at most {v} m/s")
            });
            eprintln!(
                "ma-agent: DO_CHANGE_SPEED: waypoint {} on flies {speed}",
                leg + 1
            );
        }
        // The vehicle's current item follows the leg being flown: a waypoint with a hold
        // stays current through the hold, as in AUTO.
        if let Some(&seq) = self.items.and_then(|(s, _)| s.get(leg)) {
            if self.current_leg != Some(out.leg) {
                self.current_leg = Some(out.leg);
                self.watch.agent_set(seq);
                crate::journal::set_mission_current(link, seq).await;
            }
        }
        let at = actions::Where {
            leg: out.leg,
            t_s: est.t_s,
            distance_m: out.distance_m,
        };
        if let Some(m) = self.runner.step(at, &acks, Instant::now()) {
            link.send(&m).await?;
        }
        if let Some(rec) = self.record.as_mut() {
            let sp = out.setpoint;
            rec.row(est.north_m, est.east_m, &format!(
                "{:.3},{:.3},{:.3},{:.3},{:.2},{:.3},{:.3},{:.4},{:.3},{:.3},{:.3},{:.4},{},{:.3},{:.3},{:?}",
                est.t_s, est.north_m, est.east_m, est.alt_m, est.heading_rad.to_degrees(), est.u_m_s, est.v_m_s,
                est.r_rad_s, sp.u_m_s, sp.v_m_s, sp.alt_m, sp.r_rad_s, out.leg + 1, out.distance_m,
                out.time_to_go_s, crate::record::activity_field(&out.activity)
            ))?;
        }
        Ok(())
    }

    fn lap_of(&self, leg: usize) -> u32 {
        self.laps.get(leg).copied().unwrap_or(1)
    }

    /// The mission's end: the record's figure; and when every waypoint was reached, the
    /// last DO command and the answers awaited, the vehicle's current item back to the
    /// start, and the landing if the mission ends with one.
    async fn end(
        &mut self,
        reached: bool,
        t_end: f64,
        land_at_end: bool,
        first_plan: Option<&automaton::plan::Plan>,
    ) -> Result<()> {
        let link = self.link;
        if let Some(rec) = self.record.take() {
            let legs = self.cores.legs;
            let goals: Vec<_> = legs
                .iter()
                .map(|l| (l.north_m, l.east_m, l.radius_m))
                .collect();
            rec.finish(first_plan, &goals, self.opts.policy.name())?;
        }
        if !reached {
            return Ok(());
        }
        actions::finish(link, &mut self.runner, self.n_legs - self.skip, t_end).await?;
        if let Some((seqs, _)) = self.items {
            // Done: the vehicle's record goes back to the start, as the journal is removed.
            crate::journal::set_mission_current(link, seqs[0]).await;
        }
        if land_at_end {
            let r = link
                .command(MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], COMMAND_TIMEOUT)
                .await
                .unwrap_or(MavResult::MAV_RESULT_FAILED);
            eprintln!("ma-agent: landing ({r:?})");
        }
        Ok(())
    }

    /// The summary of the flight: per waypoint its result, and the DO commands' reports.
    /// `reached`: every waypoint reached or jumped over (`Supervisor::all_reached`); a
    /// waypoint flown twice (a jump back) shows its last flight.
    fn summary(
        mut self,
        supervisor: &mut Supervisor<'_>,
        reached: bool,
        flight_time_s: f64,
    ) -> FlightSummary {
        let results: Vec<LegResult> = std::mem::take(&mut supervisor.results);
        let skipped = std::mem::take(&mut supervisor.skipped);
        let (skip, n_legs) = (self.skip, self.n_legs);
        let rejected_samples = self.link.read(|s| s.rejected());
        if rejected_samples.total() > 0 {
            eprintln!(
                "ma-agent: dropped {} bad samples from the vehicle ({rejected_samples:?})",
                rejected_samples.total()
            );
        }
        let mut action_reports = std::mem::take(&mut self.runner.reports);
        for r in &mut action_reports {
            if r.leg > 0 {
                r.leg += skip;
            }
        }
        let message = match std::mem::take(&mut self.message) {
            m if !m.is_empty() => m,
            _ if reached => "all waypoints reached".into(),
            _ => "not every waypoint was reached".into(),
        };
        let waypoints = (0..n_legs)
            .map(|i| {
                let r = results.iter().rfind(|r| r.index == i);
                WaypointSummary {
                    index: i,
                    reached: r.is_some() || i < skip,
                    earlier_run: i < skip,
                    skipped: r.is_none() && skipped.contains(&i),
                    flown_time_s: r.map(|r| r.flown_time_s),
                    predicted_time_s: r.map(|r| r.predicted_time_s),
                    time_to_go_at_start_s: r.map(|r| r.time_to_go_at_start_s),
                    error_m: r.map(|r| r.error_m),
                    captured: r.is_some_and(|r| r.captured),
                    pass_table: r.map(|r| r.pass_table),
                    aim_peak_m_s: r.map(|r| r.aim_peak_m_s),
                }
            })
            .collect();
        FlightSummary {
            reached,
            flight_time_s,
            final_error_m: results.last().map(|r| r.error_m),
            policy: self.opts.policy.to_string(),
            waypoints,
            captures: results.iter().filter(|r| r.captured).count(),
            message,
            rejected_samples,
            timings: self.timings,
            actions: action_reports,
            laps: results.last().map_or(0, |r| self.lap_of(r.index)),
            goal_radius_m: self.cores.policy.map(|p| p.table.header.grid.radius_m),
            start_plan: self.start_plan,
        }
    }
}
