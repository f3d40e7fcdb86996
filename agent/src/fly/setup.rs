//! The flight's set-up, in the order a ground station would do it: the vehicle (bundled
//! simulator or a real one) and the library for it, its tables built while the vehicle
//! boots, the mission (the file's or the vehicle's own) as legs in the vehicle's local
//! frame, where an earlier run got to, the take-off, and the pass-through tables. The
//! result is a [`Flight`], ready for the control loop (`control`).

use super::actions::Pending;
use super::mission_legs::{file_home, legs_of, MissionLegs};
use super::sim::{open_vehicle, BundledSim, SimSidecar};
use super::speed::SpeedClasses;
use super::tables::{
    build_tables, choose_library, flight_library, with_goal_radius, PassLater, PassUpdate,
    TablesTask,
};
use super::takeoff::{finish_tables, take_off_meanwhile};
use super::vehicle_mission;
use super::{since, FlyOptions, SetupTimings};
use crate::guidance::{HeadingGoal, Leg};
use crate::journal::Journal;
use crate::link::Link;
use crate::pass_tables::PassTables;
use crate::ready::wait_ready;
use anyhow::{Context, Result};
use automaton::{Library, Policy};
use missions::Mission;
use std::time::{Duration, Instant};

/// Everything the control loop needs, set up.
pub(super) struct Flight {
    pub lib: Library,
    /// The hover table's policy (None: a baseline flies).
    pub policy: Option<Policy>,
    /// The pass-through tables ready at take-off, and those still building.
    pub pass: PassTables,
    pub pass_later: Option<PassLater>,
    /// The bundled simulator this flight started (stopped when dropped).
    pub _sim: Option<BundledSim>,
    pub link: Link,
    /// The legs in the vehicle's local frame; the first `journal.reached()` were reached
    /// by an earlier run.
    pub legs: Vec<Leg>,
    pub land_at_end: bool,
    pub period: Duration,
    pub journal: Journal,
    /// Per leg, its mission item on the vehicle (a `--from-vehicle` mission).
    pub leg_seqs: Option<Vec<u16>>,
    /// The vehicle's DO_JUMP items (`--from-vehicle`; `current::jump_target`).
    pub jump_items: Vec<u16>,
    /// Per leg: its DO commands and lap; the command after the last leg; its hold heading.
    pub leg_actions: Vec<(Vec<Pending>, u32)>,
    pub after: Option<Pending>,
    pub headings: Vec<Option<HeadingGoal>>,
    /// Per leg: the DO_CHANGE_SPEED limit in force (below the library's top speed), m/s,
    /// and each limit's reduced library and policy.
    pub speed_caps: Vec<Option<f64>>,
    pub classes: SpeedClasses,
}

/// Sets the flight up (see the module's doc), noting in `timings` when each stage was done.
pub(super) async fn set_up(
    opts: &FlyOptions,
    file_mission: Option<Mission>,
    side: SimSidecar,
    timings: &mut SetupTimings,
    started: Instant,
) -> Result<Flight> {
    let met = meet_vehicle(opts, file_mission.as_ref(), side, timings, started).await?;
    // From here on, the options of the vehicle met: its library, the hover goal radius.
    let opts = &met.opts.clone();
    let (mission_legs, leg_seqs, jump_items) = flight_mission(&met, file_mission, opts)?;
    let limits = mission_legs.speed_limits(&met.lib);
    let Met {
        sim,
        link,
        lib,
        tables,
        building,
        period,
        ready_by,
        ..
    } = met;
    let MissionLegs {
        legs,
        takeoff_alt,
        land_at_end,
        actions: leg_actions,
        after,
        headings,
        ..
    } = mission_legs;
    let journal = resume(&link, &legs, leg_seqs.as_deref(), opts.restart).await?;
    let takeoff_alt = takeoff_alt.unwrap_or(legs[0].alt_m);
    let speed_caps = limits.per_leg.clone();
    let finish = finish_tables(tables, (&lib, &legs, limits), opts, timings, started);
    let (tables, airborne) =
        take_off_meanwhile(&link, (finish, building), takeoff_alt, ready_by, started).await;
    timings.airborne_s = airborne?;
    let (policy, classes, mut pass_later) = tables?;
    let own = match opts.pass_family {
        true => crate::pass_tables::Family::own_keys(&legs),
        false => Vec::new(),
    };
    let pass = wait_pass_tables(opts, (&link, &own), &mut pass_later, timings, started).await?;
    link.statustext(&format!(
        "ma-agent: flying {} waypoints ({})",
        legs.len(),
        opts.policy
    ))
    .await?;
    Ok(Flight {
        lib,
        policy,
        pass,
        pass_later,
        _sim: sim,
        link,
        legs,
        land_at_end,
        period,
        journal,
        leg_seqs,
        jump_items,
        leg_actions,
        after,
        headings,
        speed_caps,
        classes,
    })
}

