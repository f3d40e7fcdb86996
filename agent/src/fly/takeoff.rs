//! The take-off and the tables' end, in the order the vehicle's state allows: on the
//! ground the vehicle takes off while the hover table builds; in the air the agent takes
//! over once it is ready.

use super::mission_legs::SpeedLimits;
use super::speed::SpeedClasses;
use super::tables::{spawn_pass_tables, PassLater, TablesTask};
use super::{since, FlyOptions, SetupTimings};
use crate::guidance::Leg;
use crate::link::Link;
use crate::ready::{on_ground, prepare, COMMAND_TIMEOUT};
use anyhow::{Context, Result};
use automaton::{Library, Policy};
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};
use std::time::Instant;

/// The tables, then the DO_CHANGE_SPEED libraries' (`limits`) and the pass-through tables
/// (those on a thread of their own, while the vehicle arms and takes off; the flight waits
/// for them at most --pass-wait after that): the policy, each speed limit's library and
/// policy, and the pass-through tables still building.
pub(super) async fn finish_tables(
    tables: TablesTask,
    (lib, legs, limits): (&Library, &[Leg], SpeedLimits),
    opts: &FlyOptions,
    timings: &mut SetupTimings,
    started: Instant,
) -> Result<(Option<Policy>, SpeedClasses, Option<PassLater>)> {
    let super::tables::Tables {
        policy,
        members,
        classes,
    } = tables.await.context("building the tables")??;
    timings.tables_ready_s = since(started);
    // Built before the flight for the same legs (from the mission's home, which the
    // vehicle reports back to 1e-7 deg): taken as they are, not loaded again.
    let classes = match classes {
        Some((l, s, c)) if crate::legs::same_legs(&l, legs) && s == limits => c,
        _ => speed_classes(limits, legs, opts).await?,
    };
    let pass_later = match (&policy, opts.pass_tables) {
        (Some(p), true) => Some(spawn_pass_tables(
            lib.clone(),
            p.clone(),
            legs.to_vec(),
            (opts.pass_family, members),
        )),
        _ => None,
    };
    Ok((policy, classes, pass_later))
}

/// The take-off and the tables' end (`finish_tables`), in the order the vehicle's state
/// allows. On the ground, once a hover table build is under way (`building`, past its
/// first sweep: a table refused or loaded from the cache ends first, before any arming),
/// the vehicle arms and takes off while it finishes, and holds its hover in GUIDED until
/// the tables are ready (if they fail, it lands). In the air (e.g. under a pilot) the mode
/// stays as it is until they are ready, then the agent takes over in GUIDED. Returns the
/// tables and when the vehicle was airborne in GUIDED.
pub(super) async fn take_off_meanwhile<T>(
    link: &Link,
    (finish_tables, building): (
        impl std::future::Future<Output = Result<T>>,
        tokio::sync::oneshot::Receiver<()>,
    ),
    takeoff_alt: f64,
    ready_by: tokio::time::Instant,
    started: Instant,
) -> (Result<T>, Result<Option<f64>>) {
    let landed = on_ground(link).await;
    let mut finish_tables = std::pin::pin!(finish_tables);
    let tables_from = tokio::time::Instant::now();
    let head = if landed {
        tokio::select! {
            t = &mut finish_tables => Some(t),
            Ok(()) = building => None,
        }
    } else {
        Some(finish_tables.as_mut().await)
    };
    // Airborne in GUIDED by `deadline`: when, s from the start of `fly`.
    let take_off = |deadline| async move {
        prepare(link, takeoff_alt, landed, deadline)
            .await
            .map(|()| since(started))
    };
    match head {
        Some(Err(e)) => (Err(e), Ok(None)),
        // The time spent on tables after the vehicle was ready is added to the deadline.
        Some(Ok(t)) => (Ok(t), take_off(ready_by + tables_from.elapsed()).await),
        None => {
            let (t, a) = tokio::join!(finish_tables, take_off(ready_by));
            if let (Err(e), Ok(_)) = (&t, &a) {
                land_after(link, e).await;
            }
            (t, a)
        }
    }
}

/// The tables failed after the take-off: the vehicle lands where it is (NAV_LAND), and the
/// error is reported.
async fn land_after(link: &Link, e: &anyhow::Error) {
    eprintln!("ma-agent: {e:#}: landing");
    let r = link
        .command(MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], COMMAND_TIMEOUT)
        .await;
    if !matches!(r, Ok(MavResult::MAV_RESULT_ACCEPTED)) {
        eprintln!("ma-agent: warning: the vehicle did not accept NAV_LAND ({r:?}): land it from the ground station");
    }
}

/// A reduced library with its tables per DO_CHANGE_SPEED limit (cached by the table build
/// for a file mission).
async fn speed_classes(
    limits: SpeedLimits,
    legs: &[Leg],
    opts: &FlyOptions,
) -> Result<SpeedClasses> {
    if limits.distinct.is_empty() {
        return Ok(Vec::new());
    }
    let (o, legs) = (opts.clone(), legs.to_vec());
    tokio::task::spawn_blocking(move || super::tables::speed_classes(&o, &limits, &legs))
        .await
        .context("building the DO_CHANGE_SPEED tables")?
}
