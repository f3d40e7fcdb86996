//! `ma-agent fly`: a mission, the vehicle (bundled simulator or a real one), the table,
//! and the control loop between them.

use crate::guidance::{Guidance, Leg};
use crate::link::Link;
use crate::pass_tables::PassTables;
use crate::ready::{prepare, wait_ready, StateRate, COMMAND_TIMEOUT};
use crate::record::Record;
use crate::supervisor::{Action, Event};
use anyhow::{bail, Context, Result};
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};
use std::time::Duration;

pub mod actions;
mod current;
mod setup;
mod sim;
mod speed;
mod summary;
use sim::load_sidecar;
pub(crate) use sim::start_bundled_sim;
pub use sim::SimSidecar;
pub use summary::{
    estimate, estimate_of, FlightSummary, FlyOptions, SetupTimings, WaypointSummary,
};

pub use crate::supervisor::{GIVE_UP_LINK, HEARTBEAT_LOST, STALE_STATE};
use setup::{build_tables, choose_library, legs_of, MissionLegs};

/// Fly a mission; returns the summary (also when the flight fails).
pub async fn fly(opts: FlyOptions) -> Result<FlightSummary> {
    let file_mission = match &opts.mission {
        Some(p) if opts.skip_unsupported => Some(warn_skipped(missions::load_skipping(p)?)),
        Some(p) => Some(missions::load(p)?),
        None if opts.connect.is_none() => {
            bail!("--from-vehicle needs --connect (the bundled simulator starts with no mission)")
        }
        None => None,
    };
    // What cannot be flown is an error now, before a vehicle is started or met.
    if let Some(m) = &file_mission {
        for line in legs_of(m, setup::file_home(m), &opts)?.left_out {
            eprintln!("ma-agent: warning: {line}");
        }
    }
    let side = match &opts.mission {
        Some(p) => load_sidecar(p)?,
        None => SimSidecar::default(),
    };
    // SIGINT or SIGTERM at any stage: set-up is abandoned with a summary; in flight the
    // loop commands a hover first.
    let mut stop = shutdown_signal();
    let mut record = match &opts.record {
        Some(dir) => Some(Record::create(dir)?),
        None => None,
    };
    let started = std::time::Instant::now();
    let since = move || Some(started.elapsed().as_secs_f64());
    let mut timings = SetupTimings::default();
    let setup = async {
        // The bundled simulator starts in the sidecar's state (e.g. flying north at 3 m/s):
        // its tables are built first, so that the agent takes over in that state.
        let mut bundled_tables = match &opts.connect {
            None => Some(
                build_tables(opts.clone(), file_mission.as_ref(), true)
                    .await
                    .context("building the tables")??,
            ),
            Some(_) => None,
        };
        let (_sim, url) = match &opts.connect {
            Some(u) => (None, u.clone()),
            None => {
                let speedup = opts.speedup.or(side.speedup).unwrap_or(10.0);
                // The vehicle starts where the mission was planned, unless the sidecar
                // says otherwise.
                let home = side.home.clone().or_else(|| {
                    let h = file_mission.as_ref()?.home?;
                    Some(format!("{},{},{}", h.lat_deg, h.lon_deg, h.alt_amsl_m))
                });
                let side = SimSidecar {
                    signing: opts.signing.clone(),
                    home,
                    ..side.clone()
                };
                let (sim, url) = start_bundled_sim(&side, speedup).await?;
                eprintln!("ma-agent: started the bundled simulator on {url} (speed-up {speedup})");
                (Some(sim), url)
            }
        };
        let mut link = Link::connect_signed(
            &url,
            opts.system_id,
            opts.component_id,
            opts.ready_timeout,
            opts.signing.as_ref(),
        )
        .await?;
        eprintln!("ma-agent: connected to system {} on {url}", link.target());
        // The library for the vehicle met (`identity`): --library, else the built-in one
        // characterized on it, else the envelope library with a warning.
        let o = choose_library(&link, &opts, &url).await;
        // The tables build while the vehicle boots and its EKF converges (the bundled
        // simulator's were built before it started, above).
        let tables = match bundled_tables.take() {
            Some(built) => tokio::task::spawn_blocking(move || Ok(built)),
            None => build_tables(o, file_mission.as_ref(), false),
        };
        let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
        // The ready deadline runs from here, when the agent starts waiting for the vehicle;
        // time spent on tables after the vehicle is ready is added to it.
        let mut ready_by = tokio::time::Instant::now() + opts.ready_timeout;
        let home = wait_ready(&link, period, ready_by, opts.ready_timeout).await?;
        timings.vehicle_ready_s = since();
        let tables_from = tokio::time::Instant::now();
        let (lib, policy) = tables.await.context("building the tables")??;
        timings.tables_ready_s = since();
        link.set_limits(
            crate::telemetry::SetpointLimits::of_library(&lib).capped(opts.max_speed_m_s),
        );
        // The vehicle's own mission: its item numbers are the vehicle's (MISSION_CURRENT).
        let mut from_vehicle = false;
        let mission = match file_mission {
            Some(m) => m,
            None => {
                let items = link.download_mission().await?;
                let ardupilot = link
                    .state
                    .lock()
                    .expect("state lock")
                    .heartbeat
                    .as_ref()
                    .is_some_and(|h| h.autopilot == mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
                // ArduPilot's item 0 is home; PX4 has no home slot.
                from_vehicle = true;
                let (items, first_seq) = if ardupilot && !items.is_empty() {
                    (&items[1..], 1)
                } else {
                    (&items[..], 0)
                };
                eprintln!(
                    "ma-agent: downloaded {} mission items from the vehicle",
                    items.len()
                );
                let home_geo = missions::GeoPoint {
                    lat_deg: home.0,
                    lon_deg: home.1,
                    alt_amsl_m: home.2,
                };
                let source = format!("vehicle {url}");
                if opts.skip_unsupported {
                    warn_skipped(missions::from_items_skipping(
                        items,
                        first_seq,
                        Some(home_geo),
                        &source,
                    )?)
                } else {
                    missions::from_items(items, first_seq, Some(home_geo), &source)?
                }
            }
        };
        let mission_legs = legs_of(&mission, home, &opts)?;
        let cap_lines = mission_legs.distinct_caps();
        let MissionLegs {
            legs,
            takeoff_alt,
            land_at_end,
            seqs,
            actions: leg_actions,
            after,
            headings,
            capped_at_lap,
            left_out,
            speed_caps,
            ..
        } = mission_legs;
        // DO_CHANGE_SPEED: a reduced library and its tables per limit below the library's
        // own top speed (cached by the table build above for a file mission).
        let top = lib.max_speed_m_s();
        let speed_caps: Vec<Option<f64>> = speed_caps
            .into_iter()
            .map(|c| c.filter(|&v| v < top - 1e-9))
            .collect();
        let caps: Vec<(f64, String)> = cap_lines
            .into_iter()
            .filter(|(v, _)| *v < top - 1e-9)
            .collect();
        let classes = if caps.is_empty() {
            Vec::new()
        } else {
            let o = opts.clone();
            tokio::task::spawn_blocking(move || setup::speed_classes(&o, &caps))
                .await
                .context("building the DO_CHANGE_SPEED tables")??
        };
        if opts.mission.is_none() {
            for line in left_out {
                eprintln!("ma-agent: warning: {line}");
            }
        }
        if let Some(lap) = capped_at_lap {
            eprintln!(
                "ma-agent: {}: a DO_JUMP repeats for ever: flying until interrupted or lap {lap} (--max-laps)",
                mission.file.display()
            );
        }
        let laps = leg_actions
            .iter()
            .map(|(_, lap)| *lap)
            .collect::<Vec<u32>>();
        // The estimate is in the local frame, whose origin is the EKF's, not home (ArduPilot
        // sets home again at arming): the legs move by home's local position.
        let legs: Vec<Leg> = {
            let s = link.state.lock().expect("state lock");
            let finite = |v: f32| if v.is_finite() { v as f64 } else { 0.0 };
            let (hx, hy, hz) = s
                .home
                .as_ref()
                .map_or((0.0, 0.0, 0.0), |h| (finite(h.x), finite(h.y), finite(h.z)));
            legs.into_iter()
                .map(|l| Leg {
                    north_m: l.north_m + hx,
                    east_m: l.east_m + hy,
                    alt_m: l.alt_m - hz,
                    ..l
                })
                .collect()
        };
        let leg_seqs: Option<Vec<u16>> = from_vehicle.then(|| {
            seqs.iter()
                .map(|&s| s.min(u16::MAX as u32) as u16)
                .collect()
        });
        // Pass-through tables build on a thread of their own while the vehicle arms and
        // takes off; the flight waits for them at most --pass-wait after that.
        let mut pass_later = match (&policy, opts.pass_tables) {
            (Some(p), true) => Some(spawn_pass_tables(
                lib.clone(),
                p.clone(),
                legs.clone(),
                opts.pass_family,
            )),
            _ => None,
        };
        ready_by += tables_from.elapsed();
        let mut journal = crate::journal::Journal::open(&legs, opts.restart)?;
        if let Some(seqs) = &leg_seqs {
            if opts.restart {
                crate::journal::set_mission_current(&link, seqs[0]).await;
            } else if let Some(cur) = crate::journal::vehicle_current(&link).await {
                match crate::journal::legs_before(seqs, cur) {
                    Some(k) if k > journal.reached() => {
                        eprintln!(
                            "ma-agent: the vehicle's current mission item is {cur}: waypoints before it count as reached (--restart flies them)"
                        );
                        journal.reached_at_least(k);
                    }
                    None => eprintln!(
                        "ma-agent: the vehicle's current mission item {cur} is past the last waypoint: flying the whole mission"
                    ),
                    _ => {}
                }
            }
        }
        if journal.reached() > 0 {
            eprintln!(
                "ma-agent: resuming at waypoint {}/{}: an earlier run reached {} (journal {}; --restart flies them again)",
                journal.reached() + 1,
                legs.len(),
                journal.reached(),
                journal.path().display()
            );
        }
        prepare(&link, takeoff_alt.unwrap_or(legs[0].alt_m), ready_by).await?;
        timings.airborne_s = since();
        // The bundled simulator that `fly` started is ours: its flight waits for them, as
        // the tests that compare pass-through flights expect.
        let pass_wait = match opts.connect {
            Some(_) => opts.pass_wait,
            None => Duration::from_secs(24 * 3600),
        };
        let pass = match pass_later.as_mut() {
            None => PassTables::Exact(Vec::new()),
            Some(rx) => match tokio::time::timeout(pass_wait, rx).await {
                Ok(built) => {
                    pass_later = None;
                    timings.pass_tables_ready_s = since();
                    built.context("building the pass-through tables")??
                }
                Err(_) => {
                    eprintln!(
                        "ma-agent: the pass-through tables are still building {:.0} s after the take-off (--pass-wait): flying with the hover table and a look-ahead until they are ready",
                        opts.pass_wait.as_secs_f64()
                    );
                    PassTables::Exact(Vec::new())
                }
            },
        };
        link.statustext(&format!(
            "ma-agent: flying {} waypoints ({})",
            legs.len(),
            opts.policy
        ))
        .await?;
        Ok::<_, anyhow::Error>((
            lib,
            policy,
            pass,
            pass_later,
            _sim,
            link,
            legs,
            land_at_end,
            period,
            journal,
            leg_seqs,
            (leg_actions, after, headings, laps),
            (speed_caps, classes),
        ))
    };
    let (
        lib,
        policy,
        pass,
        mut pass_later,
        _sim,
        link,
        legs,
        land_at_end,
        period,
        mut journal,
        leg_seqs,
        (leg_actions, after, headings, laps),
        (speed_caps, classes),
    ) = tokio::select! {
        r = setup => r?,
        _ = stop.wait_for(|&s| s) => {
            eprintln!("ma-agent: interrupted during set-up");
            return Ok(FlightSummary {
                reached: false,
                flight_time_s: 0.0,
                final_error_m: None,
                policy: opts.policy.clone(),
                waypoints: Vec::new(),
                captures: 0,
                message: "interrupted during set-up".into(),
                rejected_samples: Default::default(),
                timings,
                actions: Vec::new(),
                laps: 0,
            });
        }
    };
    let n_legs = legs.len();
    // Waypoints an earlier run reached (journal): not flown again.
    let skip = journal.reached();
    let mut commander = crate::frame::Commander::new(lib.meta.command_frame);
    let first_plan = match (&policy, commander.estimate_opt(estimate(&link))) {
        (Some(p), Some(e)) => {
            let q = Guidance::nearest_trim(&lib, e.u_m_s, e.v_m_s, e.r_rad_s);
            let goal = automaton::plan::Goal {
                north_m: legs[skip].north_m,
                east_m: legs[skip].east_m,
                radius_m: legs[skip].radius_m,
            };
            Some(automaton::plan::plan(
                p,
                &lib,
                automaton::Pose::new(e.north_m, e.east_m, e.heading_rad),
                q,
                goal,
                120.0,
            ))
        }
        _ => None,
    };
    let goals: Vec<(f64, f64, f64)> = legs
        .iter()
        .map(|l| (l.north_m, l.east_m, l.radius_m))
        .collect();
    // The core of the speed limit in force on a leg (DO_CHANGE_SPEED), at that leg.
    let cores = speed::Cores {
        lib: &lib,
        policy: policy.as_ref(),
        classes: &classes,
        legs: &legs,
        skip,
        headings: &headings,
        policy_name: &opts.policy,
        max_speed_m_s: opts.max_speed_m_s,
        dt_s: period.as_secs_f64(),
    };
    let mut active_cap = speed_caps.get(skip).copied().flatten();
    let (guidance, core_lib) = cores.core(active_cap, &pass);
    let mut supervisor =
        crate::supervisor::Supervisor::new(guidance, core_lib, skip, n_legs, opts.timeout_s)
            .with_laps(laps.clone());
    // The DO commands of the legs still to fly, run at their place (`actions`).
    let mut runner = actions::Actions::new(
        leg_actions.into_iter().skip(skip).collect(),
        after,
        (link.target(), 1),
        (opts.system_id, opts.component_id),
    );
    let lap_of = |leg: usize| laps.get(leg).copied().unwrap_or(1);
    let mut ticks = link.ticks.clone();
    let mut state_rate = StateRate::new(&link, period);
    let t_start = estimate(&link).map_or(0.0, |e| e.t_s);
    supervisor.start_at(t_start);
    let mut message = String::new();
    // A ground station's change of the vehicle's current item (`current`).
    let mut watch = current::CurrentWatch::default();
    let mut watched_at = None;
    let mut current_leg = None;
    // The pass-through tables of the library's own core (they may arrive in flight).
    let mut main_pass: &PassTables = &pass;
    if let Some(&s) = leg_seqs.as_ref().and_then(|s| s.get(skip)) {
        watch.agent_set(s);
    }
    // The async edge: the link's state becomes events, the supervisor's actions go out.
    while !supervisor.finished() {
        let event = tokio::select! {
            _ = stop.wait_for(|&s| s) => Event::Interrupt,
            built = async { pass_later.as_mut().expect("guarded").await }, if pass_later.is_some() => {
                pass_later = None;
                match built {
                    Ok(Ok(tables)) => {
                        // Built during the flight: they live until the process ends.
                        let tables: &'static PassTables = Box::leak(Box::new(tables));
                        main_pass = tables;
                        if active_cap.is_none() {
                            supervisor.guidance_mut().set_pass_tables(
                                tables.tables(&legs).into_iter().skip(skip).collect(),
                                tables.choices(&legs).into_iter().skip(skip).collect(),
                            );
                        }
                        timings.pass_tables_ready_s = since();
                        eprintln!("ma-agent: the pass-through tables are ready: flying with them from now on");
                    }
                    Ok(Err(e)) => eprintln!("ma-agent: warning: building the pass-through tables failed ({e:#}): flying on with the hover table"),
                    Err(_) => eprintln!("ma-agent: warning: the pass-through table builder stopped: flying on with the hover table"),
                }
                continue;
            }
            r = tokio::time::timeout(STALE_STATE, ticks.changed()) => {
                let heartbeat_age = link.state.lock().expect("state lock").heartbeat_at.map_or(Duration::MAX, |t| t.elapsed());
                match r {
                    Err(_) => Event::Stale { heartbeat_age },
                    Ok(_) => Event::State {
                        estimate: commander.estimate_opt(estimate(&link)),
                        mode: link.state.lock().expect("state lock").mode(),
                        heartbeat_age,
                    },
                }
            }
        };
        if let Some(seqs) = &leg_seqs {
            let reported = link.state.lock().expect("state lock").mission_current;
            if let Some((at, seq)) = reported.filter(|&(at, _)| Some(at) != watched_at) {
                watched_at = Some(at);
                if let Some(seq) = watch.reported(seq) {
                    current::on_ground_station_current(&mut supervisor, seqs, skip, seq);
                }
            }
        }
        let mut streamed = false;
        for action in supervisor.on(event) {
            match action {
                Action::Velocity {
                    u_m_s,
                    v_m_s,
                    vz_m_s,
                    r_rad_s,
                } => {
                    let sent = commander
                        .velocity(&link, u_m_s, v_m_s, vz_m_s, r_rad_s)
                        .await;
                    if timings.first_setpoint_s.is_none() {
                        timings.first_setpoint_s = since();
                    }
                    if matches!(event, Event::State { .. }) && !supervisor.finished() {
                        // A set-point of the control loop: a failure to send is an error.
                        sent?;
                        streamed = true;
                    }
                }
                Action::Position(target) => {
                    commander.hold_course();
                    let sent = link.position_target(target).await;
                    if matches!(event, Event::State { .. }) && !supervisor.finished() {
                        sent?;
                        streamed = true;
                    }
                }
                Action::Say(line) => eprintln!("ma-agent: {line}"),
                Action::Reached(r) => {
                    journal.record(r.index + 1)?;
                    let lap = lap_of(r.index);
                    let text = if laps.last().is_some_and(|&l| l > 1) {
                        format!("ma-agent: waypoint {} reached (lap {lap})", r.index + 1)
                    } else {
                        format!("ma-agent: waypoint {} reached", r.index + 1)
                    };
                    link.statustext(&text).await?;
                }
                Action::Record {
                    estimate: est,
                    output: out,
                } => {
                    let acks = link.take_acks();
                    // DO_CHANGE_SPEED: the leg's speed limit flies with its own core.
                    let cap = speed_caps.get(skip + out.leg).copied().flatten();
                    if cap != active_cap && skip + out.leg < n_legs {
                        active_cap = cap;
                        let (g, l) = cores.core(cap, main_pass);
                        supervisor.replace_guidance(g.starting_at_leg(out.leg), l);
                        let speed = cap.map_or("the library's own speeds".to_string(), |v| {
                            format!("at most {v} m/s")
                        });
                        eprintln!(
                            "ma-agent: DO_CHANGE_SPEED: waypoint {} on flies {speed}",
                            skip + out.leg + 1
                        );
                    }
                    // The vehicle's current item follows the leg being flown: a waypoint
                    // with a hold stays current through the hold, as in AUTO.
                    if let Some(&seq) = leg_seqs.as_ref().and_then(|s| s.get(skip + out.leg)) {
                        if current_leg != Some(out.leg) {
                            current_leg = Some(out.leg);
                            watch.agent_set(seq);
                            crate::journal::set_mission_current(&link, seq).await;
                        }
                    }
                    let at = actions::Where {
                        leg: out.leg,
                        t_s: est.t_s,
                        distance_m: out.distance_m,
                    };
                    if let Some(m) = runner.step(at, &acks, std::time::Instant::now()) {
                        link.send(&m).await?;
                    }
                    if let Some(rec) = record.as_mut() {
                        let sp = out.setpoint;
                        rec.row(est.north_m, est.east_m, &format!(
                            "{:.3},{:.3},{:.3},{:.3},{:.2},{:.3},{:.3},{:.4},{:.3},{:.3},{:.3},{:.4},{},{:.3},{:.3},{:?}",
                            est.t_s, est.north_m, est.east_m, est.alt_m, est.heading_rad.to_degrees(), est.u_m_s, est.v_m_s,
                            est.r_rad_s, sp.u_m_s, sp.v_m_s, sp.alt_m, sp.r_rad_s, out.leg + 1, out.distance_m,
                            out.time_to_go_s, format!("{:?}", out.activity).replace(',', ";")
                        ))?;
                    }
                }
                Action::Progress {
                    time_to_go_s,
                    distance_m,
                    waypoint,
                    time_boot_ms,
                } => {
                    if let Some(rec) = record.as_mut() {
                        rec.flush()?;
                    }
                    let _ = link.named_value("MA_TTG", time_to_go_s, time_boot_ms).await;
                    let _ = link.named_value("MA_DIST", distance_m, time_boot_ms).await;
                    let _ = link
                        .named_value("MA_WP", waypoint as f64, time_boot_ms)
                        .await;
                }
                Action::Finish(m) => message = m,
            }
        }
        if streamed {
            state_rate.check(&link).await?;
        }
    }
    let results = std::mem::take(&mut supervisor.results);
    let t_end = estimate(&link).map_or(t_start, |e| e.t_s);
    if skip + results.len() == n_legs {
        finish_actions(&link, &mut runner, n_legs - skip, t_end).await?;
    }
    let mut action_reports = std::mem::take(&mut runner.reports);
    for r in &mut action_reports {
        if r.leg > 0 {
            r.leg += skip;
        }
    }
    if let Some(rec) = record.take() {
        rec.finish(first_plan.as_ref(), &goals, &opts.policy)?;
    }
    if let (true, Some(seqs)) = (skip + results.len() == n_legs, &leg_seqs) {
        // Done: the vehicle's record goes back to the start, as the journal is removed.
        crate::journal::set_mission_current(&link, seqs[0]).await;
    }
    if land_at_end && skip + results.len() == n_legs {
        let r = link
            .command(MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], COMMAND_TIMEOUT)
            .await
            .unwrap_or(MavResult::MAV_RESULT_FAILED);
        eprintln!("ma-agent: landing ({r:?})");
    }
    // After the flight (its time is taken above): tables still building finish, for the
    // next flight.
    if let Some(rx) = pass_later.take() {
        eprintln!(
            "ma-agent: finishing the pass-through tables for the next flight (Ctrl-C skips)..."
        );
        tokio::select! {
            _ = rx => {}
            _ = stop.wait_for(|&s| s) => {}
        }
    }
    link.shutdown();
    let rejected_samples = link.state.lock().expect("state lock").rejected;
    if rejected_samples.total() > 0 {
        eprintln!(
            "ma-agent: dropped {} bad samples from the vehicle ({rejected_samples:?})",
            rejected_samples.total()
        );
    }
    let reached = skip + results.len() == n_legs;
    if message.is_empty() {
        message = if reached {
            "all waypoints reached".into()
        } else {
            "not every waypoint was reached".into()
        };
    }
    let waypoints = (0..n_legs)
        .map(|i| {
            let r = results.iter().find(|r| r.index == i);
            WaypointSummary {
                index: i,
                reached: r.is_some() || i < skip,
                earlier_run: i < skip,
                flown_time_s: r.map(|r| r.flown_time_s),
                predicted_time_s: r.map(|r| r.predicted_time_s),
                time_to_go_at_start_s: r.map(|r| r.time_to_go_at_start_s),
                error_m: r.map(|r| r.error_m),
                captured: r.is_some_and(|r| r.captured),
            }
        })
        .collect();
    let captures = results.iter().filter(|r| r.captured).count();
    Ok(FlightSummary {
        reached,
        flight_time_s: t_end - t_start,
        final_error_m: results.last().map(|r| r.error_m),
        policy: opts.policy.clone(),
        waypoints,
        captures,
        message,
        rejected_samples,
        timings,
        actions: action_reports,
        laps: results.last().map_or(0, |r| lap_of(r.index)),
    })
}

