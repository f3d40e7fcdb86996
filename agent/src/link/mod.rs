//! The MAVLink edge: connect, heartbeat, streams, vehicle state, commands, setpoints.
//! Async (tokio) only here; the guidance core is fed plain estimates.

// Vehicles still answer with the deprecated float MISSION_ITEM, and ArduCopter needs the
// deprecated BODY_OFFSET_NED frame: a faithful client handles both.
#![allow(deprecated)]

use anyhow::{bail, Context, Result};
use mavlink::dialects::ardupilotmega::*;
use mavlink::MavHeader;

use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::watch;

use crate::telemetry::SetpointLimits;

mod setpoint;
mod signature;
mod state;
mod transport;
use transport::{send_on, Conn};

pub use setpoint::{position_yaw_mask, MAX_POSITION_TARGET_M};

pub use signature::{signing_hint, SigningArg};
pub use state::{absorb, Signals};
pub use state::{Streams, VehicleState, MAX_PARAMS, MAX_PENDING_ACKS, MODE_GUIDED};

/// pymavlink-style connection strings (`ma_link::address`) to the rust mavlink crate's.
pub fn to_crate_address(url: &str) -> Result<String> {
    Ok(ma_link::address::Address::for_client(url)?.to_crate())
}

/// A live link.
pub struct Link {
    conn: Arc<Conn>,
    /// Set when the flight is over: a closing link is then not reported or re-opened.
    closing: Arc<std::sync::atomic::AtomicBool>,
    me: MavHeader,
    /// The envelope every velocity set-point is bounded to before it is sent.
    limits: SetpointLimits,
    state: Arc<Mutex<VehicleState>>,
    /// Bumped on every LOCAL_POSITION_NED (the control step's clock).
    pub ticks: watch::Receiver<u64>,
    /// Bumped on every message received (see [`Link::wait_until`]).
    events: watch::Receiver<u64>,
}

impl Link {
    /// Connect, start the heartbeat and reader tasks, wait up to `heartbeat_timeout` for
    /// the vehicle's heartbeat.
    pub async fn connect(
        url: &str,
        system_id: u8,
        component_id: u8,
        heartbeat_timeout: Duration,
    ) -> Result<Link> {
        Self::connect_signed(url, system_id, component_id, heartbeat_timeout, None).await
    }

    /// [`Link::connect`] with MAVLink 2 signing when `signing` is given: every frame we
    /// send is signed, and a received frame is used only if its signature is valid and
    /// newer than the last of its stream (an unsigned vehicle is then not heard at all).
    pub async fn connect_signed(
        url: &str,
        system_id: u8,
        component_id: u8,
        heartbeat_timeout: Duration,
        signing: Option<&SigningArg>,
    ) -> Result<Link> {
        let addr = to_crate_address(url)?;
        let key = signing.map(SigningArg::key).transpose()?;
        let config = key.map(|k| mavlink::SigningConfig::new(k, 0, true, false));
        let state = Arc::new(Mutex::new(VehicleState::default()));
        let (signals, ticks, events) = Signals::new();
        let closing = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let conn = match addr.strip_prefix("tcpout:") {
            Some(hostport) => {
                let reader = (state.clone(), signals, closing.clone());
                transport::open_tcp(url, hostport, config, reader).await?
            }
            None => transport::open_crate(url, &addr, config, (state.clone(), signals)).await?,
        };
        let me = MavHeader {
            system_id: system_id as u32,
            component_id,
            sequence: 0,
        };
        let link = Link {
            conn,
            closing,
            me,
            limits: SetpointLimits::default(),
            state,
            ticks,
            events,
        };
        transport::spawn_heartbeat(link.conn.clone(), me);
        let heard = link
            .wait_until(heartbeat_timeout, |s| s.heartbeat().is_some().then_some(()))
            .await;
        if heard.is_none() {
            bail!(
                "no HEARTBEAT from a vehicle on {url} within {:.0} s",
                heartbeat_timeout.as_secs_f64()
            );
        }
        Ok(link)
    }

    /// Waits for the next message from the vehicle, or `timeout`.
    pub async fn next_message(&self, timeout: Duration) {
        let mut first = true;
        self.wait_until(timeout, |_| (!std::mem::take(&mut first)).then_some(()))
            .await;
    }

    /// Waits until `f` finds what it wants in the vehicle state, checking now and after
    /// every message the reader folds in (no polling), for at most `timeout`.
    pub async fn wait_until<T>(
        &self,
        timeout: Duration,
        mut f: impl FnMut(&VehicleState) -> Option<T>,
    ) -> Option<T> {
        self.wait_until_mut(timeout, |s| f(s)).await
    }

    /// [`Link::wait_until`] that may take messages out of the state (ACKs, mission items).
    async fn wait_until_mut<T>(
        &self,
        timeout: Duration,
        mut f: impl FnMut(&mut VehicleState) -> Option<T>,
    ) -> Option<T> {
        let deadline = tokio::time::Instant::now() + timeout;
        let mut events = self.events.clone();
        loop {
            events.borrow_and_update();
            if let Some(v) = f(&mut self.state.lock().expect("state lock")) {
                return Some(v);
            }
            match tokio::time::timeout_at(deadline, events.changed()).await {
                Ok(Ok(())) => {}
                // The reader is gone (the link closed): nothing more will come.
                Ok(Err(_)) => {
                    tokio::time::sleep_until(deadline).await;
                    return f(&mut self.state.lock().expect("state lock"));
                }
                Err(_) => return f(&mut self.state.lock().expect("state lock")),
            }
        }
    }

    /// The envelope set-points are bounded to (see [`Link::velocity_body`]).
    pub fn set_limits(&mut self, limits: SetpointLimits) {
        self.limits = limits;
    }

