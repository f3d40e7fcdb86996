//! The vehicle's current mission item as a ground station sets it (MISSION_SET_CURRENT or
//! MAV_CMD_DO_SET_MISSION_CURRENT on the vehicle while the agent flies a mission
//! downloaded from it): ArduPilot reports it in MISSION_CURRENT. The agent keeps the
//! vehicle's current item in step with its own legs, so a change it did not make is the
//! ground station's. One such change is flown: a later item set current while the active
//! leg is a NAV_LOITER_UNLIM ends the loiter, as it would in AUTO.

/// Tells the agent's own MISSION_CURRENT changes from a ground station's.
#[derive(Debug, Default)]
pub struct CurrentWatch {
    /// The seq the vehicle last reported.
    reported: Option<u16>,
    /// The seqs the agent set most recently (the vehicle may still echo the one before).
    set_by_agent: [Option<u16>; 2],
}

impl CurrentWatch {
    /// A watch for a flight starting at mission item `seq` (None: not the vehicle's own
    /// mission), which the agent sets current.
    pub fn starting_at(seq: Option<u16>) -> CurrentWatch {
        let mut w = CurrentWatch::default();
        if let Some(s) = seq {
            w.agent_set(s);
        }
        w
    }

    /// The agent set `seq` current on the vehicle.
    pub fn agent_set(&mut self, seq: u16) {
        self.set_by_agent = [Some(seq), self.set_by_agent[0]];
    }

    /// A MISSION_CURRENT report; Some(seq) when it is a change the agent did not make.
    pub fn reported(&mut self, seq: u16) -> Option<u16> {
        let before = self.reported.replace(seq);
        let changed = before.is_some_and(|b| b != seq);
        (changed && !self.set_by_agent.contains(&Some(seq))).then_some(seq)
    }
}

/// A ground station set mission item `seq` current on the vehicle: a later item ends the
/// active leg's unlimited loiter; anything else is said and left (the agent flies its own
/// sequence and sets the vehicle's current item at the next waypoint).
pub(super) fn on_ground_station_current(
    supervisor: &mut crate::supervisor::Supervisor<'_>,
    seqs: &[u16],
    skip: usize,
    seq: u16,
) {
    let guidance = supervisor.guidance_mut();
    let here = seqs.get(skip + guidance.leg()).copied();
    match here {
        Some(h) if seq > h && guidance.end_unlimited_hold() => eprintln!(
            "ma-agent: the ground station set mission item {seq} current: the unlimited loiter at item {h} ends, the mission goes on"
        ),
        _ => eprintln!(
            "ma-agent: warning: the ground station set mission item {seq} current; the agent flies its own sequence (a later item only ends an unlimited loiter)"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_changes_the_agent_did_not_make_are_the_ground_stations() {
        let mut w = CurrentWatch::default();
        assert_eq!(
            w.reported(3),
            None,
            "the first report is where the mission stands"
        );
        assert_eq!(w.reported(3), None);
        w.agent_set(4);
        assert_eq!(w.reported(3), None, "a late echo of the old item");
        assert_eq!(w.reported(4), None, "the agent's own change");
        w.agent_set(5);
        w.agent_set(6);
        assert_eq!(w.reported(5), None, "echo of the agent's previous set");
        assert_eq!(w.reported(6), None);
        assert_eq!(w.reported(9), Some(9), "the ground station's");
        assert_eq!(w.reported(9), None, "reported once");
    }
}