/// The mission's end: the DO command after the last waypoint goes out, and the answers
/// still awaited come in (at most [`actions::ACK_TIMEOUT`]), the vehicle holding its hover.
async fn finish_actions(
    link: &Link,
    runner: &mut actions::Actions,
    legs: usize,
    t_s: f64,
) -> Result<()> {
    runner.finish(t_s);
    let until = std::time::Instant::now() + actions::ACK_TIMEOUT + Duration::from_secs(1);
    while !runner.idle() && std::time::Instant::now() < until {
        let acks = link.take_acks();
        let t = estimate(link).map_or(t_s, |e| e.t_s);
        let at = actions::Where {
            leg: legs,
            t_s: t,
            distance_m: 0.0,
        };
        if let Some(m) = runner.step(at, &acks, std::time::Instant::now()) {
            link.send(&m).await?;
        }
        link.next_message(Duration::from_millis(100)).await;
    }
    Ok(())
}

/// `--skip-unsupported`: a warning for every item left out.
fn warn_skipped(mission: missions::Mission) -> missions::Mission {
    for u in &mission.skipped {
        eprintln!(
            "ma-agent: warning: {}: {} is not flown (--skip-unsupported)",
            mission.file.display(),
            u.describe()
        );
    }
    mission
}

/// Builds (or loads from the cache) the pass-through tables of `legs` on a thread of its
/// own: the precomputed family's members, or with `family` false the mission's own.
fn spawn_pass_tables(
    lib: automaton::Library,
    base: automaton::Policy,
    legs: Vec<Leg>,
    family: bool,
) -> tokio::sync::oneshot::Receiver<Result<PassTables>> {
    let (tx, rx) = tokio::sync::oneshot::channel();
    std::thread::spawn(move || {
        let built = if family {
            crate::pass_tables::Family::for_mission_reporting(&lib, &base, &legs)
                .map(PassTables::Family)
        } else {
            crate::pass_tables::build(&lib, &base, &legs, true).map(PassTables::Exact)
        };
        let _ = tx.send(built);
    });
    rx
}

/// Becomes true on SIGINT or SIGTERM.
pub(crate) fn shutdown_signal() -> tokio::sync::watch::Receiver<bool> {
    let (tx, rx) = tokio::sync::watch::channel(false);
    tokio::spawn(async move {
        #[cfg(unix)]
        {
            use tokio::signal::unix::{signal, SignalKind};
            match signal(SignalKind::terminate()) {
                Ok(mut term) => {
                    tokio::select! {
                        _ = tokio::signal::ctrl_c() => {}
                        _ = term.recv() => {}
                    }
                }
                Err(_) => {
                    let _ = tokio::signal::ctrl_c().await;
                }
            }
        }
        #[cfg(not(unix))]
        {
            let _ = tokio::signal::ctrl_c().await;
        }
        let _ = tx.send(true);
    });
    rx
}
