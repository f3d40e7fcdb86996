//! The order AUTO flies a mission in, as ArduPilot's `AP_Mission` runs it: navigation
//! items one after the other, DO_JUMPs followed with their repeat counts, and the DO
//! commands and conditions found between two navigation items run during the leg to the
//! second.
//!
//! AP_Mission (`advance_current_nav_cmd`, `advance_current_do_cmd`, `get_next_cmd`):
//! - when navigation item N completes, the items after it are scanned up to the next
//!   navigation item N+1, following DO_JUMPs; the DO commands and conditions met on the
//!   way run one at a time while the vehicle flies to N+1, a condition holding back the
//!   ones after it until it is met;
//! - the ones still waiting when N+1 completes are dropped;
//! - a DO_JUMP is taken while it has run fewer times than its repeat count (-1: always),
//!   each DO_JUMP counting its own runs, and passed over after that;
//! - after the last navigation item only the first DO command is started.

use crate::{bad, Command, Mission, MissionError};

/// One navigation item of the flight, in the order flown.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The navigation item (index into [`Mission::items`]).
    pub nav: usize,
    /// The DO commands and conditions that run during the leg to it, in order (indices
    /// into [`Mission::items`]).
    pub during: Vec<usize>,
    /// 1 + the DO_JUMPs taken before this step.
    pub lap: u32,
}

/// A mission unrolled into the order flown.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    pub steps: Vec<Step>,
    /// The DO command started when the last navigation item completes.
    pub after: Option<usize>,
    /// Some(n): a DO_JUMP repeats for ever (-1) and the sequence stops at lap n.
    pub capped_at_lap: Option<u32>,
}

/// Longest sequence unrolled: a mission whose jumps make more steps is refused.
pub const MAX_STEPS: usize = 20_000;

/// The mission in the order flown; a DO_JUMP that repeats for ever (-1) is followed until
/// lap `max_laps`. Errors: a jump to an item that is not in the mission, a loop without a
/// navigation item, more than [`MAX_STEPS`] steps.
pub fn sequence(mission: &Mission, max_laps: u32) -> Result<Sequence, MissionError> {
    let items = &mission.items;
    let mut runs = vec![0i32; items.len()];
    // Steps made when each DO_JUMP was last taken (a loop with no navigation in it).
    let mut steps_at_jump = vec![usize::MAX; items.len()];
    let mut steps = Vec::new();
    let mut during = Vec::new();
    let mut lap = 1u32;
    let mut capped_at_lap = None;
    let mut i = 0;
    while i < items.len() {
        let item = &items[i];
        match item.command {
            Command::Jump { target_seq, repeat } => {
                let forever = repeat < 0;
                if (forever && lap < max_laps.max(1)) || (!forever && runs[i] < repeat) {
                    if steps_at_jump[i] == steps.len() {
                        return Err(bad(
                            &mission.file,
                            &item.origin,
                            format!("DO_JUMP to item {target_seq} loops without a navigation item"),
                        ));
                    }
                    steps_at_jump[i] = steps.len();
                    runs[i] += 1;
                    lap += 1;
                    i = jump_target(mission, target_seq).ok_or_else(|| {
                        bad(
                            &mission.file,
                            &item.origin,
                            format!("DO_JUMP to item {target_seq}, which is not in the mission"),
                        )
                    })?;
                    continue;
                }
                if forever {
                    capped_at_lap = Some(lap);
                }
            }
            c if c.is_nav() => {
                if steps.len() >= MAX_STEPS {
                    return Err(bad(
                        &mission.file,
                        &item.origin,
                        format!("the mission's jumps make more than {MAX_STEPS} legs"),
                    ));
                }
                steps.push(Step {
                    nav: i,
                    during: std::mem::take(&mut during),
                    lap,
                });
            }
            _ => during.push(i),
        }
        i += 1;
    }
    Ok(Sequence {
        steps,
        after: during.first().copied(),
        capped_at_lap,
    })
}

/// The index of DO_JUMP's target item `seq` in the mission's items: the item itself, or
/// for an item left out (`--skip-unsupported`) the next one. None: no such item (home,
/// seq 0, is not a target).
fn jump_target(mission: &Mission, seq: u32) -> Option<usize> {
    let k = mission.items.iter().position(|t| t.seq >= seq)?;
    let present = mission.items[k].seq == seq;
    let left_out = mission.skipped.iter().any(|s| s.seq == seq);
    (seq > 0 && (present || left_out)).then_some(k)
}
