//! The solver's M_p tables: per trim, every maneuver's value from each node (Eq. 15's inner
//! term), the pruning bounds the backup reads from them, and the values a policy
//! evaluation needs.

use super::*;

/// The row bound of an end point between two distance rows whose smallest M is `rm`:
/// BIG when every M value around it is unreachable; nothing (0) while some are still
/// shrinking from BIG (see the convergence note: the skip must not drop them); else `rm`
/// less a few float roundings.
#[inline(always)]
pub(super) fn row_term(rm: f32) -> f32 {
    if rm >= BIG_S {
        BIG_S
    } else if rm < UNREACHABLE_ABOVE {
        rm * ROW_BOUND_SHRINK
    } else {
        0.0
    }
}

/// Per trim: the M_p tables (interleaved per node), which distance rows hold any value
/// below BIG, and the per-node minimum over p (the pruning bound).
pub(super) struct MTables {
    pub(super) values: Vec<f32>,
    /// Per distance row, the smallest of `mins` (BIG: nothing reachable in the row).
    pub(super) row_mins: Vec<f32>,
    /// Per distance row k, the smallest row term [`Sweeper::coast_bound`] can give an end
    /// point in row k or beyond (suffix minimum; see [`row_term`]).
    pub(super) row_floors: Vec<f32>,
    /// Per distance row k (k and k + 1 blended) and bearing sector: the row term of the
    /// smallest of `mins` over the sector's columns (`sectors::Sectors::fill_mins`), or
    /// the row's where that is not reachable.
    pub(super) sector_terms: Vec<f32>,
    pub(super) mins: Vec<f32>,
    /// Per node and maneuver (interleaved as `values`): whether a policy evaluation reads
    /// it under the actions of the last backup ([`Sweeper::mark_needed`]).
    pub(super) needed: Vec<AtomicBool>,
    /// The largest decrease of any M value since the trim's last backup (summed over the
    /// re-makes), s: a backup skips a node whose gap is larger ([`Sweeper::backup`]).
    pub(super) decrease_s: f32,
}

impl MTables {
    /// Nothing reachable yet: every value BIG, nothing flagged.
    pub(super) fn new(slab: usize, n_d: usize, maneuvers: usize) -> MTables {
        MTables {
            values: vec![BIG_S; slab * maneuvers],
            row_mins: vec![BIG_S; n_d],
            row_floors: vec![BIG_S; n_d],
            sector_terms: vec![BIG_S; (n_d - 1) * SECTORS],
            mins: vec![BIG_S; slab],
            needed: (0..slab * maneuvers)
                .map(|_| AtomicBool::new(false))
                .collect(),
            decrease_s: BIG_S,
        }
    }
}