/// The vehicle met and ready, with its library; its tables building.
struct Met {
    sim: Option<BundledSim>,
    link: Link,
    /// The options for the vehicle met: its library (`choose_library`), the hover table's
    /// goal radius for the mission (`with_goal_radius`).
    opts: FlyOptions,
    lib: Library,
    /// `--from-vehicle`: the vehicle's mission, downloaded once it was met (home: its
    /// item 0).
    vehicle_mission: Option<Mission>,
    /// The hover table's policy for `lib`, building since the vehicle was met
    /// (built already for the bundled simulator).
    tables: TablesTask,
    /// Hears once a hover table build is under way (see `build_tables`).
    building: tokio::sync::oneshot::Receiver<()>,
    /// Home (lat, lon deg, alt AMSL m).
    home: (f64, f64, f64),
    period: Duration,
    /// The ready deadline (in the air, the time spent on tables after the vehicle was
    /// ready is added to it).
    ready_by: tokio::time::Instant,
}

/// The vehicle (started or connected) and the library for it, its tables building while it
/// boots; returns once the vehicle is ready.
async fn meet_vehicle(
    opts: &FlyOptions,
    file_mission: Option<&Mission>,
    side: SimSidecar,
    timings: &mut SetupTimings,
    started: Instant,
) -> Result<Met> {
    // The hover goal of a file mission is known now; the vehicle's own, once downloaded.
    let mut file_legs = file_mission.and_then(|m| prelim_legs(m, opts));
    let file_opts = match file_mission {
        Some(_) => with_goal_radius(opts, file_legs.as_ref()),
        None => opts.clone(),
    };
    let opts = &file_opts;
    // The bundled simulator starts in the sidecar's state (e.g. flying north at 3 m/s):
    // its tables are built first, so that the agent takes over in that state.
    let mut bundled_tables = match &opts.connect {
        None => {
            let lib = flight_library(opts)?;
            let (task, _) = build_tables(opts.clone(), lib.clone(), file_legs.take(), true);
            Some((lib, task.await.context("building the tables")??))
        }
        Some(_) => None,
    };
    let side = bundled_sidecar(side, opts, file_mission);
    let speedup = opts.speedup.or(side.speedup).unwrap_or(10.0);
    let (sim, mut link, url) = open_vehicle(
        opts.connect.as_deref(),
        &side,
        speedup,
        (opts.system_id, opts.component_id),
        opts.ready_timeout,
    )
    .await?;
    eprintln!("ma-agent: connected to system {} on {url}", link.target());
    // The library for the vehicle met (`identity`): --library, else the built-in one
    // characterized on it, else the envelope library with a warning.
    let mut o = choose_library(&link, opts, &url).await;
    // `--from-vehicle`: the mission is downloaded now, so that its tables build while the
    // vehicle readies (home is the vehicle's item 0 until the vehicle reports its own).
    let (vehicle_mission, legs) = match file_mission {
        Some(_) => (None, file_legs),
        None => {
            let m = vehicle_mission::download(&link, &url, &o).await?;
            let legs = prelim_legs(&m, &o);
            o = with_goal_radius(&o, legs.as_ref());
            (Some(m), legs)
        }
    };
    // The tables build while the vehicle boots and its EKF converges (the bundled
    // simulator's were built before it started, above, with `opts`).
    if bundled_tables.is_some() {
        o = opts.clone();
    }
    let (lib, (tables, building)) = tables_for(bundled_tables.take(), &o, legs)?;
    link.set_limits(crate::telemetry::SetpointLimits::of_library(&lib).capped(opts.max_speed_m_s));
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    // The ready deadline runs from here, when the agent starts waiting for the vehicle.
    let ready_by = tokio::time::Instant::now() + opts.ready_timeout;
    let home = wait_ready(&link, period, ready_by, opts.ready_timeout).await?;
    timings.vehicle_ready_s = since(started);
    Ok(Met {
        sim,
        link,
        opts: o,
        lib,
        vehicle_mission,
        tables,
        building,
        home,
        period,
        ready_by,
    })
}

