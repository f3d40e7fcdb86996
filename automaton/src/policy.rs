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
use crate::table::{CostTable, NodeAction, TableError};
use rayon::prelude::*;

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
    /// Per trim: the solver's M_p tables at the grid nodes (maneuvers leaving the trim
    /// interleaved per node), their per-node minimum over p, and the smallest time cost
    /// of any maneuver point leaving it: the bounds that let a query skip coast samples.
    m_values: Vec<Vec<f32>>,
    m_mins: Vec<Vec<f32>>,
    min_cost_s: Vec<f32>,
    inv_speed: f32,
    /// Whether the table holds each node's best action (every table built by this
    /// version; a hand-made table may not).
    has_actions: bool,
}

/// Most maneuvers leaving one trim that a query handles (stack arrays): 96, room for the
/// 71 that leave hover in `course-starts` (starts in 16 directions at 4 speeds).
pub const MAX_QUERY_MANEUVERS: usize = 96;
/// Most perturbation points of one trim.
const MAX_POINTS: usize = 8;
/// Coast samples per maneuver that a query values exactly: the best by the solver's
/// interpolated backup (see `Policy::decide_inner`).
pub const CANDIDATES: usize = 3;
/// Coast samples either side of a stored node action that a query values exactly (see
/// `Policy::decide_stored`).
pub const STORED_WINDOW: usize = 2;

/// Trim q's M table, every maneuver leaving it valued at every node from `values`
/// (node-major, maneuvers interleaved), and each node's least.
fn m_table(
    model: &Model,
    grid: &crate::grid::GridSpec,
    terminal: Option<&crate::table::Terminal>,
    values: &[f32],
    q: usize,
) -> (Vec<f32>, Vec<f32>) {
    let out = &model.outgoing[q];
    let nb = grid.n_bearing;
    // Rows in parallel (the trims' maneuver counts differ too much to share them out).
    let rows: Vec<(Vec<f32>, Vec<f32>)> = (0..grid.n_d)
        .into_par_iter()
        .map(|k| {
            let mut vals = Vec::with_capacity(nb * out.len());
            let mut mins = Vec::with_capacity(nb);
            for b in 0..nb {
                let (sb, cb) = grid.bearing(b).sin_cos();
                let d = grid.distance(k);
                let (gx, gy) = ((d * cb) as f32, (d * sb) as f32);
                let mut mn = f32::INFINITY;
                for &p in out {
                    let v = model.maneuver_value(grid, terminal, values, gx, gy, p);
                    vals.push(v);
                    mn = mn.min(v);
                }
                mins.push(mn);
            }
            (vals, mins)
        })
        .collect();
    let mut vals = Vec::with_capacity(grid.slab() * out.len());
    let mut mins = Vec::with_capacity(grid.slab());
    for (v, m) in rows {
        vals.extend(v);
        mins.extend(m);
    }
    (vals, mins)
}

