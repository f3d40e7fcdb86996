//! Making the vehicle flyable before a flight: waiting for its position estimate and home,
//! the pre-arm checks and arming (with retries), the trad-heli take-off, and, in flight,
//! the check that state comes at the control rate. Every request is repeated as a ground
//! station does, so a lossy link or a vehicle still booting is not an error.

use crate::link::{Link, MODE_GUIDED};
use anyhow::{bail, Context, Result};
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};
use std::time::Duration;

/// How long a command is re-sent (once a second) while its COMMAND_ACK does not come:
/// at 30 % loss each way a round trip succeeds half the time, and ten tries fail one
/// time in a thousand.
pub const COMMAND_TIMEOUT: Duration = Duration::from_secs(10);
/// Wait until the vehicle is flyable: a position estimate (LOCAL_POSITION_NED and
/// ATTITUDE) and a home position, re-requesting the streams and HOME_POSITION every 2 s as
/// a ground station does (a lost frame or a vehicle still booting is not an error), with a
/// progress line every 5 s saying what is missing. Returns home (lat, lon deg, alt AMSL m).
pub async fn wait_ready(
    link: &Link,
    period: Duration,
    deadline: tokio::time::Instant,
    timeout: Duration,
) -> Result<(f64, f64, f64)> {
    use tokio::time::Instant;
    let started = Instant::now();
    let mut next_request = started;
    let mut next_report = started + Duration::from_secs(5);
    loop {
        let (home, streams) = link.read(|s| (s.home(), s.streams()));
        let (local, attitude) = (streams.local, streams.attitude);
        if let (Some(h), true, true) = (&home, local, attitude) {
            return Ok((h.lat_deg, h.lon_deg, h.alt_amsl_m));
        }
        let now = Instant::now();
        if now >= next_request {
            request_streams(
                link,
                streams,
                home.is_none(),
                next_request == started,
                period,
            )
            .await?;
            next_request = now + Duration::from_secs(2);
        }
        let mut missing = Vec::new();
        if !(local && attitude) {
            missing.push("position estimate (LOCAL_POSITION_NED, ATTITUDE)");
        }
        if home.is_none() {
            missing.push("home position");
        }
        if now >= deadline {
            bail!(
                "the vehicle was not ready within {:.0} s (--ready-timeout): no {}",
                timeout.as_secs_f64(),
                missing.join(", no ")
            );
        }
        if now >= next_report {
            eprintln!(
                "ma-agent: waiting for the vehicle ({:.0} s): {}",
                (now - started).as_secs_f64(),
                missing.join(", ")
            );
            next_report = now + Duration::from_secs(5);
        }
        // Until the next message (it may be what is missing) or the next request or report.
        let wake = next_request.min(next_report).min(deadline);
        link.next_message(wake - Instant::now()).await;
    }
}

/// Asks for the streams a flight needs (the position estimate at the control `period`),
/// and HOME_POSITION while `no_home`: the `first` round asks for every stream at its rate
/// (a vehicle may already send some, but slower than the control rate), later rounds for
/// what is still missing.
async fn request_streams(
    link: &Link,
    seen: crate::link::Streams,
    no_home: bool,
    first: bool,
    period: Duration,
) -> Result<()> {
    use ma_link::message_id as id;
    use MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
    let ms = Duration::from_millis;
    let wanted = [
        (!seen.local, id::LOCAL_POSITION_NED, period),
        (!seen.attitude, id::ATTITUDE, period),
        (!seen.global, id::GLOBAL_POSITION_INT, ms(200)),
        (!seen.landed, id::EXTENDED_SYS_STATE, ms(500)),
        (!seen.sys_status, id::SYS_STATUS, ms(1000)),
        // Where the vehicle's mission stands, also as a ground station sets it
        // (`fly::current`); asked for once.
        (false, id::MISSION_CURRENT, ms(1000)),
    ];
    for (missing, msg, every) in wanted {
        if missing || first {
            let p = [
                id::param(msg),
                every.as_micros() as f32,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ];
            link.command_nowait(MAV_CMD_SET_MESSAGE_INTERVAL, p).await?;
        }
    }
    if no_home {
        link.request_message(id::HOME_POSITION).await?;
    }
    Ok(())
}

/// Checks, during the first seconds of the flight, that state arrives at the control rate,
/// re-sending the stream requests (which a lossy link may have eaten, while the vehicle's
/// default streams kept the state coming, slower) once a second up to five times; then
/// says at what rate it flies if the vehicle stays slower. Does not hold the flight up.
pub struct StateRate {
    want_hz: f64,
    interval_us: f32,
    since: (std::time::Instant, u64),
    rounds: u32,
}

impl StateRate {
    const ROUNDS: u32 = 5;

