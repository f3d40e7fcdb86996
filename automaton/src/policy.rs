//! The online policy: from the reduced state (distance d, relative bearing b, trim q)
//! choose the paper's action (tau, p): coast tau seconds in q, then start maneuver p
//! (from(p) = q), minimising the table's own backup (Eq. 7 for a nominal table, Eq. 15 for
//! a robust one):
//!
//! `Q(tau, p) = tau + AGG_i AGG_j [T_p + j eps_T + J(m_j(c_i(s, tau)), to(p))]`
//!
//! with c_i the coast in perturbed trim i (Eqs. 8-10), m_j the perturbed maneuver (Eqs.
//! 11-13), tau in {0} and the solver's coasting durations (`Model::coast_taus`), J = 0
//! exactly when the successor is hover within the target radius, and J interpolated
//! bilinearly otherwise (in a stationary trim, not across the target radius: see
//! `GridSpec::stencil_xy_same_side`), exactly as the solver does.
//!
//! Deciding (tau, p) jointly, rather than "coast one more period or start now" from the
//! interpolated J at the coasting point, keeps the decisions consistent over time: the
//! option "(tau - dt, p)" a period later is the same flight as "(tau, p)" now, valued at
//! the same maneuver end points. A one-period rule compares values interpolated at
//! different points and can keep coasting on interpolation error (in a stationary trim or a
//! turn on the spot, for ever). A query allocates nothing.

use crate::frame::{goal_after, Motion, RigidF32};
use crate::grid::UNREACHABLE_ABOVE;
use crate::library::Library;
use crate::model::Model;
use crate::table::{CostTable, TableError};

/// What to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Keep flying trim position `trim`.
    Coast { trim: usize },
    /// Start maneuver position `maneuver`.
    Maneuver { maneuver: usize },
}

/// An action (tau, p) and its value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    /// Coast this long in the current trim first, s (0: start the maneuver now).
    pub coast_s: f64,
    /// Then start this maneuver (position in the library).
    pub maneuver: usize,
    /// Expected time to go, s (+inf if unreachable).
    pub time_to_go_s: f64,
}

