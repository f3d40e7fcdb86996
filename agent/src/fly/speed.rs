//! The guidance core for a stretch of the mission flown under one speed limit
//! (DO_CHANGE_SPEED): the library's own core with its pass-through tables, or a reduced
//! library's (`Library::with_max_speed`, its own hover table and the look-ahead), or the
//! baselines capped to the limit. A speed change hands the flight to the next core at the
//! leg it runs on (`Supervisor::replace_guidance`), as AP_Mission runs DO_CHANGE_SPEED at
//! the start of the leg after the waypoint before it.

use crate::guidance::{Guidance, HeadingGoal, Leg};
use crate::pass_tables::PassTables;
use automaton::{Library, Policy};

/// What the cores of a flight are made of.
pub(super) struct Cores<'a, 'b> {
    /// The library's own, and its policy (None for the baselines).
    pub lib: &'a Library,
    pub policy: Option<&'a Policy>,
    /// Per speed limit, m/s: the reduced library and its policy.
    pub classes: &'a [(f64, Library, Option<Policy>)],
    /// The mission's legs and hold headings, and the legs an earlier run reached.
    pub legs: &'b [Leg],
    pub skip: usize,
    pub headings: &'b [Option<HeadingGoal>],
    /// `--policy`, for the baselines, and `--max-speed`.
    pub policy_name: super::summary::FlyPolicy,
    pub max_speed_m_s: Option<f64>,
    pub dt_s: f64,
}

impl<'a> Cores<'a, '_> {
    /// The core of speed limit `cap` (None: the library's own, with the pass-through
    /// tables `pass`) at the first leg not flown before (`skip`), and its library;
    /// `Guidance::starting_at_leg` moves it on.
    pub(super) fn core(
        &self,
        cap: Option<f64>,
        pass: &'a PassTables,
    ) -> (Guidance<'a>, &'a Library) {
        let (lib, policy, pass) = match cap.and_then(|v| self.classes.iter().find(|c| c.0 == v)) {
            Some((_, l, p)) => (l, p.as_ref(), None),
            None => (self.lib, self.policy, Some(pass)),
        };
        let legs = self.legs[self.skip..].to_vec();
        let g = match policy {
            Some(p) => {
                let g = Guidance::new(p, lib, legs, self.dt_s);
                match pass {
                    Some(t) => g
                        .with_pass_tables(t.tables(self.legs).into_iter().skip(self.skip).collect())
                        .with_pass_choices(
                            t.choices(self.legs).into_iter().skip(self.skip).collect(),
                        ),
                    None => g,
                }
            }
            None if self.policy_name == super::summary::FlyPolicy::Wpnav => Guidance::wpnav(
                lib,
                legs,
                self.dt_s,
                crate::wpnav::WpnavParams::default().capped(cap.or(self.max_speed_m_s)),
            ),
            None => Guidance::pursuit(lib, legs, self.dt_s),
        };
        (
            g.with_hold_headings(self.headings[self.skip..].to_vec()),
            lib,
        )
    }
}
