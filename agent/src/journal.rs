//! The flight journal: which waypoints of a mission have been reached, kept on disk while
//! the mission is flown, so that an agent restarted after a crash or a SIGKILL goes on from
//! the next waypoint instead of flying the reached ones again (`ma-agent fly --restart`
//! starts over). One small JSON file per mission (keyed by its legs), written atomically
//! (temporary file, then rename) on every reached waypoint and removed when the mission is
//! complete.

use crate::guidance::Leg;
use anyhow::{Context, Result};
use std::path::PathBuf;

/// `$MA_JOURNAL_DIR`, else the user's cache directory (`~/.cache/ma-guidance/journal`).
pub fn dir() -> PathBuf {
    std::env::var_os("MA_JOURNAL_DIR")
        .map(PathBuf::from)
        .or_else(|| dirs::cache_dir().map(|d| d.join("ma-guidance").join("journal")))
        .unwrap_or_else(|| PathBuf::from(".ma-guidance-journal"))
}

/// A mission's key: the cache's fingerprint over its legs (positions to the millimetre,
/// radii, holds).
pub fn key(legs: &[Leg]) -> String {
    let text: String = legs
        .iter()
        .map(|l| {
            format!(
                "{:.3},{:.3},{:.3},{:.3},{:.3},{};",
                l.north_m, l.east_m, l.alt_m, l.radius_m, l.hold_s, l.pass_through
            )
        })
        .collect();
    cost_tables::defaults::fingerprint(text.as_bytes())
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Entry {
    mission: String,
    legs: usize,
    reached: usize,
}

pub struct Journal {
    path: PathBuf,
    key: String,
    legs: usize,
    reached: usize,
}

impl Journal {
    /// The journal of this mission: what an earlier run reached (0 with `restart`, or when
    /// there is none, or it is unreadable).
    pub fn open(legs: &[Leg], restart: bool) -> Result<Journal> {
        let key = key(legs);
        let path = dir().join(format!("{key}.json"));
        let reached = if restart {
            0
        } else {
            std::fs::read(&path)
                .ok()
                .and_then(|b| serde_json::from_slice::<Entry>(&b).ok())
                .filter(|e| e.mission == key && e.legs == legs.len() && e.reached < legs.len())
                .map_or(0, |e| e.reached)
        };
        Ok(Journal {
            path,
            key,
            legs: legs.len(),
            reached,
        })
    }

    /// Waypoints reached by an earlier run.
    pub fn reached(&self) -> usize {
        self.reached
    }

    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// The first `reached` waypoints are reached.
    pub fn record(&mut self, reached: usize) -> Result<()> {
        self.reached = reached;
        if reached >= self.legs {
            let _ = std::fs::remove_file(&self.path);
            return Ok(());
        }
        let dir = self.path.parent().context("journal directory")?;
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let tmp = self.path.with_extension("json.tmp");
        let entry = Entry {
            mission: self.key.clone(),
            legs: self.legs,
            reached,
        };
        std::fs::write(&tmp, serde_json::to_vec(&entry)?)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &self.path)
            .with_context(|| format!("writing {}", self.path.display()))
    }
}
