//! The vehicle's current mission item as a ground station sets it (MISSION_SET_CURRENT or
//! MAV_CMD_DO_SET_MISSION_CURRENT on the vehicle while the agent flies a mission
//! downloaded from it): ArduPilot reports it in MISSION_CURRENT. The agent keeps the
//! vehicle's current item in step with its own legs, so a change it did not make is the
//! ground station's, and the flight goes on from that item as it would in AUTO
//! (`jump_target`): forward over the legs in between (their waypoints reported
//! `skipped`), back to fly legs again, or out of a NAV_LOITER_UNLIM.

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

/// The leg (over the whole mission, 0-based) a ground station's current item `seq` sends
/// the flight to from leg `here`, as `AP_Mission::set_current_cmd` does: the first
/// navigation item at or after `seq`. Later than the active leg's item: its next
/// occurrence after `here`; not later: its last occurrence before `here` (with DO_JUMP the
/// legs repeat per lap, and the lap goes on as AUTO's jump counters say). A DO_JUMP item
/// (`jumps`) is run, see [`through_jump`]. None: the active leg's own item, or no
/// navigation item at or after `seq`.
pub fn jump_target(seqs: &[u16], jumps: &[u16], here: usize, seq: u16) -> Option<usize> {
    if jumps.contains(&seq) {
        if let Some(j) = through_jump(seqs, here, seq) {
            return Some(j);
        }
    }
    let target = seqs.iter().copied().filter(|&s| s >= seq).min()?;
    let active = *seqs.get(here)?;
    if target > active {
        (here + 1..seqs.len()).find(|&j| seqs[j] == target)
    } else if target < active {
        (0..here).rev().find(|&j| seqs[j] == target)
    } else {
        None
    }
}

/// A DO_JUMP item `jump` set current: `AP_Mission::set_current_cmd` starts the mission
/// from it (`advance_current_nav_cmd` through `get_next_cmd`), which takes the jump if its
/// counter has repeats left and goes on after it if not. In the legs as flown (the jumps
/// unrolled, `missions::sequence`) both are the leg after the next place, from the active
/// leg on, where the mission passes that item: the first leg `j > here` whose previous
/// leg's item is before `jump` and whose next navigation item is after it. None when the
/// flight does not pass it again (then `jump_target` treats it as any other item: the
/// first waypoint after it).
fn through_jump(seqs: &[u16], here: usize, jump: u16) -> Option<usize> {
    let next_nav = |a: u16| seqs.iter().copied().filter(|&s| s > a).min();
    (here + 1..seqs.len()).find(|&j| {
        let a = seqs[j - 1];
        a < jump && next_nav(a).is_none_or(|n| jump < n)
    })
}

/// The mission's DO_JUMP items, by their numbers on the vehicle.
pub(super) fn jump_items(mission: &missions::Mission) -> Vec<u16> {
    (mission.items.iter())
        .filter(|it| matches!(it.command, missions::Command::Jump { .. }))
        .filter_map(|it| u16::try_from(it.seq).ok())
        .collect()
}