impl Policy {
    /// Pairs a table with its library (refusing a table built from another library) for
    /// decisions every `dt_s` seconds.
    pub fn new(table: CostTable, lib: &Library, dt_s: f64) -> Result<Policy, TableError> {
        table.check_library(lib, std::path::Path::new("<table>"))?;
        let model = Model::new(lib, table.header.policy);
        let (grid, settings) = (table.header.grid, table.header.solver);
        let mut coast_taus: Vec<Vec<f32>> = Vec::with_capacity(lib.trims.len());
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
        if let Some(q) =
            (0..lib.trims.len()).find(|&q| model.outgoing[q].len() > MAX_QUERY_MANEUVERS)
        {
            return Err(TableError::Header {
                file: "<table>".into(),
                message: format!(
                    "trim {}: {} maneuvers leave it; a policy handles at most {MAX_QUERY_MANEUVERS}",
                    lib.trims[q].id,
                    model.outgoing[q].len()
                ),
            });
        }
        let slab = grid.slab();
        let has_actions = table.actions.len() == table.values.len();
        if has_actions {
            for (i, &a) in table.actions.iter().enumerate() {
                let Some(a) = NodeAction::unpack(a) else {
                    continue;
                };
                let q = i / slab;
                if a.maneuver_pos >= model.outgoing[q].len()
                    || a.coast_sample.is_some_and(|t| t >= coast_taus[q].len())
                {
                    return Err(TableError::Header {
                        file: "<table>".into(),
                        message: format!(
                            "node {i}: stored action {a:?} does not exist in trim {}",
                            lib.trims[q].id
                        ),
                    });
                }
            }
        }
        // Every maneuver's value at every node, per trim: the bulk of a load (200-330 ms a
        // pass-through member of `ardupilot-heli` on one core), each trim's rows in parallel.
        let terminal = table.header.terminal.as_ref();
        let nq = lib.trims.len();
        let (mut m_values, mut m_mins) = (Vec::with_capacity(nq), Vec::with_capacity(nq));
        let mut min_cost_s = Vec::with_capacity(nq);
        for q in 0..nq {
            let (vals, mins) = m_table(&model, &grid, terminal, &table.values, q);
            m_values.push(vals);
            m_mins.push(mins);
            min_cost_s.push(model.min_cost_s(&grid, terminal, q));
        }
        Ok(Policy {
            table,
            dt_s,
            coast_taus,
            coast_motions,
            m_values,
            m_mins,
            min_cost_s,
            inv_speed: 1.0 / model.speed_bound(),
            has_actions,
            model,
        })
    }

    /// The goal set's value at a goal position (body coordinates) in trim q, if there.
    #[inline]
    fn goal_value(&self, gx: f32, gy: f32, q: usize) -> Option<f32> {
        let h = &self.table.header;
        self.model
            .goal_value(&h.grid, h.terminal.as_ref(), q, gx, gy)
    }