impl Choice {
    /// What to do right now in trim position q.
    pub fn action(&self, q: usize) -> Action {
        if self.coast_s > 0.0 {
            Action::Coast { trim: q }
        } else {
            Action::Maneuver {
                maneuver: self.maneuver,
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    pub best: Choice,
    /// The best choice that ends in a different maneuver.
    pub runner_up: Option<Choice>,
    /// True when the state is already a goal state (hover within the radius).
    pub at_goal: bool,
}

/// A cost table with the library it was built from, ready for queries.
#[derive(Clone, Debug)]
pub struct Policy {
    pub table: CostTable,
    pub model: Model,
    /// Decision period, s.
    pub dt_s: f64,
    /// Per trim: the coasting durations considered, and per duration and trim point the
    /// coast motion (row-major: duration, then point).
    coast_taus: Vec<Vec<f32>>,
    coast_motions: Vec<Vec<RigidF32>>,
    radius_sq: f32,
}

impl Policy {
    /// Pairs a table with its library (refusing a table built from another library) for
    /// decisions every `dt_s` seconds.
    pub fn new(table: CostTable, lib: &Library, dt_s: f64) -> Result<Policy, TableError> {
        table.check_library(lib, std::path::Path::new("<table>"))?;
        let model = Model::new(lib, table.header.policy);
        let (grid, settings) = (table.header.grid, table.header.solver);
        let mut coast_taus = Vec::with_capacity(lib.trims.len());
        let mut coast_motions = Vec::with_capacity(lib.trims.len());
        for q in 0..lib.trims.len() {
            let taus = model.coast_taus(lib, q, &grid, &settings);
            let mut motions = Vec::with_capacity(taus.len() * model.trim_points[q].len());
            for &tau in &taus {
                for p in &model.trim_points[q] {
                    motions.push(RigidF32::from(p.coast(tau)));
                }
            }
            coast_taus.push(taus.iter().map(|&t| t as f32).collect());
            coast_motions.push(motions);
        }
        let r = table.header.grid.radius_m as f32;
        Ok(Policy {
            table,
            model,
            dt_s,
            coast_taus,
            coast_motions,
            radius_sq: r * r,
        })
    }

    /// J at a goal position (body coordinates) in trim q; 0 in the goal set.
    #[inline]
    fn lookup(&self, gx: f32, gy: f32, q: usize) -> f32 {
        if q == self.model.hover && gx * gx + gy * gy <= self.radius_sq {
            return 0.0;
        }
        let st = self
            .table
            .header
            .grid
            .stencil_for(self.model.stationary[q], gx, gy);
        st.apply(self.table.slab(q))
    }

    /// The table's time-to-go at (d, b, q), s; +inf if unreachable.
    pub fn time_to_go(&self, d_m: f64, b_rad: f64, q: usize) -> f64 {
        let (s, c) = b_rad.sin_cos();
        finite_or_inf(self.lookup((d_m * c) as f32, (d_m * s) as f32, q))
    }

    /// Value of starting maneuver position `p` now.
    fn maneuver_value(&self, gx: f32, gy: f32, p: usize) -> f32 {
        let m = &self.model.maneuvers[p];
        let agg = self.model.agg;
        let mut acc = agg.init();
        for pt in &m.points {
            let (x, y) = goal_after(gx, gy, &pt.motion);
            acc = agg.fold(acc, pt.w, pt.cost_s + self.lookup(x, y, m.to));
        }
        acc
    }

    /// Best action (tau, p) and the best one ending in another maneuver, at (d, b, q).
    pub fn decide(&self, d_m: f64, b_rad: f64, q: usize) -> Decision {
        self.decide_excluding(d_m, b_rad, q, &[])
    }

    /// [`Policy::decide`], where the maneuvers in `not_now` may only start after some
    /// coasting (see `plan` for why). Falls back to `decide` if that leaves no finite choice.
    pub fn decide_excluding(&self, d_m: f64, b_rad: f64, q: usize, not_now: &[usize]) -> Decision {
        self.decide_restricted(d_m, b_rad, q, not_now, &[])
    }

    /// [`Policy::decide`] without the maneuvers in `banned` (not now, nor after coasting):
    /// the closed loop's guard against no-progress round trips (see the agent's guidance).
    /// Falls back to `decide` if that leaves no finite choice.
    pub fn decide_avoiding(&self, d_m: f64, b_rad: f64, q: usize, banned: &[usize]) -> Decision {
        self.decide_restricted(d_m, b_rad, q, &[], banned)
    }

    /// The decision under restrictions, or the unrestricted one if they leave no finite
    /// choice.
    fn decide_restricted(
        &self,
        d_m: f64,
        b_rad: f64,
        q: usize,
        not_now: &[usize],
        banned: &[usize],
    ) -> Decision {
        let d = self.decide_inner(d_m, b_rad, q, not_now, banned);
        if (not_now.is_empty() && banned.is_empty()) || d.best.time_to_go_s.is_finite() {
            d
        } else {
            self.decide_inner(d_m, b_rad, q, &[], &[])
        }
    }

    fn decide_inner(
        &self,
        d_m: f64,
        b_rad: f64,
        q: usize,
        not_now: &[usize],
        banned: &[usize],
    ) -> Decision {
        let (s, c) = b_rad.sin_cos();
        let (gx, gy) = ((d_m * c) as f32, (d_m * s) as f32);
        if q == self.model.hover && gx * gx + gy * gy <= self.radius_sq {
            let best = Choice {
                coast_s: 0.0,
                maneuver: usize::MAX,
                time_to_go_s: 0.0,
            };
            return Decision {
                best,
                runner_up: None,
                at_goal: true,
            };
        }
        // Per maneuver: its best (tau, value).
        let mut best: Option<(f32, usize, f32)> = None;
        let mut second: Option<(f32, usize, f32)> = None;
        let agg = self.model.agg;
        for &p in &self.model.outgoing[q] {
            if banned.contains(&p) {
                continue;
            }
            let mut mine = if not_now.contains(&p) {
                (0.0f32, f32::INFINITY)
            } else {
                (0.0f32, self.maneuver_value(gx, gy, p))
            };
            let pts = &self.model.trim_points[q];
            for (k, &tau) in self.coast_taus[q].iter().enumerate() {
                if tau >= mine.1 {
                    break; // coasting longer than the best value cannot win
                }
                let mut acc = agg.init();
                for (i, pt) in pts.iter().enumerate() {
                    let mo = &self.coast_motions[q][k * pts.len() + i];
                    let (x, y) = goal_after(gx, gy, mo);
                    acc = agg.fold(acc, pt.w, self.maneuver_value(x, y, p));
                }
                let v = tau + acc;
                if v < mine.1 {
                    mine = (tau, v);
                }
            }
            let cand = (mine.0, p, mine.1);
            if best.is_none_or(|b| cand.2 < b.2) {
                second = best;
                best = Some(cand);
            } else if second.is_none_or(|s| cand.2 < s.2) {
                second = Some(cand);
            }
        }
        let to_choice = |(tau, p, v): (f32, usize, f32)| Choice {
            coast_s: tau as f64,
            maneuver: p,
            time_to_go_s: finite_or_inf(v),
        };
        let best = best.map(to_choice).unwrap_or(Choice {
            coast_s: 0.0,
            maneuver: usize::MAX,
            time_to_go_s: f64::INFINITY,
        });
        Decision {
            best,
            runner_up: second.map(to_choice),
            at_goal: false,
        }
    }

    /// The nominal motion of coasting `tau_s` in trim position q.
    pub fn coast_motion(&self, lib: &Library, q: usize, tau_s: f64) -> Motion {
        self.model.mean_trim(lib, q).coast(tau_s)
    }
}

fn finite_or_inf(v: f32) -> f64 {
    if v > UNREACHABLE_ABOVE {
        f64::INFINITY
    } else {
        v as f64
    }
}
