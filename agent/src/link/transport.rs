//! The transports under a link: our own TCP (tokio stream with TCP_NODELAY, the `mavlink`
//! crate's framing, re-opened when it drops) and the crate's for UDP and serial; each with
//! a reader task that folds every frame into the vehicle state, and our 1 Hz HEARTBEAT.

use super::signature::{note_signature, parse_raw};
use super::state::{absorb, Signals, VehicleState};
use anyhow::{bail, Context, Result};
use mavlink::dialects::ardupilotmega::*;
use mavlink::{AsyncMavConnection, MavHeader};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The transport under a link. TCP is ours (tokio stream with TCP_NODELAY, the `mavlink`
/// crate's framing) because the crate's TCP connection leaves Nagle's algorithm on, which
/// held small set-point frames back by up to 40 ms; UDP and serial use the crate's.
pub(super) enum Conn {
    Tcp {
        /// None while the link is down and being re-established.
        writer: tokio::sync::Mutex<Option<tokio::net::tcp::OwnedWriteHalf>>,
        seq: std::sync::atomic::AtomicU8,
        /// MAVLink 2 signing: outgoing frames signed, incoming ones verified.
        signing: Option<Arc<mavlink::SigningData>>,
    },
    Crate(Arc<mavlink::AsyncConnection<MavMessage>>),
}

/// What a reader task folds frames into: the state, its signals, and (TCP) the flag that
/// says the link is closing on purpose.
type Reader = (Arc<Mutex<VehicleState>>, Signals, Arc<AtomicBool>);

/// Our TCP transport to `hostport` (`url` for errors), connected within 5 s, with its
/// reader task (re-opening the link every 0.5 s when it drops, unless it is closing).
pub(super) async fn open_tcp(
    url: &str,
    hostport: &str,
    config: Option<mavlink::SigningConfig>,
    (state, signals, closing): Reader,
) -> Result<Arc<Conn>> {
    let mut stream = None;
    for attempt in 0..50 {
        match tokio::net::TcpStream::connect(hostport).await {
            Ok(s) => {
                stream = Some(s);
                break;
            }
            Err(e) if attempt < 49 => {
                tracing::debug!("connect {url}: {e}; retrying");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            Err(e) => return Err(e).with_context(|| format!("connecting to {url}")),
        }
    }
    let stream = stream.context("connection")?;
    stream.set_nodelay(true).context("TCP_NODELAY")?;
    let (read, write) = stream.into_split();
    let signing = config
        .clone()
        .map(|c| Arc::new(mavlink::SigningData::from_config(c)));
    let conn = Arc::new(Conn::Tcp {
        writer: tokio::sync::Mutex::new(Some(write)),
        seq: std::sync::atomic::AtomicU8::new(0),
        signing: signing.clone(),
    });
    let (state2, signals2, conn2, hostport) = (state, signals, conn.clone(), hostport.to_owned());
    let closing2 = closing;
    tokio::spawn(async move {
        let mut next = Some(read);
        loop {
            let read = match next.take() {
                Some(r) => r,
                None => reconnect(&conn2, &hostport).await,
            };
            let mut r = mavlink::AsyncMavlinkReader::new(read);
            loop {
                match r
                    .read_any_raw_message_signed::<MavMessage>(signing.as_deref())
                    .await
                {
                    Ok(raw) => {
                        note_signature(&raw, signing.is_some());
                        if let Some((h, m)) = parse_raw(&raw) {
                            absorb(&state2, &signals2, h, m);
                        }
                    }
                    Err(mavlink::error::MessageReadError::Io(e)) => {
                        if closing2.load(std::sync::atomic::Ordering::Relaxed) {
                            return;
                        }
                        tracing::warn!("link to {hostport} dropped ({e}); reconnecting");
                        eprintln!("ma-agent: TCP link dropped ({e}); reconnecting");
                        if let Conn::Tcp { writer, .. } = &*conn2 {
                            *writer.lock().await = None;
                        }
                        break;
                    }
                    Err(_) => {} // a frame of another dialect or a bad CRC: skipped
                }
            }
        }
    });
    Ok(conn)
}

/// The `mavlink` crate's transport (UDP, serial) at `addr`, with its reader task.
pub(super) async fn open_crate(
    url: &str,
    addr: &str,
    config: Option<mavlink::SigningConfig>,
    (state, signals): (Arc<Mutex<VehicleState>>, Signals),
) -> Result<Arc<Conn>> {
    let have_key = config.is_some();
    let mut c = mavlink::connect_async::<MavMessage>(addr)
        .await
        .with_context(|| format!("connecting to {url}"))?;
    if config.is_some() {
        c.setup_signing(config);
    }
    let c = Arc::new(c);
    let (state2, signals2, c2) = (state, signals, c.clone());
    tokio::spawn(async move {
        loop {
            match c2.recv_raw().await {
                Ok(raw) => {
                    note_signature(&raw, have_key);
                    if let Some((h, m)) = parse_raw(&raw) {
                        absorb(&state2, &signals2, h, m);
                    }
                }
                Err(mavlink::error::MessageReadError::Io(e)) => {
                    if e.kind() == std::io::ErrorKind::UnexpectedEof {
                        tracing::info!("link closed by the vehicle");
                        break;
                    }
                    tracing::warn!("link: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
                Err(_) => {}
            }
        }
    });
    Ok(Arc::new(Conn::Crate(c)))
}

/// Our HEARTBEAT (an onboard controller), once a second until the link is gone.
pub(super) fn spawn_heartbeat(conn: Arc<Conn>, me: MavHeader) {
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        loop {
            tick.tick().await;
            if send_on(&conn, me, &hb).await.is_err() {
                break;
            }
        }
    });
}

pub(super) async fn send_on(conn: &Conn, me: MavHeader, msg: &MavMessage) -> Result<()> {
    match conn {
        Conn::Tcp {
            writer,
            seq,
            signing,
        } => {
            let h = MavHeader {
                sequence: seq.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
                ..me
            };
            let mut buf = Vec::with_capacity(80);
            mavlink::write_versioned_msg_signed(
                &mut buf,
                mavlink::MavlinkVersion::V2,
                h,
                msg,
                signing.as_deref(),
            )
            .context("framing")?;
            use tokio::io::AsyncWriteExt;
            let mut w = writer.lock().await;
            let Some(w) = w.as_mut() else {
                bail!("the TCP link is down (reconnecting)");
            };
            w.write_all(&buf).await.context("sending")?;
        }
        Conn::Crate(c) => {
            c.send(&me, msg).await.context("sending")?;
        }
    }
    Ok(())
}

/// Re-open a dropped TCP link (every 0.5 s until it works) and install the new writer.
async fn reconnect(conn: &Conn, hostport: &str) -> tokio::net::tcp::OwnedReadHalf {
    loop {
        tokio::time::sleep(Duration::from_millis(500)).await;
        if let Ok(s) = tokio::net::TcpStream::connect(hostport).await {
            let _ = s.set_nodelay(true);
            let (r, w) = s.into_split();
            if let Conn::Tcp { writer, .. } = conn {
                *writer.lock().await = Some(w);
            }
            eprintln!("ma-agent: TCP link to {hostport} re-established");
            return r;
        }
    }
}
