//! One node's coast samples in a backup: the exact bounds that skip a sample
//! ([`Sweeper::coast_bound`], [`Sweeper::coast_floor`]), the valuation of the samples
//! that pass ([`Sweeper::coast_value`]) and the scan over them ([`Sweeper::scan_coasts`]).

use super::*;

/// A backup's per-node working arrays (on the stack: the inner loop allocates nothing).
pub(super) struct Scratch {
    acc: [f32; MAX_MANEUVERS_PER_TRIM],
    tmp: [f32; MAX_MANEUVERS_PER_TRIM],
    ends: [(f32, f32); MAX_TRIM_POINTS],
    stencils: [Stencil; MAX_TRIM_POINTS],
    goals: [Option<f32>; MAX_TRIM_POINTS],
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            acc: [0.0; MAX_MANEUVERS_PER_TRIM],
            tmp: [0.0; MAX_MANEUVERS_PER_TRIM],
            ends: [(0.0, 0.0); MAX_TRIM_POINTS],
            stencils: [Stencil::default(); MAX_TRIM_POINTS],
            goals: [None; MAX_TRIM_POINTS],
        }
    }
}

/// What [`Sweeper::coast_bound`] found for one coast sample.
pub(super) enum Coast {
    /// Its bound is below the best so far: value its maneuvers.
    Value,
    /// It cannot improve on the best so far: a lower bound on its value.
    Skip(f32),
    /// Neither it nor any later sample of the coast can: a lower bound on their values.
    Stop(f32),
}

/// A backup's best action so far, and the smallest value or bound of the coast
/// candidates it beat or that did not beat it (`second`; the margin that lets a later
/// backup skip the node's scan, see [`Sweeper::backup`]).
pub(super) struct Best {
    pub(super) value: f32,
    pub(super) action: u32,
    /// Whether `value` is a coast candidate's (not the node's old value or a maneuver
    /// started at once, which a skipped node still checks).
    pub(super) from_coast: bool,
    pub(super) second: f32,
}

impl Best {
    #[inline(always)]
    fn offer_coast(&mut self, v: f32, action: u32) {
        if v < self.value {
            if self.from_coast {
                self.second = self.second.min(self.value);
            }
            (self.value, self.action, self.from_coast) = (v, action, true);
        } else {
            self.second = self.second.min(v);
        }
    }
}