/// The library and its tables for the vehicle met: the bundled simulator's, built before
/// it started (the handle ends at once, and the receiver never hears of a build), else
/// building now for the mission's `legs` (see `build_tables`).
fn tables_for(
    bundled: Option<(Library, super::tables::Tables)>,
    o: &FlyOptions,
    legs: Option<MissionLegs>,
) -> Result<(Library, (TablesTask, tokio::sync::oneshot::Receiver<()>))> {
    Ok(match bundled {
        Some((lib, tables)) => (
            lib,
            (
                tokio::task::spawn_blocking(move || Ok(tables)),
                tokio::sync::oneshot::channel().1,
            ),
        ),
        None => {
            let lib = flight_library(o)?;
            (lib.clone(), build_tables(o.clone(), lib, legs, false))
        }
    })
}

/// A mission's legs from its own home (or first waypoint), as known before the vehicle's
/// home is: for the tables built meanwhile (None: it does not make legs; the error comes
/// again with the vehicle's home). The legs from the vehicle's home are the same up to
/// the first approach.
fn prelim_legs(m: &Mission, o: &FlyOptions) -> Option<MissionLegs> {
    legs_of(m, file_home(m), o).ok()
}

/// The bundled simulator's sidecar with the flight's signing, starting where the mission
/// was planned unless the sidecar says otherwise.
fn bundled_sidecar(
    side: SimSidecar,
    opts: &FlyOptions,
    file_mission: Option<&Mission>,
) -> SimSidecar {
    let home = side.home.clone().or_else(|| {
        let h = file_mission?.home?;
        Some(format!("{},{},{}", h.lat_deg, h.lon_deg, h.alt_amsl_m))
    });
    SimSidecar {
        signing: opts.signing.clone(),
        home,
        ..side
    }
}

/// The mission to fly (the file's, or the vehicle's own downloaded) as legs in the
/// vehicle's local frame, and for the vehicle's own, each leg's mission item.
fn flight_mission(
    met: &Met,
    file_mission: Option<Mission>,
    opts: &FlyOptions,
) -> Result<(MissionLegs, Option<Vec<u16>>, Vec<u16>)> {
    // The vehicle's own mission: its item numbers are the vehicle's (MISSION_CURRENT).
    let from_vehicle = file_mission.is_none();
    let mission = match (file_mission, &met.vehicle_mission) {
        (Some(m), _) => m,
        (None, Some(m)) => vehicle_mission::with_home(m.clone(), met.home),
        (None, None) => anyhow::bail!("no mission: neither a file nor the vehicle's"),
    };
    let mut mission_legs = legs_of(&mission, met.home, opts)?;
    if from_vehicle {
        for line in &mission_legs.left_out {
            eprintln!("ma-agent: warning: {line}");
        }
    }
    if let Some(lap) = mission_legs.capped_at_lap {
        eprintln!(
            "ma-agent: {}: a DO_JUMP repeats for ever: flying until interrupted or lap {lap} (--max-laps)",
            mission.file.display()
        );
    }
    mission_legs.legs = in_local_frame(&met.link, std::mem::take(&mut mission_legs.legs));
    let leg_seqs = from_vehicle.then(|| {
        let seqs = &mission_legs.seqs;
        seqs.iter()
            .map(|&s| s.min(u16::MAX as u32) as u16)
            .collect()
    });
    let jump_items = from_vehicle.then(|| super::current::jump_items(&mission));
    let jump_items = jump_items.unwrap_or_default();
    Ok((mission_legs, leg_seqs, jump_items))
}