    /// J at a goal position (body coordinates) in trim q; the goal set's value there.
    #[inline]
    fn lookup(&self, gx: f32, gy: f32, q: usize) -> f32 {
        if let Some(v) = self.goal_value(gx, gy, q) {
            return v;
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
    #[inline]
    fn maneuver_value(&self, gx: f32, gy: f32, p: usize) -> f32 {
        let h = &self.table.header;
        self.model
            .maneuver_value(&h.grid, h.terminal.as_ref(), &self.table.values, gx, gy, p)
    }

    /// Exact value of coasting sample `t` of trim q, then starting maneuver `p`:
    /// `tau + AGG_i M_p(c_i(s, tau))`, a coast end in the goal set worth its goal value.
    #[inline]
    fn coast_value(&self, gx: f32, gy: f32, q: usize, t: usize, p: usize) -> f32 {
        let pts = &self.model.trim_points[q];
        let motions = &self.coast_motions[q][t * pts.len()..(t + 1) * pts.len()];
        let mut acc = self.model.agg.init();
        for (pt, mo) in pts.iter().zip(motions) {
            let (x, y) = goal_after(gx, gy, mo);
            let v = self
                .goal_value(x, y, q)
                .unwrap_or_else(|| self.maneuver_value(x, y, p));
            acc = self.model.agg.fold(acc, pt.w, v);
        }
        self.coast_taus[q][t] + acc
    }

    /// Best action (tau, p) and the best one ending in another maneuver, at (d, b, q).
    ///
    /// The candidates are the table's stored best actions at the four grid nodes around
    /// the state, each with [`STORED_WINDOW`] coast samples either side, and starting any
    /// maneuver now, all valued exactly (`decide_stored`); a table without stored actions,
    /// or a state whose nodes have none, is searched (`decide_search`).
    pub fn decide(&self, d_m: f64, b_rad: f64, q: usize) -> Decision {
        self.decide_stored(d_m, b_rad, q)
            .unwrap_or_else(|| self.decide_search(d_m, b_rad, q))
    }

    /// The pruned search over every coast sample (the policy before node actions were
    /// stored, and the fallback of `decide`).
    pub fn decide_search(&self, d_m: f64, b_rad: f64, q: usize) -> Decision {
        self.decide_inner(d_m, b_rad, q, &[], &[])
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
        if not_now.is_empty() && banned.is_empty() {
            return self.decide(d_m, b_rad, q);
        }
        let d = self.decide_inner(d_m, b_rad, q, not_now, banned);
        if d.best.time_to_go_s.is_finite() {
            d
        } else {
            self.decide(d_m, b_rad, q)
        }
    }

    /// The decision among the stored node actions around (d, b) (see [`Policy::decide`]);
    /// None if the table has no actions there.
    fn decide_stored(&self, d_m: f64, b_rad: f64, q: usize) -> Option<Decision> {
        if !self.has_actions {
            return None;
        }
        let (s, c) = b_rad.sin_cos();
        let (gx, gy) = ((d_m * c) as f32, (d_m * s) as f32);
        if self.goal_value(gx, gy, q).is_some() {
            return Some(at_goal());
        }
        let grid = &self.table.header.grid;
        let slab = grid.slab();
        let acts = &self.table.actions[q * slab..(q + 1) * slab];
        let st = grid.stencil_for(self.model.stationary[q], gx, gy);
        // Distinct (maneuver position, coast sample) seeds; start-now is valued for all.
        let mut seeds = [(usize::MAX, 0usize); 4];
        let mut n_seeds = 0;
        for &node in &st.idx {
            let Some(a) = NodeAction::unpack(acts[node as usize]) else {
                continue;
            };
            // Every action seeds. Starting now is valued for every maneuver; a start-now
            // action still seeds the first coast samples (off the node, coasting a little
            // can be better).
            let seed = (a.maneuver_pos, a.coast_sample.unwrap_or(0));
            if !seeds[..n_seeds].contains(&seed) {
                seeds[n_seeds] = seed;
                n_seeds += 1;
            }
        }
        if n_seeds == 0 {
            return None; // no node around the state has an action
        }
        let out = &self.model.outgoing[q];
        let np = out.len();
        let mut mine = [(0.0f32, f32::INFINITY); MAX_QUERY_MANEUVERS];
        let allowed = [true; MAX_QUERY_MANEUVERS];
        for (pi, &p) in out.iter().enumerate() {
            mine[pi].1 = self.maneuver_value(gx, gy, p);
        }
        let taus = &self.coast_taus[q];
        if taus.is_empty() {
            n_seeds = 0; // a trim that does not move: starting now is the only action
        }
        // Around each seed, a local search in tau: the window, then outward while the best
        // sample is within the window of its edge (off the node, the best coast can drift).
        let n = taus.len();
        for &(pi, t0) in &seeds[..n_seeds] {
            let value = |t: usize| self.coast_value(gx, gy, q, t, out[pi]);
            let (lo, hi) = (
                t0.saturating_sub(STORED_WINDOW),
                (t0 + STORED_WINDOW).min(n - 1),
            );
            let (mut best_t, mut best_v) = (t0, f32::INFINITY);
            for t in lo..=hi {
                let v = value(t);
                if v < best_v {
                    (best_t, best_v) = (t, v);
                }
            }
            let mut t = hi + 1;
            while t < n && t - best_t <= STORED_WINDOW && taus[t] < best_v {
                let v = value(t);
                if v < best_v {
                    (best_t, best_v) = (t, v);
                }
                t += 1;
            }
            let mut t = lo;
            while t > 0 && best_t - (t - 1) <= STORED_WINDOW {
                t -= 1;
                let v = value(t);
                if v < best_v {
                    (best_t, best_v) = (t, v);
                }
            }
            if best_v < mine[pi].1 {
                mine[pi] = (taus[best_t], best_v);
            }
        }
        let d = decision_from(out, &mine[..np], &allowed);
        d.best.time_to_go_s.is_finite().then_some(d)
    }

    /// The search of [`Policy::decide`] over every (tau, p), exact and without pruning:
    /// the reference the pruned query is tested and benchmarked against.
    pub fn decide_exhaustive(&self, d_m: f64, b_rad: f64, q: usize) -> Decision {
        self.decide_all(d_m, b_rad, q, &[], &[])
    }

    /// Pruned search in two passes. "Start now" is valued exactly for every maneuver. The
    /// first pass scans the coast samples with the solver's own backup (M_p interpolated
    /// at the coast end points), skipping exactly a sample whose distance bound or whose
    /// interpolated minimum over p cannot beat the runner-up, and keeps each maneuver's
    /// [`CANDIDATES`] best samples; the second values those exactly, as the exhaustive
    /// search does. Coasting stops once tau plus the cheapest maneuver cannot beat the
    /// runner-up.
    // Index loops: several stack arrays share one index.
    #[allow(clippy::needless_range_loop)]
    fn decide_inner(
        &self,
        d_m: f64,
        b_rad: f64,
        q: usize,
        not_now: &[usize],
        banned: &[usize],
    ) -> Decision {
        let out = &self.model.outgoing[q];
        let np = out.len();
        let ni = self.model.trim_points[q].len();
        if ni > MAX_POINTS {
            return self.decide_all(d_m, b_rad, q, not_now, banned);
        }
        let (s, c) = b_rad.sin_cos();
        let (gx, gy) = ((d_m * c) as f32, (d_m * s) as f32);
        if self.goal_value(gx, gy, q).is_some() {
            return at_goal();
        }
        let agg = self.model.agg;
        let grid = &self.table.header.grid;
        let stationary = self.model.stationary[q];
        let radius = grid.radius_m as f32;
        // Per maneuver: its best exact (tau, value), and its best first-pass values.
        let mut mine = [(0.0f32, f32::INFINITY); MAX_QUERY_MANEUVERS];
        let mut scan = [f32::INFINITY; MAX_QUERY_MANEUVERS];
        let mut cands = [[(f32::INFINITY, 0u32); CANDIDATES]; MAX_QUERY_MANEUVERS];
        let mut allowed = [false; MAX_QUERY_MANEUVERS];
        for (pi, &p) in out.iter().enumerate() {
            allowed[pi] = !banned.contains(&p);
            if allowed[pi] && !not_now.contains(&p) {
                mine[pi].1 = self.maneuver_value(gx, gy, p);
                scan[pi] = mine[pi].1;
            }
        }
        let (mvals, mmins) = (&self.m_values[q], &self.m_mins[q]);
        let weights = &self.model.trim_points[q];
        let motions = &self.coast_motions[q];
        let mut stencils = [crate::grid::Stencil::default(); MAX_POINTS];
        let mut ends = [(0.0f32, 0.0f32); MAX_POINTS];
        let mut goals = [None; MAX_POINTS];
        let mut tmp = [0.0f32; MAX_QUERY_MANEUVERS];
        let mut acc = [0.0f32; MAX_QUERY_MANEUVERS];
        for (t, &tau) in self.coast_taus[q].iter().enumerate() {
            let (_, b2) = two_smallest(&scan[..np]);
            if tau + self.min_cost_s[q] >= b2 {
                break; // coasting longer cannot beat the runner-up
            }
            // Exact bound first: no primitive makes good more than the speed bound. A coast
            // end in the goal set (a pass-through goal's circle) is worth its goal value.
            let mut lb = agg.init();
            for i in 0..ni {
                let (x, y) = goal_after(gx, gy, &motions[t * ni + i]);
                ends[i] = (x, y);
                goals[i] = self.goal_value(x, y, q);
                let reach_s = ((x * x + y * y).sqrt() - radius) * self.inv_speed;
                let v = goals[i].unwrap_or(reach_s.max(self.min_cost_s[q]));
                lb = agg.fold(lb, weights[i].w, v);
            }
            if tau + lb >= b2 {
                continue;
            }
            let mut lb = agg.init();
            for i in 0..ni {
                let (x, y) = ends[i];
                stencils[i] = grid.stencil_for(stationary, x, y);
                let v = goals[i].unwrap_or_else(|| stencils[i].apply(mmins));
                lb = agg.fold(lb, weights[i].w, v);
            }
            if tau + lb >= b2 {
                continue;
            }
            acc[..np].fill(agg.init());
            for i in 0..ni {
                match goals[i] {
                    Some(g) => tmp[..np].fill(g),
                    None => stencils[i].apply_interleaved(mvals, np, &mut tmp),
                }
                for pi in 0..np {
                    acc[pi] = agg.fold(acc[pi], weights[i].w, tmp[pi]);
                }
            }
            for pi in 0..np {
                let v = tau + acc[pi];
                // Worth an exact look: could matter (below the runner-up) and among the
                // maneuver's best samples so far.
                if !allowed[pi] || v >= b2 || v >= cands[pi][CANDIDATES - 1].0 {
                    continue;
                }
                scan[pi] = scan[pi].min(v);
                insert_candidate(&mut cands[pi], (v, t as u32));
            }
        }
        for pi in 0..np {
            for &(v, t) in &cands[pi] {
                if !v.is_finite() {
                    break;
                }
                let t = t as usize;
                let v = self.coast_value(gx, gy, q, t, out[pi]);
                if v < mine[pi].1 {
                    mine[pi] = (self.coast_taus[q][t], v);
                }
            }
        }
        decision_from(out, &mine[..np], &allowed)
    }

    fn decide_all(
        &self,
        d_m: f64,
        b_rad: f64,
        q: usize,
        not_now: &[usize],
        banned: &[usize],
    ) -> Decision {
        let (s, c) = b_rad.sin_cos();
        let (gx, gy) = ((d_m * c) as f32, (d_m * s) as f32);
        if self.goal_value(gx, gy, q).is_some() {
            return at_goal();
        }
        let out = &self.model.outgoing[q];
        let mut mine = [(0.0f32, f32::INFINITY); MAX_QUERY_MANEUVERS];
        let mut allowed = [false; MAX_QUERY_MANEUVERS];
        for (pi, &p) in out.iter().enumerate() {
            allowed[pi] = !banned.contains(&p);
            if !allowed[pi] {
                continue;
            }
            if !not_now.contains(&p) {
                mine[pi].1 = self.maneuver_value(gx, gy, p);
            }
            for (k, &tau) in self.coast_taus[q].iter().enumerate() {
                if tau >= mine[pi].1 {
                    break; // coasting longer than the best value cannot win
                }
                let v = self.coast_value(gx, gy, q, k, p);
                if v < mine[pi].1 {
                    mine[pi] = (tau, v);
                }
            }
        }
        decision_from(out, &mine[..out.len()], &allowed)
    }

    /// The nominal motion of coasting `tau_s` in trim position q.
    pub fn coast_motion(&self, lib: &Library, q: usize, tau_s: f64) -> Motion {
        self.model.mean_trim(lib, q).coast(tau_s)
    }
}

fn at_goal() -> Decision {
    Decision {
        best: Choice {
            coast_s: 0.0,
            maneuver: usize::MAX,
            time_to_go_s: 0.0,
        },
        runner_up: None,
        at_goal: true,
    }
}

/// Keeps the smallest values, sorted.
#[inline]
fn insert_candidate(c: &mut [(f32, u32); CANDIDATES], x: (f32, u32)) {
    let mut x = x;
    for slot in c.iter_mut() {
        if x.0 < slot.0 {
            std::mem::swap(slot, &mut x);
        }
    }
}

/// The smallest and second smallest values of per-maneuver bests.
#[inline]
fn two_smallest(values: &[f32]) -> (f32, f32) {
    let (mut a, mut b) = (f32::INFINITY, f32::INFINITY);
    for &v in values {
        if v < a {
            (a, b) = (v, a);
        } else if v < b {
            b = v;
        }
    }
    (a, b)
}

/// Best and runner-up from per-maneuver bests (ties: the earlier maneuver), as the
/// exhaustive search picks them.
fn decision_from(out: &[usize], mine: &[(f32, f32)], allowed: &[bool]) -> Decision {
    let mut best: Option<(f32, usize, f32)> = None;
    let mut second: Option<(f32, usize, f32)> = None;
    for (pi, &(tau, v)) in mine.iter().enumerate() {
        if !allowed[pi] {
            continue;
        }
        let cand = (tau, out[pi], v);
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
    Decision {
        best: best.map(to_choice).unwrap_or(Choice {
            coast_s: 0.0,
            maneuver: usize::MAX,
            time_to_go_s: f64::INFINITY,
        }),
        runner_up: second.map(to_choice),
        at_goal: false,
    }
}

fn finite_or_inf(v: f32) -> f64 {
    if v > UNREACHABLE_ABOVE {
        f64::INFINITY
    } else {
        v as f64
    }
}
