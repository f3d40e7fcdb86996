//! The guidance core for a stretch of the mission flown under one speed limit
//! (DO_CHANGE_SPEED): the library's own core with its pass-through tables, or a reduced
//! library's (`Library::with_max_speed`, its own hover table and the pass-through family
//! members of the legs it flies), or the baselines capped to the limit. A speed change hands the flight to the next core at the
//! leg it runs on (`Supervisor::replace_guidance`), as AP_Mission runs DO_CHANGE_SPEED at
//! the start of the leg after the waypoint before it.

use crate::guidance::{Guidance, HeadingGoal, Leg};
use crate::pass_tables::PassTables;
use automaton::{Library, Policy};

/// One DO_CHANGE_SPEED limit's core: the reduced library, its hover table's policy (None:
/// a baseline flies) and the pass-through members of the legs flown under it.
pub(crate) struct SpeedClass {
    pub cap_m_s: f64,
    pub lib: Library,
    pub policy: Option<Policy>,
    pub pass: PassTables,
}

/// Per DO_CHANGE_SPEED limit, its core.
pub(crate) type SpeedClasses = Vec<SpeedClass>;

/// What the cores of a flight are made of.
pub(super) struct Cores<'a, 'b> {
    /// The library's own, and its policy (None for the baselines).
    pub lib: &'a Library,
    pub policy: Option<&'a Policy>,
    /// Per speed limit: the reduced library, its policy and pass-through members.
    pub classes: &'a [SpeedClass],
    /// The mission's legs and hold headings, and the legs an earlier run reached.
    pub legs: &'b [Leg],
    pub skip: usize,
    pub headings: &'b [Option<HeadingGoal>],
    /// `--policy`, for the baselines, and `--max-speed`.
    pub policy_name: super::summary::FlyPolicy,
    pub max_speed_m_s: Option<f64>,
    pub dt_s: f64,
    pub tuning: Tuning,
}

/// How the cores decide, from `fly`'s options.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tuning {
    /// Aim into pass-through waypoints' circles (`guidance::aim`).
    pub aim: bool,
    /// The decisions' lead, s (`guidance::lead`).
    pub lead_s: f64,
    /// Near-ties broken by the rest of the mission (`guidance::rollout`).
    pub rollout: bool,
    /// Stops handed to the autopilot (`guidance::reach`).
    pub stop_handover: bool,
}

impl Tuning {
    pub fn of(opts: &super::FlyOptions) -> Self {
        Tuning {
            aim: opts.aim,
            lead_s: opts.lead_s,
            rollout: opts.rollout,
            stop_handover: opts.stop_handover,
        }
    }
}

impl<'a> Cores<'a, '_> {
    /// The core of speed limit `cap` (None: the library's own, with the pass-through
    /// tables `pass`; else the limit's class, with its own) at the first leg not flown
    /// before (`skip`), and its library; `Guidance::starting_at_leg` moves it on.
    pub(super) fn core(
        &self,
        cap: Option<f64>,
        pass: &'a PassTables,
    ) -> (Guidance<'a>, &'a Library) {
        let class = cap.and_then(|v| self.classes.iter().find(|c| c.cap_m_s == v));
        let (lib, policy, pass) = match class {
            Some(c) => (&c.lib, c.policy.as_ref(), &c.pass),
            None => (self.lib, self.policy, pass),
        };
        let legs = self.legs[self.skip..].to_vec();
        let g = match policy {
            Some(p) => Guidance::new(p, lib, legs, self.dt_s)
                .with_pass_tables(pass.tables(self.legs).into_iter().skip(self.skip).collect())
                .with_pass_choices(
                    pass.choices(self.legs)
                        .into_iter()
                        .skip(self.skip)
                        .collect(),
                ),
            None if self.policy_name == super::summary::FlyPolicy::Wpnav => Guidance::wpnav(
                lib,
                legs,
                self.dt_s,
                crate::wpnav::WpnavParams::default().capped(cap.or(self.max_speed_m_s)),
            ),
            None => Guidance::pursuit(lib, legs, self.dt_s),
        };
        (
            g.with_hold_headings(self.headings[self.skip..].to_vec())
                .with_aim(self.tuning.aim)
                .with_lead(self.tuning.lead_s)
                .with_rollout(self.tuning.rollout)
                .with_stop_handover(self.tuning.stop_handover),
            lib,
        )
    }
}