    pub fn new(link: &Link, period: Duration) -> StateRate {
        StateRate {
            want_hz: 1.0 / period.as_secs_f64(),
            interval_us: period.as_micros() as f32,
            since: (std::time::Instant::now(), *link.ticks.borrow()),
            rounds: 0,
        }
    }

    pub async fn check(&mut self, link: &Link) -> Result<()> {
        let elapsed = self.since.0.elapsed().as_secs_f64();
        if self.rounds >= Self::ROUNDS || elapsed < 1.0 {
            return Ok(());
        }
        let n = *link.ticks.borrow();
        let hz = (n - self.since.1) as f64 / elapsed;
        self.since = (std::time::Instant::now(), n);
        self.rounds += 1;
        if hz >= 0.6 * self.want_hz {
            self.rounds = Self::ROUNDS;
            return Ok(());
        }
        if self.rounds == Self::ROUNDS {
            eprintln!(
                "ma-agent: the vehicle sends its state at {hz:.1} Hz (asked for {:.0} Hz): flying at that rate",
                self.want_hz
            );
            return Ok(());
        }
        use ma_link::message_id as id;
        for msg in [id::LOCAL_POSITION_NED, id::ATTITUDE] {
            let p = [id::param(msg), self.interval_us, 0.0, 0.0, 0.0, 0.0, 0.0];
            link.command_nowait(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, p)
                .await?;
        }
        Ok(())
    }
}

/// Arm, retrying while the vehicle refuses for a pre-arm check (SITL's "Gyros
/// inconsistent" clears after a few seconds), until `deadline`; waits first for the
/// pre-arm bit of SYS_STATUS where the vehicle reports it. Prints the vehicle's reason:
/// only one given since this call (the caller has just taken the motor interlock low, so
/// an earlier "PreArm: Motor Interlock Enabled" is stale), else the reply to an arming
/// attempt made here.
async fn arm_when_ready(link: &Link, deadline: tokio::time::Instant) -> Result<()> {
    let mark = link.read(|s| s.text_mark());
    let mut last_report = None::<String>;
    let mut try_anyway_at = tokio::time::Instant::now() + Duration::from_secs(5);
    let mut last_refusal = None::<String>;
    loop {
        let (prearm, why) = link.read(|s| {
            (
                s.prearm_ok(),
                s.last_text_since(mark, &["PreArm"])
                    .map(str::to_owned)
                    .or(last_refusal.clone())
                    .unwrap_or_else(|| {
                        "the pre-arm bit is not set yet (no reason given since)".into()
                    }),
            )
        });
        let now = tokio::time::Instant::now();
        // Wait for the pre-arm bit, but try arming at least every 5 s: the attempt is what
        // makes a vehicle say why it refuses.
        if prearm == Some(false) && now < try_anyway_at && now < deadline {
            if last_report.as_deref() != Some(why.as_str()) {
                eprintln!("ma-agent: waiting for the pre-arm checks: {why}");
                last_report = Some(why);
            }
            // Until the bit changes (or half a second, for the next report).
            link.wait_until(Duration::from_millis(500), |s| {
                (s.prearm_ok() != Some(false)).then_some(())
            })
            .await;
            continue;
        }
        try_anyway_at = now + Duration::from_secs(5);
        let attempt = link.read(|s| s.text_mark());
        let r = link
            .command(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                COMMAND_TIMEOUT,
            )
            .await?;
        if r == MavResult::MAV_RESULT_ACCEPTED {
            return Ok(());
        }
        // The reason comes as STATUSTEXT about when the ACK does: wait a moment for it.
        let why = link
            .wait_until(Duration::from_millis(200), |s| {
                s.last_text_since(attempt, &["PreArm", "Arm"])
                    .map(str::to_owned)
            })
            .await
            .unwrap_or_else(|| "no reason given".into());
        last_refusal = Some(why.clone());
        if tokio::time::Instant::now() >= deadline {
            bail!("arming refused ({r:?}) until --ready-timeout: {why}");
        }
        eprintln!("ma-agent: arming refused ({r:?}): {why}; retrying in 2 s");
        // Sooner if the pre-arm bit changes.
        let bit = link.read(|s| s.prearm_ok());
        link.wait_until(Duration::from_secs(2), |s| {
            (s.prearm_ok() != bit).then_some(())
        })
        .await;
    }
}

/// Whether the vehicle is on the ground: from EXTENDED_SYS_STATE or GLOBAL_POSITION_INT,
/// asked for by `wait_ready`; without either within 5 s, from the local altitude.
pub async fn on_ground(link: &Link) -> bool {
    match link
        .wait_until(Duration::from_secs(5), |s| s.on_ground())
        .await
    {
        Some(landed) => landed,
        None => {
            let alt = link.read(|s| s.local_alt_m()).unwrap_or(0.0);
            eprintln!("ma-agent: warning: the vehicle reports neither EXTENDED_SYS_STATE nor GLOBAL_POSITION_INT: taking it as {} from its local altitude ({alt:.1} m)", if alt < 0.5 { "on the ground" } else { "in the air" });
            alt < 0.5
        }
    }
}