/// The legs moved into the estimate's local frame, whose origin is the EKF's, not home
/// (ArduPilot sets home again at arming): by home's local position.
fn in_local_frame(link: &Link, legs: Vec<Leg>) -> Vec<Leg> {
    let (hx, hy, hz) = link.read(|s| s.home_local_ned_m());
    legs.into_iter()
        .map(|l| Leg {
            north_m: l.north_m + hx,
            east_m: l.east_m + hy,
            alt_m: l.alt_m - hz,
            ..l
        })
        .collect()
}

/// The flight's journal, with where an earlier run got to: the journal's reached
/// waypoints, or for the vehicle's own mission its current item (the waypoints before it
/// count as reached); `--restart` flies them all and sets the vehicle's current item back
/// to the first.
async fn resume(
    link: &Link,
    legs: &[Leg],
    leg_seqs: Option<&[u16]>,
    restart: bool,
) -> Result<Journal> {
    let mut journal = Journal::open(legs, restart)?;
    let n_legs = legs.len();
    if let Some(seqs) = leg_seqs {
        if restart {
            crate::journal::set_mission_current(link, seqs[0]).await;
        } else if let Some(cur) = crate::journal::vehicle_current(link).await {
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
            "ma-agent: resuming at waypoint {}/{n_legs}: an earlier run reached {} (journal {}; --restart flies them again)",
            journal.reached() + 1,
            journal.reached(),
            journal.path().display()
        );
    }
    Ok(journal)
}

