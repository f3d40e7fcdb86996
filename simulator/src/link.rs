//! The I/O edge: MAVLink over TCP and UDP like ArduPilot SITL, a simulated clock with
//! `--speedup`, and a telemetry log. The only async code in the crate.
//!
//! - `tcp` addresses are listened on; any number of clients may connect (a ground station
//!   and an agent at once), each a link with its own stream rates.
//! - `udp` addresses are peers we stream to from an ephemeral port, like SITL's `--out`;
//!   whatever arrives on that port is accepted as coming from that link.
//! - Simulated time runs `speedup` times faster than the wall clock; every timestamp in the
//!   messages and every protocol timer uses simulated time.
//! - Framing and parsing are the `mavlink` crate's. Frames that fail CRC or name unknown
//!   messages are skipped; a client that closes its socket is dropped.
//! - MAVLink 2 signing as ArduPilot does it (`GCS_Signing.cpp`): one key for every link,
//!   from `--signing-key`/`--passphrase`, the `--state` directory, or set by a SETUP_SIGNING
//!   message while disarmed ([`Vehicle::setup_signing`]: refused while armed, all zero
//!   disables it; kept in the `--state` directory as ArduPilot keeps it in storage); while
//!   it is set every frame we send is signed, and a received frame is
//!   dropped unless its signature is valid with a timestamp newer than the last one of its
//!   stream (no replays), except RADIO_STATUS and RADIO, which ArduPilot accepts unsigned.
//!   ArduPilot also accepts unsigned frames on its channel 0 (USB; SITL's first TCP port);
//!   here no link is exempt.

use crate::vehicle::telemetry::LinkStreams;
use crate::vehicle::{LinkId, Outgoing, Peer, SigningChange, Vehicle};
use anyhow::Context;
use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkVersion, Message, SigningConfig, SigningData};
use std::collections::HashMap;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, UdpSocket};
use tokio::sync::mpsc;

/// Transport and clock settings.
#[derive(Clone, Debug)]
pub struct LinkConfig {
    pub tcp: Vec<SocketAddr>,
    pub udp: Vec<SocketAddr>,
    pub speedup: f64,
    pub tlog: Option<PathBuf>,
    /// Stop after this much simulated time (None: run until interrupted).
    pub duration_s: Option<f64>,
    /// MAVLink 2 signing key from the start (None: the `state_dir`'s, else unsigned until
    /// a SETUP_SIGNING).
    pub signing_key: Option<[u8; 32]>,
    /// Where the vehicle keeps what ArduPilot keeps in storage across a reboot: the
    /// signing key a SETUP_SIGNING set ([`SIGNING_KEY_FILE`]).
    pub state_dir: Option<PathBuf>,
}

/// The signing key's file in the `--state` directory: 64 hex digits (all zero: off), the
/// format `--signing-key` reads.
pub const SIGNING_KEY_FILE: &str = "signing.key";

