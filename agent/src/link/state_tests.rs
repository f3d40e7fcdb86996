//! Tests of the vehicle state (`link::state`): what folding messages into it keeps.

use super::*;

/// One message from the vehicle into `s`.
fn heard(s: &mut VehicleState, msg: MavMessage) {
    let (signals, _, _) = Signals::new();
    fold(s, &signals.ticks, MavHeader::default(), msg);
}

fn text(s: &mut VehicleState, t: &str) {
    let msg = MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_WARNING,
        text: t.into(),
        id: 0,
        chunk_seq: 0,
    });
    heard(s, msg);
}

fn current(s: &mut VehicleState, seq: u16) {
    let msg = MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq,
        ..Default::default()
    });
    heard(s, msg);
}

#[test]
fn a_do_jumps_seq_and_its_target_in_one_step_are_both_read() {
    let mut s = VehicleState::default();
    assert_eq!(s.current_changes_from(None), ([None; CURRENT_CHANGES], 0));
    // Before the flight: an old item, then the agent's; the first read takes the newest.
    current(&mut s, 0);
    current(&mut s, 1);
    current(&mut s, 1);
    let (first, next) = s.current_changes_from(None);
    assert_eq!((first[0], first[1], next), (Some(1), None, 2));
    // Within one step: the DO_JUMP item set current, then the jump's target.
    current(&mut s, 3);
    current(&mut s, 1);
    let (step, next) = s.current_changes_from(Some(next));
    assert_eq!(
        (step[0], step[1], step[2], next),
        (Some(3), Some(1), None, 4)
    );
    assert_eq!(
        s.current_changes_from(Some(next)).0,
        [None; CURRENT_CHANGES]
    );
    // Bounded: a vehicle flipping its current item keeps the newest.
    for k in 0..100 {
        current(&mut s, k % 2);
    }
    let (all, next) = s.current_changes_from(Some(0));
    assert_eq!(next, 104);
    assert_eq!(all.iter().flatten().count(), CURRENT_CHANGES);
    assert_eq!(all[CURRENT_CHANGES - 1], Some(1));
}

#[test]
fn on_the_ground_is_unknown_until_the_vehicle_says() {
    let mut s = VehicleState::default();
    assert_eq!(
        s.on_ground(),
        None,
        "no EXTENDED_SYS_STATE, no GLOBAL_POSITION_INT"
    );
    let landed = |state| {
        MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: state,
        })
    };
    heard(&mut s, landed(MavLandedState::MAV_LANDED_STATE_IN_AIR));
    assert_eq!(s.on_ground(), Some(false));
    heard(&mut s, landed(MavLandedState::MAV_LANDED_STATE_ON_GROUND));
    assert_eq!(s.on_ground(), Some(true));
}

#[test]
fn a_reason_given_before_the_mark_is_stale_and_old_texts_are_dropped() {
    let mut s = VehicleState::default();
    text(&mut s, "PreArm: Motor Interlock Enabled");
    let mark = s.text_mark();
    assert_eq!(s.last_text_since(mark, &["PreArm"]), None);
    assert_eq!(
        s.last_text(&["PreArm"]),
        Some("PreArm: Motor Interlock Enabled")
    );
    for i in 0..2 * TEXT_BACKLOG {
        text(&mut s, &format!("chatter {i}"));
    }
    text(&mut s, "PreArm: Throttle below failsafe");
    assert_eq!(s.texts.len(), TEXT_BACKLOG);
    assert_eq!(
        s.last_text_since(mark, &["PreArm"]),
        Some("PreArm: Throttle below failsafe")
    );
    assert_eq!(s.last_text(&["Motor"]), None, "dropped with the oldest");
}
