//! The link-side safety rules, shared by `fly`'s supervisor and `characterize`'s flyer.

use super::{Action, Event, GIVE_UP_LINK, HEARTBEAT_LOST, STALE_STATE};
use crate::guidance::Estimate;
use crate::link::MODE_GUIDED;

/// The rules about the link and the vehicle's mode, shared by every flight on a vehicle
/// (`fly`'s supervisor and `characterize`'s flyer), applied in order to each event: an
/// interrupt; no HEARTBEAT for [`HEARTBEAT_LOST`] (stop streaming, wait; give up after
/// [`GIVE_UP_LINK`]); no state for [`STALE_STATE`] (hover); out of GUIDED. Each flight
/// decides what an interrupt or GUIDED lost means for it (the supervisor pauses, the
/// characterization ends its campaign).
#[derive(Debug, Default)]
pub struct LinkRules {
    link_lost: bool,
    paused: bool,
}

/// What [`LinkRules::assess`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// SIGINT or SIGTERM.
    Interrupted,
    /// The link has been lost for [`GIVE_UP_LINK`].
    GiveUp,
    /// The link is lost: send nothing (ArduPilot's GUIDED times a velocity target out).
    Wait,
    /// No state for [`STALE_STATE`]: command a hover.
    Hover,
    /// The vehicle is not in GUIDED (its mode): send nothing.
    NotGuided(Option<u32>),
    /// Fly on (the estimate, once the vehicle's state is complete).
    Fly(Option<Estimate>),
}

impl LinkRules {
    /// The verdict on one event; what changed is said in `out` (once per change).
    pub fn assess(&mut self, event: Event, out: &mut Vec<Action>) -> Verdict {
        let heartbeat_age = match event {
            Event::Interrupt => return Verdict::Interrupted,
            Event::State { heartbeat_age, .. } | Event::Stale { heartbeat_age } => heartbeat_age,
        };
        if heartbeat_age > HEARTBEAT_LOST {
            if !self.link_lost {
                out.push(Action::Say(format!(
                    "no HEARTBEAT for {:.0} s: stopped streaming, waiting",
                    HEARTBEAT_LOST.as_secs_f64()
                )));
                self.link_lost = true;
            }
            return if heartbeat_age > GIVE_UP_LINK {
                Verdict::GiveUp
            } else {
                Verdict::Wait
            };
        }
        if self.link_lost {
            out.push(Action::Say("HEARTBEAT back: resuming".into()));
            self.link_lost = false;
        }
        let (estimate, mode) = match event {
            Event::Stale { .. } => {
                out.push(Action::Say(format!(
                    "no state for {:.0} s: commanding hover",
                    STALE_STATE.as_secs_f64()
                )));
                return Verdict::Hover;
            }
            Event::State { estimate, mode, .. } => (estimate, mode),
            Event::Interrupt => unreachable!("handled above"),
        };
        if mode != Some(MODE_GUIDED) {
            if !self.paused {
                out.push(Action::Say(format!(
                    "the vehicle left GUIDED (mode {mode:?}): paused; resumes on return to GUIDED"
                )));
                self.paused = true;
            }
            return Verdict::NotGuided(mode);
        }
        if self.paused {
            out.push(Action::Say("back in GUIDED: resuming".into()));
            self.paused = false;
        }
        Verdict::Fly(estimate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn state(mode: u32, heartbeat_age: Duration) -> Event {
        Event::State {
            estimate: None,
            mode: Some(mode),
            heartbeat_age,
        }
    }

    #[test]
    fn the_rules_apply_in_order_and_say_each_change_once() {
        let mut r = LinkRules::default();
        let mut said = Vec::new();
        let ok = Duration::from_millis(100);
        assert_eq!(r.assess(Event::Interrupt, &mut said), Verdict::Interrupted);
        // Out of GUIDED (5, LOITER): nothing to send, said once.
        assert_eq!(
            r.assess(state(5, ok), &mut said),
            Verdict::NotGuided(Some(5))
        );
        assert_eq!(
            r.assess(state(5, ok), &mut said),
            Verdict::NotGuided(Some(5))
        );
        assert_eq!(said.len(), 1);
        assert_eq!(
            r.assess(state(MODE_GUIDED, ok), &mut said),
            Verdict::Fly(None)
        );
        // The link before the mode: a lost link waits, then gives up.
        let lost = HEARTBEAT_LOST + Duration::from_secs(1);
        assert_eq!(r.assess(state(5, lost), &mut said), Verdict::Wait);
        let gone = GIVE_UP_LINK + Duration::from_secs(1);
        assert_eq!(
            r.assess(
                Event::Stale {
                    heartbeat_age: gone
                },
                &mut said
            ),
            Verdict::GiveUp
        );
        assert_eq!(
            r.assess(Event::Stale { heartbeat_age: ok }, &mut said),
            Verdict::Hover
        );
        assert!(said
            .iter()
            .any(|a| matches!(a, Action::Say(l) if l.contains("HEARTBEAT back"))));
    }
}
