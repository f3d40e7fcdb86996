//! `ma-agent fly`: a mission, the vehicle (bundled simulator or a real one), the table,
//! and the control loop between them. The rooms: `mission_legs` (the mission as legs),
//! `tables` (the library for the vehicle and its tables), `setup` (vehicle, tables,
//! mission, take-off: a [`setup::Flight`]), `control` (the loop around the supervisor),
//! `actions` (the DO commands), `speed` (DO_CHANGE_SPEED), `current` (a ground station's
//! MISSION_SET_CURRENT), `summary` (options and results), `sim` (the bundled simulator).

use crate::record::Record;
use anyhow::{bail, Result};
use std::time::Instant;

pub mod actions;
mod align;
mod control;
mod current;
mod mission_legs;
mod setup;
mod sim;
mod speed;
mod summary;
mod tables;
mod takeoff;
mod vehicle_mission;
use mission_legs::{file_home, legs_of};
use sim::load_sidecar;
pub use sim::SimSidecar;
pub(crate) use sim::{open_vehicle, BundledSim};
pub use summary::{estimate, FlightSummary, FlyOptions, FlyPolicy, SetupTimings, WaypointSummary};
pub use tables::fill_cache;

pub use crate::supervisor::{GIVE_UP_LINK, HEARTBEAT_LOST, STALE_STATE};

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
        for line in legs_of(m, file_home(m), &opts)?.left_out {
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
    let record = match &opts.record {
        Some(dir) => Some(Record::create(dir)?),
        None => None,
    };
    let started = Instant::now();
    let mut timings = SetupTimings::default();
    let flight = tokio::select! {
        r = setup::set_up(&opts, file_mission, side, &mut timings, started) => r?,
        _ = stop.wait_for(|&s| s) => {
            eprintln!("ma-agent: interrupted during set-up");
            return Ok(FlightSummary::interrupted(&opts, timings));
        }
    };
    control::run(flight, &opts, &mut stop, record, timings, started).await
}

/// Wall-clock seconds since `started` (the start of `fly`), for [`SetupTimings`].
fn since(started: Instant) -> Option<f64> {
    Some(started.elapsed().as_secs_f64())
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