/// The key kept in `dir`, if any (None when the file does not exist).
pub fn stored_signing_key(dir: &std::path::Path) -> anyhow::Result<Option<[u8; 32]>> {
    let path = dir.join(SIGNING_KEY_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let key = ma_link::signing::key_from_file(&path)?;
    Ok(Some(key).filter(|k| k.iter().any(|&b| b != 0)))
}

/// Keep `key` (None: off) in `dir`, through a temporary file and a rename so that a
/// crash never leaves half a key.
fn store_signing_key(dir: &std::path::Path, key: Option<[u8; 32]>) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let hex: String = key
        .unwrap_or([0; 32])
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let tmp = dir.join(format!("{SIGNING_KEY_FILE}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, format!("{hex}\n"))
        .with_context(|| format!("writing {}", tmp.display()))?;
    let path = dir.join(SIGNING_KEY_FILE);
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The signing state every link shares (ArduPilot keeps one key and one table of stream
/// timestamps for all its channels); None while signing is off.
#[derive(Clone, Default)]
pub struct Signing(std::sync::Arc<std::sync::RwLock<Option<std::sync::Arc<SigningData>>>>);

/// Messages ArduPilot accepts unsigned on a signed link (`accept_unsigned_callback`).
const ACCEPT_UNSIGNED: [u32; 2] = [109, 166]; // RADIO_STATUS, RADIO

impl Signing {
    /// Signing with `key` (an all-zero key from the command line or the state directory
    /// turns it off). Outgoing timestamps come from the wall clock (10 us units since
    /// 2015, mavlink.io), so SETUP_SIGNING's initial timestamp is not needed to start them.
    pub fn set(&self, key: Option<[u8; 32]>) {
        self.install(key.filter(|k| k.iter().any(|&b| b != 0)));
    }

    /// Signing with exactly `key` (None: off).
    fn install(&self, key: Option<[u8; 32]>) {
        let data = key.map(|k| {
            std::sync::Arc::new(SigningData::from_config(SigningConfig::new(
                k, 0, true, false,
            )))
        });
        *self.0.write().expect("signing lock") = data;
    }

    fn current(&self) -> Option<std::sync::Arc<SigningData>> {
        self.0.read().expect("signing lock").clone()
    }

    /// Whether a received frame may be used: any while signing is off; else a valid
    /// signature (newer than its stream's last) or one of [`ACCEPT_UNSIGNED`].
    fn admit(&self, raw: &MAVLinkMessageRaw) -> bool {
        let Some(sd) = self.current() else {
            return true;
        };
        match raw {
            MAVLinkMessageRaw::V2(m)
                if m.incompatibility_flags() & mavlink::consts::v2::IFLAG_SIGNED != 0 =>
            {
                sd.verify_signature(m)
            }
            other => ACCEPT_UNSIGNED.contains(&other.message_id()),
        }
    }

    /// One frame to send, signed while signing is on.
    fn frame(&self, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
        let mut buf = Vec::with_capacity(80);
        let sd = self.current();
        // Writing to a Vec cannot fail for I/O reasons; a message that cannot be serialized
        // would be a bug in the dialect, and is dropped.
        let _ = mavlink::write_versioned_msg_signed(
            &mut buf,
            MavlinkVersion::V2,
            header,
            msg,
            sd.as_deref(),
        );
        buf
    }
}

/// A frame that passed [`Signing::admit`], parsed; None for one that did not or that
/// names a message we do not know.
fn decode(signing: &Signing, raw: &MAVLinkMessageRaw) -> Option<(MavHeader, MavMessage)> {
    if !signing.admit(raw) {
        tracing::debug!(target: "link", "dropped an unsigned or badly signed frame (id {})", raw.message_id());
        return None;
    }
    let msg = MavMessage::parse(raw.version(), raw.message_id(), raw.payload()).ok()?;
    let h = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    Some((h, msg))
}

enum Event {
    Opened(LinkId, mpsc::UnboundedSender<Vec<u8>>, String),
    Message(LinkId, MavHeader, Box<MavMessage>),
    Closed(LinkId),
}

struct Link {
    tx: mpsc::UnboundedSender<Vec<u8>>,
    seq: u8,
    name: String,
}

/// Telemetry log in the standard .tlog layout: each frame preceded by its time as a
/// big-endian u64 of microseconds since the Unix epoch (what MAVProxy writes and pymavlink
/// reads back).
struct Tlog {
    out: std::io::BufWriter<std::fs::File>,
    seq: u8,
}

impl Tlog {
    fn write(&mut self, t_us: u64, header: MavHeader, msg: &MavMessage) -> std::io::Result<()> {
        let mut buf = Vec::with_capacity(64);
        let _ = mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, header, msg);
        self.out.write_all(&t_us.to_be_bytes())?;
        self.out.write_all(&buf)
    }
}

async fn tcp_client(
    id: LinkId,
    stream: tokio::net::TcpStream,
    events: mpsc::UnboundedSender<Event>,
    signing: Signing,
) {
    let peer = stream
        .peer_addr()
        .map(|a| a.to_string())
        .unwrap_or_default();
    let _ = stream.set_nodelay(true);
    let (read, mut write) = stream.into_split();
    let (tx, mut rx) = mpsc::unbounded_channel::<Vec<u8>>();
    if events
        .send(Event::Opened(id, tx, format!("tcp {peer}")))
        .is_err()
    {
        return;
    }
    let writer = tokio::spawn(async move {
        while let Some(bytes) = rx.recv().await {
            if write.write_all(&bytes).await.is_err() {
                break;
            }
        }
    });
    let mut reader = mavlink::AsyncMavlinkReader::new(read);
    loop {
        match reader.read_any_raw_message::<MavMessage>().await {
            Ok(raw) => {
                let Some((h, m)) = decode(&signing, &raw) else {
                    continue;
                };
                if events.send(Event::Message(id, h, Box::new(m))).is_err() {
                    break;
                }
            }
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(mavlink::error::MessageReadError::Parse(e)) => {
                tracing::debug!(target: "link", "link {id}: skipped a frame: {e}");
            }
        }
    }
    writer.abort();
    let _ = events.send(Event::Closed(id));
}

async fn udp_peer(
    id: LinkId,
    peer: SocketAddr,
    events: mpsc::UnboundedSender<Event>,
    signing: Signing,
) -> anyhow::Result<()> {
    let bind: SocketAddr = if peer.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    }
    .parse()?;
    let sock = std::sync::Arc::new(
        UdpSocket::bind(bind)
            .await
            .context("binding the UDP socket")?,
    );
    let (tx, mut rx) = mpsc::unbounded_channel::<Vec<u8>>();
    events
        .send(Event::Opened(id, tx, format!("udp {peer}")))
        .map_err(|_| anyhow::anyhow!("simulator stopped"))?;
    let s = sock.clone();
    tokio::spawn(async move {
        while let Some(bytes) = rx.recv().await {
            // A peer that is not listening yet makes sends fail (ICMP); keep streaming.
            let _ = s.send_to(&bytes, peer).await;
        }
    });
    let mut buf = vec![0u8; 65_536];
    loop {
        let Ok((n, _from)) = sock.recv_from(&mut buf).await else {
            continue; // ICMP port unreachable surfaces here on some systems
        };
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        loop {
            match r.read_any_raw_message::<MavMessage>() {
                Ok(raw) => {
                    let Some((h, m)) = decode(&signing, &raw) else {
                        continue;
                    };
                    if events.send(Event::Message(id, h, Box::new(m))).is_err() {
                        return Ok(());
                    }
                }
                Err(mavlink::error::MessageReadError::Io(_)) => break,
                Err(mavlink::error::MessageReadError::Parse(_)) => continue,
            }
        }
    }
}

/// Run the vehicle on its links until `duration_s` of simulated time or ctrl-c.
pub async fn serve(mut vehicle: Vehicle, cfg: LinkConfig) -> anyhow::Result<()> {
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel::<Event>();
    let signing = Signing::default();
    let stored = match &cfg.state_dir {
        Some(dir) => stored_signing_key(dir)?,
        None => None,
    };
    signing.set(cfg.signing_key.or(stored));
    let mut next_id: LinkId = 1;
    for addr in &cfg.tcp {
        let listener = TcpListener::bind(addr)
            .await
            .with_context(|| format!("listening on tcp:{addr}"))?;
        let local = listener.local_addr()?;
        // Tests and scripts wait for this line (and read the port when they asked for 0).
        println!("xcell-sim: listening on tcp:{local}");
        let tx = ev_tx.clone();
        let base = next_id;
        next_id += 1_000_000;
        let sg = signing.clone();
        tokio::spawn(async move {
            let mut n = 0;
            loop {
                match listener.accept().await {
                    Ok((stream, _)) => {
                        n += 1;
                        tokio::spawn(tcp_client(base + n, stream, tx.clone(), sg.clone()));
                    }
                    Err(e) => tracing::warn!(target: "link", "accept failed: {e}"),
                }
            }
        });
    }
    for &peer in &cfg.udp {
        let id = next_id;
        next_id += 1;
        println!("xcell-sim: streaming to udp:{peer}");
        let tx = ev_tx.clone();
        let sg = signing.clone();
        tokio::spawn(async move {
            if let Err(e) = udp_peer(id, peer, tx, sg).await {
                tracing::error!(target: "link", "udp {peer}: {e:#}");
            }
        });
    }
    let _ = std::io::stdout().flush();

    let boot_unix_us = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0);
    vehicle.set_boot_unix_us(boot_unix_us);
    let mut tlog = match &cfg.tlog {
        Some(p) => Some(Tlog {
            out: std::io::BufWriter::new(
                std::fs::File::create(p)
                    .with_context(|| format!("creating the telemetry log {}", p.display()))?,
            ),
            seq: 0,
        }),
        None => None,
    };
    // Our header; its system id follows MAV_SYSID, which a PARAM_SET changes at once.
    let me = |v: &Vehicle| MavHeader {
        system_id: v.cfg.system_id as u32,
        component_id: 1,
        sequence: 0,
    };
    let mut links: HashMap<LinkId, Link> = HashMap::new();
    let mut streams = LinkStreams::default();
    streams.lenient = vehicle.cfg.lenient;
    let start = Instant::now();
    let speedup = cfg.speedup.max(1e-3);
    let sim_t0 = vehicle.time_s();
    let ctrl_c = tokio::signal::ctrl_c();
    tokio::pin!(ctrl_c);
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("installing the SIGTERM handler")?;
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);

    loop {
        tokio::select! {
            _ = &mut ctrl_c => break,
            _ = term.recv() => break,
            _ = tick.tick() => {}
        }
        // 1. Everything that arrived.
        while let Ok(ev) = ev_rx.try_recv() {
            match ev {
                Event::Opened(id, tx, name) => {
                    tracing::info!(target: "link", "link {id} opened ({name})");
                    links.insert(id, Link { tx, seq: 0, name });
                    streams.open(id);
                }
                Event::Closed(id) => {
                    if let Some(l) = links.remove(&id) {
                        tracing::info!(target: "link", "link {id} closed ({})", l.name);
                    }
                    streams.close(id);
                    vehicle.link_closed(id);
                }
                Event::Message(id, h, m) => {
                    if let Some(t) = tlog.as_mut() {
                        let _ = t.write(vehicle.unix_us(), h, &m);
                    }
                    let peer = Peer {
                        link: id,
                        system: h.system_id as u8,
                        component: h.component_id,
                    };
                    if !vehicle.accepts(peer, &m) {
                        continue;
                    }
                    if let MavMessage::SETUP_SIGNING(s) = m.as_ref() {
                        if let Some(change) = vehicle.setup_signing(peer, s) {
                            let key = match change {
                                SigningChange::Key(k) => Some(k),
                                SigningChange::Off => None,
                            };
                            signing.install(key);
                            tracing::info!(target: "link", "signing {} by SETUP_SIGNING from link {id}", if key.is_some() { "on" } else { "off" });
                            if let Some(dir) = &cfg.state_dir {
                                if let Err(e) = store_signing_key(dir, key) {
                                    // ArduPilot: "ERROR: Failed to save signing key".
                                    tracing::error!(target: "link", "{e:#}");
                                }
                            }
                        }
                        continue;
                    }
                    let handled = match streams.get_mut(id) {
                        Some(s) => vehicle.handle_stream_request(s, peer, &m),
                        None => false,
                    };
                    if !handled {
                        vehicle.handle(peer, &m);
                    }
                }
            }
        }
        // 2. Simulated time up to where the wall clock says it should be (bounded, so a
        //    speed-up the machine cannot reach slows down instead of stalling the I/O).
        let target = sim_t0 + start.elapsed().as_secs_f64() * speedup;
        let mut out: Vec<Outgoing> = vehicle.drain();
        let mut steps = 0;
        while vehicle.time_s() < target && steps < 2000 {
            vehicle.step();
            out.extend(vehicle.drain());
            out.extend(vehicle.telemetry(&mut streams));
            steps += 1;
        }
        // 3. Route.
        for o in out {
            let t_us = vehicle.unix_us();
            let me = me(&vehicle);
            if let Some(t) = tlog.as_mut() {
                let h = MavHeader {
                    sequence: t.seq,
                    ..me
                };
                t.seq = t.seq.wrapping_add(1);
                let _ = t.write(t_us, h, &o.msg);
            }
            let targets: Vec<LinkId> = match o.link {
                Some(id) => vec![id],
                None => links.keys().copied().collect(),
            };
            for id in targets {
                if let Some(l) = links.get_mut(&id) {
                    let h = MavHeader {
                        sequence: l.seq,
                        ..me
                    };
                    l.seq = l.seq.wrapping_add(1);
                    let _ = l.tx.send(signing.frame(h, &o.msg));
                }
            }
        }
        if let Some(d) = cfg.duration_s {
            if vehicle.time_s() - sim_t0 >= d {
                break;
            }
        }
    }
    if let Some(mut t) = tlog {
        t.out.flush().context("writing the telemetry log")?;
    }
    Ok(())
}