impl Sweeper<'_> {
    /// The lower bound of coast sample `t` from the node at goal position (gx, gy), tau
    /// included, when it is below `best`. Two exact bounds, cheapest first: per trim point
    /// the distance bound and the smallest M of the two distance rows the end falls
    /// between, within its bearing sector (`sectors`); then the interpolated minimum over
    /// p of M_p. Fills `ends`, `goals` and `stencils` for [`Self::coast_value`].
    ///
    /// [`Coast::Stop`]: the distance part alone is not below `best`, and it never
    /// decreases along a coast, so no later sample can improve either: with s_i the speed
    /// of trim point i, at most `1 / 1.01` of the speed bound v (`Model::speed_bound`),
    /// tau + AGG_i max((d_i - radius) / v, c) grows by at least (1 - 1 / 1.01) dtau per
    /// sample. Not used for a stationary trim, whose lookups move to the far side of the
    /// radius (`GridSpec::same_side_m`), nor at an end in the goal set.
    ///
    /// The points are folded in order (the nominal one first), and the sample is decided
    /// as soon as the points so far, with the smallest action cost for each point left
    /// (`TrimWork::rest_s`), reach `best`.
    ///
    /// Measured (`cost-tables build`, 2 cores, the binaries before and after in turn;
    /// tables bit-identical): the sectors and the stop, envelope robust 14.7 -> 13.7 s,
    /// ardupilot-heli robust 7.0 -> 5.1 s; the early decision, envelope robust 8.3 ->
    /// 7.2-7.6 s, the others within the noise (one point: nominal tables).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn coast_bound(
        &self,
        q: usize,
        m: &MTables,
        (gx, gy): (f32, f32),
        t: usize,
        best: f32,
        scratch: &mut Scratch,
    ) -> Coast {
        let w = &self.work[q];
        let grid = &self.grid;
        let agg = self.model.agg;
        let stationary = self.model.stationary[q];
        let radius = grid.radius_m as f32;
        let ni = w.coast.weights.len();
        let tau = w.coast.taus[t];
        let mut lb = agg.init();
        let mut lb_dist = agg.init();
        for i in 0..ni {
            let (x, y) = goal_after(gx, gy, &w.coast.motions[t * ni + i]);
            scratch.ends[i] = (x, y);
            // A coast end in the goal set (a pass-through circle): its value.
            scratch.goals[i] = self.model.goal_value(grid, self.terminal, q, x, y);
            let mut d = (x * x + y * y).sqrt();
            if stationary {
                d = grid.same_side_m(d);
            }
            let k0 = ((d * self.inv_dd) as usize).min(self.last_row);
            // The distance part (at most an end's value in the goal set too: there
            // d <= radius and the terminal cost is at least the smallest action cost).
            let dist = ((d - radius) * self.inv_speed).max(w.min_cost_s);
            let lbi = if let Some(g) = scratch.goals[i] {
                g
            } else {
                // A stencil blends rows k0 and k0 + 1 with weights >= 0 summing to 1, and
                // adds the extension's time (>= 0).
                let row = match Sectors::of(x, y) {
                    Some(s) => m.sector_terms[k0 * SECTORS + s],
                    None => row_term(m.row_mins[k0].min(m.row_mins[k0 + 1])),
                };
                dist.max(row)
            };
            lb = agg.fold(lb, w.coast.weights[i], lbi);
            lb_dist = agg.fold(lb_dist, w.coast.weights[i], dist);
            // The points left are each at least the smallest action cost (less a margin
            // for the sums' rounding): decided once the points so far are enough.
            let rest = w.rest_s[i];
            let bound = tau + agg.fold(lb, 1.0, rest);
            if bound >= best {
                let stop = tau + agg.fold(lb_dist, 1.0, rest);
                return if !stationary && stop >= best {
                    Coast::Stop(stop)
                } else {
                    Coast::Skip(bound)
                };
            }
        }
        if lb >= UNREACHABLE_ABOVE {
            return Coast::Skip(tau + lb);
        }
        let mut lb = agg.init();
        for i in 0..ni {
            let (x, y) = scratch.ends[i];
            scratch.stencils[i] = grid.stencil_for(stationary, x, y);
            let v = scratch.goals[i].unwrap_or_else(|| scratch.stencils[i].apply(&m.mins));
            lb = agg.fold(lb, w.coast.weights[i], v);
        }
        if tau + lb < best {
            Coast::Value
        } else {
            Coast::Skip(tau + lb)
        }
    }

    /// A lower bound on `value - tau` of every coast sample from the node at goal position
    /// (gx, gy): per trim point, the distance bound at the coast's closest approach to the
    /// goal (`frame::closest_approach_m`: on a line, or on a circle), at least the
    /// smallest action cost, and, if no end can reach the goal set, at least the smallest
    /// row term of the rows from the closest approach's on (`MTables::row_floors`),
    /// aggregated. Every sample's own first bound in
    /// [`Self::coast_bound`] is at least this, and tau grows along the scan, so the scan
    /// stops once `tau + floor` reaches the best value: the samples left would all be
    /// skipped (the tables are bit-identical). Measured (`cost-tables build`, 2 cores, two
    /// runs each on a noisy machine): ardupilot-heli robust 13.4-13.9 s -> 11.7-12.9 s,
    /// nominal 5.7-5.8 s -> 4.7-5.7 s; envelope robust 23.9-29.5 s -> 23.8-24.5 s.
    #[inline]
    pub(super) fn coast_floor(&self, q: usize, m: &MTables, (gx, gy): (f32, f32)) -> f32 {
        let w = &self.work[q];
        let agg = self.model.agg;
        let radius = self.grid.radius_m;
        let stationary = self.model.stationary[q];
        let mut lb = agg.init();
        for (p, &wi) in self.model.trim_points[q].iter().zip(&w.coast.weights) {
            let d = closest_approach_m(f64::from(gx), f64::from(gy), p.u_m_s, p.v_m_s, p.r_rad_s)
                - CLOSEST_MARGIN_M;
            let mut lbi = ((d - radius) as f32 * self.inv_speed).max(w.min_cost_s);
            // No end reaches the goal set, and the rows an end falls between are at
            // or beyond the closest approach's (a stationary trim's lookups move rows).
            if d > radius && !stationary {
                let k0 = ((d as f32 * self.inv_dd) as usize).min(self.last_row);
                lbi = lbi.max(m.row_floors[k0]);
            }
            lb = agg.fold(lb, wi, lbi);
        }
        lb
    }

    /// Values every maneuver after coast sample `t` (from the stencils [`Self::coast_bound`]
    /// left in `scratch`) and keeps the best in (best, action).
    #[inline(always)]
    pub(super) fn coast_value(
        &self,
        q: usize,
        m: &MTables,
        t: usize,
        scratch: &mut Scratch,
        best: &mut Best,
    ) {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        let agg = self.model.agg;
        let ni = w.coast.weights.len();
        let tau = w.coast.taus[t];
        let Scratch {
            acc,
            tmp,
            goals,
            stencils,
            ..
        } = scratch;
        acc[..np].fill(agg.init());
        for i in 0..ni {
            match goals[i] {
                Some(g) => tmp[..np].fill(g),
                None => stencils[i].apply_interleaved(&m.values, np, tmp),
            }
            let wi = w.coast.weights[i];
            for (a, &v) in acc[..np].iter_mut().zip(&tmp[..np]) {
                *a = agg.fold(*a, wi, v);
            }
        }
        for (pi, &a) in acc[..np].iter().enumerate() {
            best.offer_coast(tau + a, pack_action(Some(t), pi));
        }
    }

    /// The value of coast sample `t` then maneuver position `pi` from `node` (as
    /// [`Self::coast_value`] values it, in the same order of operations).
    #[inline]
    pub(super) fn coast_action_value(
        &self,
        q: usize,
        m: &MTables,
        node: usize,
        t: usize,
        pi: usize,
    ) -> f32 {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        let agg = self.model.agg;
        let stationary = self.model.stationary[q];
        let ni = w.coast.weights.len();
        let (gx, gy) = self.node_xy[node];
        let mut acc = agg.init();
        for i in 0..ni {
            let (x, y) = goal_after(gx, gy, &w.coast.motions[t * ni + i]);
            let v = match self.model.goal_value(&self.grid, self.terminal, q, x, y) {
                Some(g) => g,
                None => self
                    .grid
                    .stencil_for(stationary, x, y)
                    .apply_strided(&m.values, np, pi),
            };
            acc = agg.fold(acc, w.coast.weights[i], v);
        }
        w.coast.taus[t] + acc
    }

    /// The coast samples of one node's backup, in order of duration, into `best`; returns
    /// the node's gap: by how much every coast candidate but the best is above the best
    /// (0 when the stride left samples unseen).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn scan_coasts(
        &self,
        q: usize,
        m: &MTables,
        node: usize,
        old: f32,
        stride: usize,
        best: &mut Best,
        scratch: &mut Scratch,
    ) -> f32 {
        let w = &self.work[q];
        let g = self.node_xy[node];
        let floor = if w.coast.taus.is_empty() {
            w.min_cost_s
        } else {
            self.coast_floor(q, m, g)
        };
        let stride = if old >= UNREACHABLE_ABOVE { stride } else { 1 };
        for (t, &tau) in w.coast.taus.iter().enumerate() {
            if tau + floor >= best.value {
                // Every sample from here on is at least tau + floor.
                best.second = best.second.min(tau + floor);
                break;
            }
            if (t + 1) % stride != 0 {
                continue;
            }
            match self.coast_bound(q, m, g, t, best.value, scratch) {
                Coast::Value => self.coast_value(q, m, t, scratch, best),
                Coast::Skip(lb) => best.second = best.second.min(lb),
                Coast::Stop(lb) => {
                    best.second = best.second.min(lb);
                    break;
                }
            }
        }
        if stride > 1 {
            0.0
        } else {
            best.second - best.value
        }
    }
}