impl Sweeper<'_> {
    /// Phase A: M_p for the maneuvers leaving q, from the current J.
    pub(super) fn update_m(&self, q: usize, j: &[f32], m: &mut MTables) {
        let np = self.work[q].maneuvers.len();
        if np == 0 {
            return;
        }
        let nb = self.grid.n_bearing;
        m.decrease_s += self.remake_m(q, j, &mut m.values, None);
        // Bilinear weights are >= 0 and the aggregations are monotone, so AGG_i
        // interp(min_p M_p) <= AGG_i interp(M_p) for every p, also in floats (each
        // rounding is monotone in its operands): a coast sample whose bound is not below
        // the best so far is skipped exactly, for one scalar stencil per trim point
        // instead of an np-wide one.
        for (mn, ms) in m.mins.iter_mut().zip(m.values.chunks_exact(np)) {
            *mn = ms.iter().copied().fold(BIG_S, f32::min);
        }
        for (rm, row) in m.row_mins.iter_mut().zip(m.mins.chunks_exact(nb)) {
            *rm = row.iter().copied().fold(BIG_S, f32::min);
        }
        // Rows past `last_row` are never a coast end's k0 (it is clamped there).
        let mut floor = BIG_S;
        for k in (0..=self.last_row).rev() {
            floor = floor.min(row_term(m.row_mins[k].min(m.row_mins[k + 1])));
            m.row_floors[k] = floor;
        }
        // A sector's own minimum where it is reachable; else the row's term, as before
        // sectors (so that values still at or near BIG are skipped exactly as then, and
        // the tables stay bit-identical).
        let row_mins = &m.row_mins;
        let term = |v: f32, k: usize| {
            if v < UNREACHABLE_ABOVE {
                row_term(v)
            } else {
                row_term(row_mins[k].min(row_mins[k + 1]))
            }
        };
        self.sectors
            .fill_mins(&m.mins, nb, self.last_row, term, &mut m.sector_terms);
    }

    /// Flags the M values a policy evaluation of trim q reads under the recorded actions
    /// `aq` ([`Self::evaluate`]): a node's own for a maneuver at once, the stencil nodes of
    /// its coast ends for a coast. Between two backups the actions do not change, so the
    /// evaluations re-make only these ([`Self::update_m_needed`]).
    pub(super) fn mark_needed(&self, q: usize, m: &MTables, aq: &[u32]) {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        m.needed
            .par_iter()
            .for_each(|f| f.store(false, Ordering::Relaxed));
        let stationary = self.model.stationary[q];
        let ni = w.coast.weights.len();
        let flag = |i: usize| m.needed[i].store(true, Ordering::Relaxed);
        aq.par_iter().enumerate().for_each(|(node, &packed)| {
            let Some(a) = NodeAction::unpack(packed) else {
                return;
            };
            let pi = a.maneuver_pos;
            match a.coast_sample {
                None => flag(node * np + pi),
                Some(t) => {
                    let (gx, gy) = self.node_xy[node];
                    for i in 0..ni {
                        let (x, y) = goal_after(gx, gy, &w.coast.motions[t * ni + i]);
                        if self
                            .model
                            .goal_value(&self.grid, self.terminal, q, x, y)
                            .is_none()
                        {
                            for &c in &self.grid.stencil_for(stationary, x, y).idx {
                                flag(c as usize * np + pi);
                            }
                        }
                    }
                }
            }
        });
    }

    /// As [`Self::update_m`], for the flagged M values only ([`Self::mark_needed`]); the
    /// others and the pruning bounds are left as they are: the next backup's
    /// [`Self::update_m`] re-makes them all first. Re-making every M value for each
    /// evaluation was a fifth of a build. Measured (`cost-tables build`, 2 cores, the
    /// binaries before and after in turn, twice; tables bit-identical): envelope robust
    /// 17.9-18.2 s -> 13.8-13.9 s, ardupilot-heli robust 7.8-8.8 s -> 6.6-7.6 s, nominal
    /// 4.5-4.7 s -> 2.8-3.8 s; the paper library's small robust table 3.8 s -> 4.0 s.
    pub(super) fn update_m_needed(&self, q: usize, j: &[f32], m: &mut MTables) {
        m.decrease_s += self.remake_m(q, j, &mut m.values, Some(&m.needed));
    }

    /// The M values of the maneuvers leaving q from the current J, every one or (with
    /// `needed`) the flagged ones; returns the largest decrease of one.
    fn remake_m(
        &self,
        q: usize,
        j: &[f32],
        values: &mut [f32],
        needed: Option<&[AtomicBool]>,
    ) -> f32 {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        if np == 0 {
            return 0.0;
        }
        let nb = self.grid.n_bearing;
        values
            .par_chunks_mut(nb * np)
            .enumerate()
            .map(|(k, row)| {
                let mut decrease = 0.0f32;
                for b in 0..nb {
                    let node = k * nb + b;
                    let (gx, gy) = self.node_xy[node];
                    for (pi, &p) in w.maneuvers.iter().enumerate() {
                        if needed.is_some_and(|n| !n[node * np + pi].load(Ordering::Relaxed)) {
                            continue;
                        }
                        let v = self
                            .model
                            .maneuver_value(&self.grid, self.terminal, j, gx, gy, p)
                            .min(BIG_S);
                        let slot = &mut row[b * np + pi];
                        decrease = decrease.max(*slot - v);
                        *slot = v;
                    }
                }
                decrease
            })
            .reduce(|| 0.0, f32::max)
    }
}
