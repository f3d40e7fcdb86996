//! What the reader learns from a frame's signature: a signed frame on a link without a
//! key means the vehicle ignores everything we send (ArduPilot with signing on); and where
//! our own key comes from (`SigningArg`).

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::MavHeader;
use std::path::PathBuf;

/// Set once a signed frame arrives on a link that has no key: the vehicle then drops
/// every unsigned frame we send (ArduPilot with signing on), so nothing we ask is done.
/// A process-wide fact, read by the error report ([`signing_hint`]).
static SIGNED_WITHOUT_KEY: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// What to add to an error when the vehicle's frames were signed and we have no key.
pub fn signing_hint() -> Option<&'static str> {
    SIGNED_WITHOUT_KEY
        .load(std::sync::atomic::Ordering::Relaxed)
        .then_some(
            "frames from the vehicle are signed and we have no key: it ignores what we send \
             (give the link's key with --signing-key FILE or --passphrase P)",
        )
}

/// Note a received frame's signature: a signed one on a link without a key is reported
/// once, when it is first seen (signing went on, or was on before we connected).
pub(super) fn note_signature(raw: &mavlink::MAVLinkMessageRaw, have_key: bool) {
    let signed = matches!(raw, mavlink::MAVLinkMessageRaw::V2(m)
        if m.incompatibility_flags() & mavlink::consts::v2::IFLAG_SIGNED != 0);
    if signed && !have_key && !SIGNED_WITHOUT_KEY.swap(true, std::sync::atomic::Ordering::Relaxed) {
        tracing::warn!("the vehicle signs its frames and we have no key");
        eprintln!("ma-agent: {}", signing_hint().unwrap_or_default());
    }
}

/// A raw frame parsed: its header and message (None for a message we do not know).
pub(super) fn parse_raw(raw: &mavlink::MAVLinkMessageRaw) -> Option<(MavHeader, MavMessage)> {
    let msg =
        <MavMessage as mavlink::Message>::parse(raw.version(), raw.message_id(), raw.payload())
            .ok()?;
    let h = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    Some((h, msg))
}

/// Where the MAVLink 2 signing key comes from (`--signing-key FILE`, `--passphrase P`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SigningArg {
    KeyFile(PathBuf),
    Passphrase(String),
}

impl SigningArg {
    /// From the two command-line options (clap makes them exclusive).
    pub fn from_options(file: Option<PathBuf>, passphrase: Option<String>) -> Option<SigningArg> {
        file.map(SigningArg::KeyFile)
            .or(passphrase.map(SigningArg::Passphrase))
    }

    pub fn key(&self) -> anyhow::Result<[u8; 32]> {
        Ok(match self {
            SigningArg::KeyFile(f) => ma_link::signing::key_from_file(f)?,
            SigningArg::Passphrase(p) => ma_link::signing::key_from_passphrase(p)?,
        })
    }

    /// The same option for the bundled simulator.
    pub fn sim_args(&self) -> [std::ffi::OsString; 2] {
        match self {
            SigningArg::KeyFile(f) => ["--signing-key".into(), f.into()],
            SigningArg::Passphrase(p) => ["--passphrase".into(), p.into()],
        }
    }
}
