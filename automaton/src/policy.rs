//! The online policy: from the reduced state (distance d, relative bearing b, trim q)
//! evaluate every available action with the table's own backup (Eq. 7 for a nominal
//! table, Eq. 15 for a robust one) and return the best one and the runner-up.
//!
//! Actions (paper section 2): keep coasting in q for the next decision period dt, or start
//! a maneuver p with from(p) = q now. Values:
//!
//! * coast: `dt + AGG_i J(c_i(s, dt), q)`, c_i = coast dt in perturbed trim i (Eqs. 8-10);
//!   not offered in a trim that does not move (hover), where it makes no progress;
//! * maneuver p: `AGG_j [T_p + j eps_T + J(m_j(s), to(p))]` (Eqs. 11-13);
//!
//! with J = 0 exactly when the successor is hover within the target radius, and J
//! interpolated bilinearly otherwise (in hover, not across the goal edge: see
//! `GridSpec::goal_edge_m`). A query allocates nothing.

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

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub action: Action,
    /// Expected time to go after choosing this action, s (+inf if unreachable).
    pub time_to_go_s: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    pub best: Choice,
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
    /// Per trim, per trim point: the motion of coasting dt.
    coast_dt: Vec<Vec<(f32, RigidF32)>>,
    radius_sq: f32,
}

impl Policy {
    /// Pairs a table with its library (refusing a table built from another library) for
    /// decisions every `dt_s` seconds.
    pub fn new(table: CostTable, lib: &Library, dt_s: f64) -> Result<Policy, TableError> {
        table.check_library(lib, std::path::Path::new("<table>"))?;
        let model = Model::new(lib, table.header.policy);
        let coast_dt = model
            .trim_points
            .iter()
            .map(|pts| {
                pts.iter()
                    .map(|p| (p.w, RigidF32::from(p.coast(dt_s))))
                    .collect()
            })
            .collect();
        let r = table.header.grid.radius_m as f32;
        Ok(Policy {
            table,
            model,
            dt_s,
            coast_dt,
            radius_sq: r * r,
        })
    }

    /// J at a goal position (body coordinates) in trim q; 0 in the goal set.
    #[inline]
    fn lookup(&self, gx: f32, gy: f32, q: usize) -> f32 {
        let grid = &self.table.header.grid;
        let st = if q != self.model.hover {
            grid.stencil_xy(gx, gy).0
        } else if gx * gx + gy * gy <= self.radius_sq {
            return 0.0;
        } else {
            grid.stencil_xy_outside_goal(gx, gy)
        };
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

    /// Value of coasting in q for one decision period.
    fn coast_value(&self, gx: f32, gy: f32, q: usize) -> f32 {
        let agg = self.model.agg;
        let mut acc = agg.init();
        for (w, mo) in &self.coast_dt[q] {
            let (x, y) = goal_after(gx, gy, mo);
            acc = agg.fold(acc, *w, self.lookup(x, y, q));
        }
        self.dt_s as f32 + acc
    }

    /// Best action and runner-up at (d, b, q).
    pub fn decide(&self, d_m: f64, b_rad: f64, q: usize) -> Decision {
        let (s, c) = b_rad.sin_cos();
        let (gx, gy) = ((d_m * c) as f32, (d_m * s) as f32);
        if q == self.model.hover && gx * gx + gy * gy <= self.radius_sq {
            let best = Choice {
                action: Action::Coast { trim: q },
                time_to_go_s: 0.0,
            };
            return Decision {
                best,
                runner_up: None,
                at_goal: true,
            };
        }
        let mut best: Option<(Action, f32)> = None;
        let mut second: Option<(Action, f32)> = None;
        let mut offer = |a: Action, v: f32| {
            if best.is_none_or(|(_, b)| v < b) {
                second = best;
                best = Some((a, v));
            } else if second.is_none_or(|(_, s)| v < s) {
                second = Some((a, v));
            }
        };
        if self.model.moves[q] {
            offer(Action::Coast { trim: q }, self.coast_value(gx, gy, q));
        }
        for &p in &self.model.outgoing[q] {
            offer(
                Action::Maneuver { maneuver: p },
                self.maneuver_value(gx, gy, p),
            );
        }
        let to_choice = |(action, v): (Action, f32)| Choice {
            action,
            time_to_go_s: finite_or_inf(v),
        };
        let best = best.map(to_choice).unwrap_or(Choice {
            action: Action::Coast { trim: q },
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