/// A ground station set mission item `seq` current: the leg the flight jumps to, over the
/// whole mission (`jump_target`), said on stderr; None (also said) when there is nothing
/// to jump to, or the leg was reached by an earlier run (before `skip`).
pub(super) fn ground_station_jump(
    guidance: &crate::guidance::Guidance<'_>,
    (seqs, jumps): (&[u16], &[u16]),
    skip: usize,
    seq: u16,
) -> Option<usize> {
    let here = skip + guidance.leg();
    let h = seqs.get(here).copied();
    let looping = guidance
        .legs()
        .get(guidance.leg())
        .is_some_and(|l| l.hold_s.is_infinite());
    match jump_target(seqs, jumps, here, seq) {
        Some(j) if j >= skip => {
            let to = seqs[j];
            match h {
                Some(h) if looping && to > h => eprintln!(
                    "ma-agent: the ground station set mission item {seq} current: the unlimited loiter at item {h} ends, the mission goes on at item {to} (waypoint {})",
                    j + 1
                ),
                _ => eprintln!(
                    "ma-agent: the ground station set mission item {seq} current: the mission goes on at item {to} (waypoint {})",
                    j + 1
                ),
            }
            Some(j)
        }
        Some(j) => {
            eprintln!(
                "ma-agent: warning: the ground station set mission item {seq} current, before where this run resumed (waypoint {}); the agent flies on (restart with --restart to fly it again)",
                j + 1
            );
            None
        }
        None => {
            if h != Some(seq) {
                eprintln!(
                    "ma-agent: warning: the ground station set mission item {seq} current; no waypoint at or after it to go to, the agent flies on"
                );
            }
            None
        }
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

    #[test]
    fn a_jump_goes_to_the_first_waypoint_at_or_after_the_item_in_this_lap() {
        // Items 1, 2, 4 are waypoints (3 is a DO command); a DO_JUMP repeats them: laps 1
        // and 2.
        let seqs = [1, 2, 4, 1, 2, 4];
        assert_eq!(jump_target(&seqs, &[], 0, 4), Some(2), "forward");
        assert_eq!(
            jump_target(&seqs, &[], 0, 3),
            Some(2),
            "a DO item: the next waypoint"
        );
        assert_eq!(
            jump_target(&seqs, &[], 2, 1),
            Some(0),
            "back, in the same lap"
        );
        assert_eq!(jump_target(&seqs, &[], 4, 1), Some(3), "back, in lap 2");
        assert_eq!(jump_target(&seqs, &[], 3, 4), Some(5), "forward, in lap 2");
        assert_eq!(jump_target(&seqs, &[], 1, 2), None, "the active item");
        assert_eq!(
            jump_target(&seqs, &[], 1, 5),
            None,
            "after the last waypoint"
        );
        assert_eq!(
            jump_target(&seqs, &[], 0, 0),
            None,
            "home: the active leg's item 1"
        );
        assert_eq!(
            jump_target(&seqs, &[], 1, 0),
            Some(0),
            "home: back to item 1"
        );
    }

    #[test]
    fn a_do_jump_item_set_current_takes_the_jump_or_goes_on_after_it() {
        // Items 1, 2, 4, 6 are waypoints, 5 a DO_JUMP to 1 repeated once: as flown, laps 1
        // and 2 of 1, 2, 4, then 6.
        let seqs = [1, 2, 4, 1, 2, 4, 6];
        let jumps = [5];
        assert_eq!(jump_target(&seqs, &jumps, 0, 5), Some(3), "lap 1: the jump");
        assert_eq!(
            jump_target(&seqs, &jumps, 2, 5),
            Some(3),
            "from the item before it"
        );
        assert_eq!(
            jump_target(&seqs, &jumps, 4, 5),
            Some(6),
            "the last lap: on after it"
        );
        assert_eq!(
            jump_target(&seqs, &jumps, 6, 5),
            None,
            "past it: the active item"
        );
        // Not a DO_JUMP: the first waypoint at or after it, as before.
        assert_eq!(jump_target(&seqs, &[], 0, 5), Some(6));
        // Two jumps in a row (items 3 and 5, to 1, once each): 1, 2, 1, 2, 4, 1, 2, 4.
        let seqs = [1, 2, 1, 2, 4, 1, 2, 4];
        let jumps = [3, 5];
        assert_eq!(jump_target(&seqs, &jumps, 0, 3), Some(2));
        assert_eq!(
            jump_target(&seqs, &jumps, 2, 3),
            Some(4),
            "its repeat is used"
        );
        assert_eq!(jump_target(&seqs, &jumps, 2, 5), Some(5));
        assert_eq!(jump_target(&seqs, &jumps, 5, 3), Some(7));
    }

    #[test]
    fn legs_jumped_over_are_skipped_and_the_mission_still_completes() {
        use crate::guidance::{Estimate, Guidance, Leg};
        use crate::supervisor::{Action, Event, Supervisor};
        let lib = cost_tables::defaults::load_library(None, cost_tables::defaults::Builtin::Paper)
            .unwrap();
        let leg = |north_m: f64| Leg {
            north_m,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 1.0,
            hold_s: 0.0,
            pass_through: false,
        };
        let legs = vec![leg(20.0), leg(40.0), leg(0.0)];
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs, 0.05), &lib, 0, 3, 300.0);
        // Sent to the third and back to the first: nothing skipped; then on to the third.
        s.jump(2);
        assert_eq!(s.skipped, vec![0, 1]);
        s.jump(0);
        assert!(s.skipped.is_empty(), "{:?}", s.skipped);
        s.jump(2);
        assert!(!s.all_reached());
        // Hovering on the third waypoint (home): reached, and the mission is done.
        let mut reached = Vec::new();
        for k in 0..60 {
            let est = Estimate {
                t_s: 10.0 + 0.05 * k as f64,
                north_m: 0.0,
                east_m: 0.0,
                alt_m: 10.0,
                heading_rad: 0.0,
                u_m_s: 0.0,
                v_m_s: 0.0,
                r_rad_s: 0.0,
            };
            let event = Event::State {
                estimate: Some(est),
                mode: Some(crate::link::MODE_GUIDED),
                heartbeat_age: std::time::Duration::from_millis(200),
            };
            for a in s.on(event) {
                if let Action::Reached(r) = a {
                    reached.push(r.index);
                }
            }
            if s.finished() {
                break;
            }
        }
        assert_eq!(reached, vec![2]);
        assert!(s.finished() && s.all_reached());
    }
}