/// The pass-through tables at take-off: with the family, once every waypoint's `own`
/// member is in (the approach turns beside them come during the flight), or all of them
/// if that is sooner; a mission's own tables, once there. At most `--pass-wait` past the
/// take-off; then the members ready by then (the flight takes the others as they come,
/// and uses the hover table's look-ahead where it has none yet). While it waits the
/// vehicle holds its position under a GUIDED position target where it is (a hover
/// set-point, sent once the wait outlasts a second), and the operator hears how many of
/// the waypoints' members are ready, every few seconds (stderr and STATUSTEXT). The
/// bundled simulator that `fly` started is ours: its flight waits for them all, as the
/// tests that compare pass-through flights expect.
async fn wait_pass_tables(
    opts: &FlyOptions,
    (link, own): (&Link, &[crate::pass_tables::FamilyKey]),
    pass_later: &mut Option<PassLater>,
    timings: &mut SetupTimings,
    started: Instant,
) -> Result<PassTables> {
    let pass_wait = match opts.connect {
        Some(_) => opts.pass_wait,
        None => Duration::from_secs(24 * 3600),
    };
    let Some(rx) = pass_later.as_mut() else {
        return Ok(PassTables::Exact(Vec::new()));
    };
    let t0 = tokio::time::Instant::now();
    let until = t0 + pass_wait;
    let mut next_word = t0 + HOLD_AFTER;
    let mut family = crate::pass_tables::Family::default();
    let mut held = false;
    let done = |timings: &mut SetupTimings| {
        timings.pass_tables_ready_s = since(started);
        timings.pass_wait_s = Some(t0.elapsed().as_secs_f64());
    };
    loop {
        match tokio::time::timeout_at(until.min(next_word), rx.recv()).await {
            Ok(Some(Ok(PassUpdate::Member(key, policy)))) => {
                family.insert(key, policy);
                let flyable = !own.is_empty() && own.iter().all(|k| family.get(k).is_some());
                if flyable && opts.connect.is_some() {
                    // Not all ready yet: `pass_tables_ready_s` waits for the last (`control`).
                    timings.pass_wait_s = Some(t0.elapsed().as_secs_f64());
                    return Ok(PassTables::Family(family));
                }
            }
            Ok(Some(Ok(PassUpdate::Exact(tables)))) => {
                *pass_later = None;
                done(timings);
                return Ok(PassTables::Exact(tables));
            }
            Ok(Some(Err(e))) => return Err(e.context("building the pass-through tables")),
            Ok(None) => {
                *pass_later = None;
                done(timings);
                return Ok(PassTables::Family(family));
            }
            Err(_) if tokio::time::Instant::now() < until => {
                if opts.connect.is_some() && !held {
                    held = hold_here(link).await?;
                    if held && timings.first_setpoint_s.is_none() {
                        timings.first_setpoint_s = since(started);
                    }
                }
                let ready = own.iter().filter(|k| family.get(k).is_some()).count();
                let word = format!(
                    "ma-agent: holding position for the pass-through tables: {ready} of the {} the waypoints use ready, {:.0} s of --pass-wait {:.0} s",
                    own.len(),
                    t0.elapsed().as_secs_f64(),
                    pass_wait.as_secs_f64()
                );
                eprintln!("{word}");
                let _ = link.statustext(&word).await;
                next_word = tokio::time::Instant::now() + WORD_EVERY;
            }
            Err(_) => {
                timings.pass_wait_s = Some(t0.elapsed().as_secs_f64());
                eprintln!(
                    "ma-agent: the pass-through tables are still building {:.0} s after the take-off (--pass-wait): flying with the {} members ready, the hover table's look-ahead elsewhere, and each member from when it is ready",
                    opts.pass_wait.as_secs_f64(),
                    family.len()
                );
                return Ok(PassTables::Family(family));
            }
        }
    }
}

/// How long [`wait_pass_tables`] waits before it holds the vehicle where it is and says so.
const HOLD_AFTER: Duration = Duration::from_secs(1);
/// How often it says how far the tables are.
const WORD_EVERY: Duration = Duration::from_secs(5);

/// Holds the vehicle where it is: a GUIDED position target at its position, altitude and
/// heading (true once sent; false without a position estimate).
async fn hold_here(link: &Link) -> Result<bool> {
    let Some(e) = link.estimate() else {
        return Ok(false);
    };
    link.position_target(crate::guidance::PositionTarget {
        north_m: e.north_m,
        east_m: e.east_m,
        alt_m: e.alt_m,
        heading_rad: e.heading_rad,
    })
    .await?;
    Ok(true)
}

/// The open-loop plan to the first waypoint from where the vehicle is, for the record's
/// figure.
pub(super) fn first_plan(
    flight: &Flight,
    skip: usize,
    commander: &mut crate::frame::Commander,
) -> Option<automaton::plan::Plan> {
    let (p, leg) = (flight.policy.as_ref()?, flight.legs.get(skip)?);
    let e = commander.estimate_opt(super::estimate(&flight.link))?;
    let lib = &flight.lib;
    let q = crate::guidance::Guidance::nearest_trim(lib, e.u_m_s, e.v_m_s, e.r_rad_s);
    let goal = automaton::plan::Goal {
        north_m: leg.north_m,
        east_m: leg.east_m,
        radius_m: leg.radius_m,
    };
    let pose = automaton::Pose::new(e.north_m, e.east_m, e.heading_rad);
    let limit_s = crate::guidance::PLAN_LIMIT_S;
    Some(automaton::plan::plan(p, lib, pose, q, goal, limit_s))
}