    /// The flight is over: stop reporting or re-opening the link.
    pub fn shutdown(&self) {
        self.closing
            .store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// The COMMAND_ACKs received since the last call (for a runner that matches its own,
    /// `fly::actions`), taken out of the state.
    pub fn take_acks(&self) -> Vec<COMMAND_ACK_DATA> {
        std::mem::take(&mut self.state.lock().expect("state lock").acks)
    }

    pub fn target(&self) -> u8 {
        self.read(|s| s.system)
    }

    /// A reading of the vehicle state, through its typed accessors.
    pub fn read<T>(&self, f: impl FnOnce(&VehicleState) -> T) -> T {
        f(&self.state.lock().expect("state lock"))
    }

    /// The vehicle's estimate (see [`VehicleState::estimate`]).
    pub fn estimate(&self) -> Option<crate::guidance::Estimate> {
        self.read(VehicleState::estimate)
    }

    pub fn mode(&self) -> Option<u32> {
        self.read(VehicleState::mode)
    }

    pub fn armed(&self) -> bool {
        self.read(VehicleState::armed)
    }

    pub fn heartbeat_age(&self) -> Duration {
        self.read(VehicleState::heartbeat_age)
    }

    pub async fn send(&self, msg: &MavMessage) -> Result<()> {
        send_on(&self.conn, self.me, msg).await
    }

    /// COMMAND_LONG, waiting up to `timeout` for its ACK (`ma_link::command_client`:
    /// resent once a second with counted confirmations; an IN_PROGRESS answer waits for
    /// the final one; ACKs addressed to other ground stations are not ours).
    pub async fn command(
        &self,
        command: MavCmd,
        p: [f32; 7],
        timeout: Duration,
    ) -> Result<MavResult> {
        let mut cmd = ma_link::command_client::Command::new(
            (self.target(), 1),
            (self.me.system_id as u8, self.me.component_id),
            command,
            p,
        );
        // An ACK that came before this command was sent answers an earlier one.
        self.state.lock().expect("state lock").acks.clear();
        let deadline = tokio::time::Instant::now() + timeout;
        while tokio::time::Instant::now() < deadline {
            let (msg, wait) = cmd.request();
            if let Some(m) = msg {
                self.send(&m).await?;
            }
            let wait = (deadline - tokio::time::Instant::now()).min(wait);
            let got = self
                .wait_until_mut(wait, |s| {
                    let mut done = false;
                    for a in s.acks.drain(..) {
                        done |= cmd.accept(&a);
                    }
                    done.then_some(())
                })
                .await;
            if got.is_some() {
                return Ok(cmd.result().expect("accepted"));
            }
        }
        bail!("no COMMAND_ACK for {command:?} within {timeout:?}")
    }

    /// MAV_CMD_REQUEST_MESSAGE for message `id`, without waiting (asked again until it comes).
    pub async fn request_message(&self, id: u32) -> Result<()> {
        let p1 = ma_link::message_id::param(id);
        self.command_nowait(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .await
    }

    /// COMMAND_LONG without waiting for the ACK: for requests that are repeated until
    /// their effect shows (a stream starts, a HOME_POSITION arrives), as ground stations do.
    pub async fn command_nowait(&self, command: MavCmd, p: [f32; 7]) -> Result<()> {
        // `command_client`'s builder, as `Link::command` uses: its first request.
        let mut cmd = ma_link::command_client::Command::new(
            (self.target(), 1),
            (self.me.system_id as u8, self.me.component_id),
            command,
            p,
        );
        match cmd.request().0 {
            Some(m) => self.send(&m).await,
            None => Ok(()),
        }
    }

    /// Download the mission (`ma_link::mission_client`: the spec's timeouts, 1.5 s for
    /// the count and 250 ms per item, and `TRIES` requests each, more than the spec's 5
    /// retries so that a link losing a third of its frames still transfers). Items come back
    /// in MISSION_ITEM_INT or MISSION_ITEM form; positions in degrees. Item 0 (ArduPilot's
    /// home) is included.
    pub async fn download_mission(&self) -> Result<Vec<missions::RawItem>> {
        let mut dl = ma_link::mission_client::Download::new(self.target(), 1);
        self.state.lock().expect("state lock").mission.clear();
        while !dl.done() {
            let (request, wait) = dl.request()?;
            self.send(&request).await?;
            self.wait_until_mut(wait, |s| {
                let mut moved = false;
                for m in s.mission.drain(..) {
                    moved |= dl.accept(&m);
                }
                moved.then_some(())
            })
            .await;
        }
        self.send(&dl.ack()).await?;
        dl.into_items().context("the mission download ended early")
    }

    /// A named value for the ground station (shown by MAVProxy and QGC), e.g. time-to-go.
    pub async fn named_value(&self, name: &str, value: f64, time_boot_ms: u32) -> Result<()> {
        self.send(&MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms,
            value: value as f32,
            name: name.into(),
        }))
        .await
    }

    /// MISSION_ITEM_REACHED for the vehicle's mission item `seq`, as AUTO sends it when a
    /// waypoint is reached (ground stations mark the item; the autopilot forwards it to
    /// its other links: our component is on the vehicle's system).
    pub async fn mission_item_reached(&self, seq: u16) -> Result<()> {
        self.send(&MavMessage::MISSION_ITEM_REACHED(
            MISSION_ITEM_REACHED_DATA { seq },
        ))
        .await
    }

    pub async fn statustext(&self, text: &str) -> Result<()> {
        self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_INFO,
            text: text.into(),
            id: 0,
            chunk_seq: 0,
        }))
        .await
    }
}