/// The vehicle in GUIDED and, when it is on the ground (`landed`, see [`on_ground`]),
/// armed and climbing to `takeoff_alt` through the trad-heli sequence.
pub async fn prepare(
    link: &Link,
    takeoff_alt: f64,
    landed: bool,
    ready_by: tokio::time::Instant,
) -> Result<()> {
    let (armed, mode) = link.read(|s| (s.armed(), s.mode()));
    if mode != Some(MODE_GUIDED) {
        eprintln!("ma-agent: switching to GUIDED");
        let r = link
            .command(
                MavCmd::MAV_CMD_DO_SET_MODE,
                [1.0, MODE_GUIDED as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
                COMMAND_TIMEOUT,
            )
            .await?;
        if r != MavResult::MAV_RESULT_ACCEPTED {
            bail!("the vehicle refused GUIDED ({r:?})");
        }
    }
    if !landed {
        return Ok(());
    }
    take_off(link, takeoff_alt, armed, ready_by).await
}

/// The trad-heli sequence (mavlink.md 2.5): interlock low, arm, interlock high, wait for the
/// rotor run-up (take-off is refused until then), take off, climb to `takeoff_alt`.
async fn take_off(
    link: &Link,
    takeoff_alt: f64,
    armed: bool,
    ready_by: tokio::time::Instant,
) -> Result<()> {
    eprintln!("ma-agent: on the ground: arming and taking off to {takeoff_alt:.1} m");
    let aux = |pos: f32| [32.0, pos, 0.0, 0.0, 0.0, 0.0, 0.0];
    let deadline = tokio::time::Instant::now() + Duration::from_secs(90);
    let (mut armed, mut sequence) = (armed, true);
    // When the arming sequence last ran: a disarmed HEARTBEAT older than that is stale
    // (ArduPilot sends HEARTBEAT at 1 Hz; the take-off retries come every 0.5 s).
    let mut sequenced_at = std::time::Instant::now();
    loop {
        if sequence {
            // Interlock low, arm, interlock high; again if the vehicle disarmed on its own
            // meanwhile (ArduPilot's DISARM_DELAY, when a lossy link slows the sequence).
            let interlock = link
                .command(MavCmd::MAV_CMD_DO_AUX_FUNCTION, aux(0.0), COMMAND_TIMEOUT)
                .await?;
            if !armed {
                arm_when_ready(link, ready_by).await?;
            }
            if interlock == MavResult::MAV_RESULT_ACCEPTED {
                eprintln!("ma-agent: motor interlock on; waiting for the rotor run-up");
                link.command(MavCmd::MAV_CMD_DO_AUX_FUNCTION, aux(2.0), COMMAND_TIMEOUT)
                    .await?;
            }
            sequenced_at = std::time::Instant::now();
        }
        let r = link
            .command(
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, takeoff_alt as f32],
                COMMAND_TIMEOUT,
            )
            .await?;
        if r == MavResult::MAV_RESULT_ACCEPTED {
            break;
        }
        // The next try in half a second, unless the vehicle is seen leaving the ground.
        let leaving = link
            .wait_until(Duration::from_millis(500), |s| {
                s.leaving_ground().then_some(())
            })
            .await;
        if leaving.is_some() {
            // ArduCopter refuses a second NAV_TAKEOFF once off the ground ("Takeoff:
            // already flying"): the first was accepted and its ACK lost on the link.
            eprintln!("ma-agent: take-off under way (its acceptance was lost on the link)");
            break;
        }
        if tokio::time::Instant::now() > deadline {
            let why = link.read(|s| {
                s.last_text(&["Takeoff", "RSC", "Auto disarm", "Arm", "PreArm"])
                    .unwrap_or("no reason given")
                    .to_owned()
            });
            bail!("take-off refused for 90 s ({r:?}): {why}");
        }
        // Disarmed only on a HEARTBEAT that came after the sequence: re-running it on a
        // stale one would take the interlock low and restart the rotor run-up.
        armed = link.read(|s| s.armed() || !s.heartbeat_since(sequenced_at));
        sequence = !armed;
        if !armed {
            eprintln!("ma-agent: the vehicle disarmed before take-off: arming again");
        }
    }
    let climbed = link
        .wait_until(deadline - tokio::time::Instant::now(), |s| {
            let alt = s.local_alt_m().unwrap_or(0.0);
            (alt >= takeoff_alt - 0.5).then_some(())
        })
        .await;
    climbed.context("did not reach the take-off altitude")
}
