//! MAVLink 2 signing keys, as the ecosystem makes them (mavlink.io "Message Signing"):
//! MAVProxy's `signing setup PASSPHRASE` and QGroundControl use the SHA-256 of the
//! passphrase as the 32-byte secret key; a key file holds the 32 bytes raw or as 64 hex
//! digits. Shared by `xcell-sim` and `ma-agent` (`--passphrase`, `--signing-key`).

use sha2::{Digest, Sha256};
use std::path::Path;

/// Why a key could not be made.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("{file}: cannot read the signing key")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: a signing key file holds 32 bytes, or 64 hex digits (found {found} bytes)")]
    Format { file: String, found: usize },
    #[error("the passphrase is empty")]
    EmptyPassphrase,
}

/// The secret key of a passphrase: SHA-256 of its bytes (MAVProxy's `signing setup`).
pub fn key_from_passphrase(passphrase: &str) -> Result<[u8; 32], KeyError> {
    if passphrase.is_empty() {
        return Err(KeyError::EmptyPassphrase);
    }
    Ok(Sha256::digest(passphrase.as_bytes()).into())
}

/// A key file: 32 raw bytes, or 64 hex digits (surrounding whitespace ignored).
pub fn key_from_file(path: &Path) -> Result<[u8; 32], KeyError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| KeyError::Io {
        file: file.clone(),
        source,
    })?;
    if let Ok(key) = <[u8; 32]>::try_from(bytes.as_slice()) {
        return Ok(key);
    }
    let text = String::from_utf8_lossy(&bytes);
    let hex = text.trim();
    if hex.len() == 64 && hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        let mut key = [0u8; 32];
        for (i, k) in key.iter_mut().enumerate() {
            *k = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("checked hex digits");
        }
        return Ok(key);
    }
    Err(KeyError::Format {
        file,
        found: bytes.len(),
    })
}

/// The key from the command line: a file, or a passphrase, or none.
pub fn key_from_args(
    file: Option<&Path>,
    passphrase: Option<&str>,
) -> Result<Option<[u8; 32]>, KeyError> {
    match (file, passphrase) {
        (Some(f), _) => key_from_file(f).map(Some),
        (None, Some(p)) => key_from_passphrase(p).map(Some),
        (None, None) => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_passphrase_is_its_sha256_and_a_file_holds_raw_or_hex() {
        // sha256("abc"), FIPS 180-2 test vector.
        let k = key_from_passphrase("abc").unwrap();
        assert_eq!(k[..4], [0xba, 0x78, 0x16, 0xbf]);
        assert!(key_from_passphrase("").is_err());
        let dir = std::env::temp_dir().join(format!("ma-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let raw = dir.join("raw.key");
        std::fs::write(&raw, k).unwrap();
        assert_eq!(key_from_file(&raw).unwrap(), k);
        let hex = dir.join("hex.key");
        let text: String = k.iter().map(|b| format!("{b:02x}")).collect();
        std::fs::write(&hex, format!("{text}\n")).unwrap();
        assert_eq!(key_from_file(&hex).unwrap(), k);
        let bad = dir.join("bad.key");
        std::fs::write(&bad, "not a key").unwrap();
        let e = key_from_file(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.key") && e.contains("64 hex digits"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
