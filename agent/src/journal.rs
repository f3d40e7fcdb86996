//! The flight journal: which waypoints of a mission have been reached, kept on disk while
//! the mission is flown, so that an agent restarted after a crash or a SIGKILL goes on from
//! the next waypoint instead of flying the reached ones again (`ma-agent fly --restart`
//! starts over). One small JSON file per mission (keyed by its legs), written atomically
//! (temporary file, then rename) on every reached waypoint and removed when the mission is
//! complete.
//!
//! A mission downloaded from the vehicle (`--from-vehicle`) also resumes from the vehicle's
//! own record, as a ground station's "resume mission" does: the agent sets the vehicle's
//! current item (MAV_CMD_DO_SET_MISSION_CURRENT) to the next waypoint as it reaches each,
//! and a restarted agent starts at the vehicle's MISSION_CURRENT (or its journal's, if
//! that is further on), so a crash that also lost the journal does not re-fly the mission.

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
    cost_tables::cache::fingerprint(text.as_bytes())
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

    /// Count the first `k` legs as reached too (the vehicle's MISSION_CURRENT says so),
    /// never all of them.
    pub fn reached_at_least(&mut self, k: usize) {
        self.reached = self.reached.max(k.min(self.legs.saturating_sub(1)));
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

/// How many legs lie before the vehicle's current mission item: the legs whose item
/// sequence numbers (`seqs`, ascending) are below `current`. None when `current` is past
/// the last leg (a finished mission: flown again from the start).
pub fn legs_before(seqs: &[u16], current: u16) -> Option<usize> {
    let last = *seqs.last()?;
    (current <= last).then(|| seqs.iter().take_while(|&&s| s < current).count())
}

/// The vehicle's MISSION_CURRENT seq: asked for with MAV_CMD_REQUEST_MESSAGE once a
/// second, for up to 3 s; None if the vehicle never says.
pub async fn vehicle_current(link: &crate::link::Link) -> Option<u16> {
    use mavlink::dialects::ardupilotmega::MavCmd;
    let asked = std::time::Instant::now();
    for _ in 0..3 {
        use ma_link::message_id::{param, MISSION_CURRENT};
        let p = [param(MISSION_CURRENT), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let _ = link
            .command_nowait(MavCmd::MAV_CMD_REQUEST_MESSAGE, p)
            .await;
        let fresh = |s: &crate::link::VehicleState| {
            s.mission_current()
                .and_then(|(at, seq)| (at >= asked).then_some(seq))
        };
        if let Some(seq) = link
            .wait_until(std::time::Duration::from_secs(1), fresh)
            .await
        {
            return Some(seq);
        }
    }
    None
}

/// Tell the vehicle which mission item is next (MAV_CMD_DO_SET_MISSION_CURRENT), so that a
/// restarted agent or a ground station resumes there; not waited for (the flight goes on).
pub async fn set_mission_current(link: &crate::link::Link, seq: u16) {
    use mavlink::dialects::ardupilotmega::MavCmd;
    let p = [seq as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    if let Err(e) = link
        .command_nowait(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, p)
        .await
    {
        tracing::warn!("setting the vehicle's current mission item: {e:#}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legs_before_the_vehicles_current_item() {
        // Items 2, 3, 5 (1 is a take-off, 4 a DO command).
        let seqs = [2, 3, 5];
        assert_eq!(legs_before(&seqs, 0), Some(0));
        assert_eq!(legs_before(&seqs, 2), Some(0));
        assert_eq!(legs_before(&seqs, 3), Some(1));
        assert_eq!(legs_before(&seqs, 4), Some(2));
        assert_eq!(legs_before(&seqs, 5), Some(2));
        assert_eq!(legs_before(&seqs, 6), None);
        assert_eq!(legs_before(&[], 1), None);
    }
}
