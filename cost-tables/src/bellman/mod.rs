//! Offline value iteration for the minimum-time problem of the maneuver automaton:
//! nominal (Eq. 7) and robust (Eq. 15) in one code path.
//!
//! Actions are the paper's hybrid controls (tau, p): coast tau >= 0 in the current trim q,
//! then run maneuver p with from(p) = q. With perturbation points i of the trim and j of
//! the maneuver (see `automaton::perturbation`):
//!
//! ```text
//! J(s, q) = min_{tau, p} AGG_i [ tau + M_p(c_i(s, tau)) ]                   (Eq. 15)
//! M_p(s') = AGG_j [ T_p + j eps_T + J(m_j(s'), to(p)) ]
//! J(s, hover) = 0 for d <= radius
//! ```
//!
//! Lookups into a stationary trim (hover, turns on the spot) blend only grid nodes on the
//! query's side of the target radius (`GridSpec::stencil_xy_same_side`), as the online
//! policy does: there J jumps at the radius, and blending across it made the states just
//! outside the target look nearly free.
//!
//! which is Eq. 15 rewritten with the separable weights alpha_ij = a_i b_j (for the
//! worst case, max_ij = max_i max_j). The trim perturbation persists over the whole coast
//! (Eq. 8): c_i(s, tau) is coasting tau in the perturbed trim i. M_p is kept on the grid,
//! one table per maneuver, and interpolated at the coast endpoints.
//!
//! Coasting durations: tau in {0, dtau, 2 dtau, ...} up to one full turn (turning trims)
//! or twice the grid range (straight trims), capped by `max_coast_s`, with dtau chosen
//! so that one step moves `coast_cells_per_step` grid cells (distance step or bearing
//! step, whichever is crossed first). A trim that does not move (hover) does not coast.
//!
//! Sweeps are block Gauss-Seidel over trims in a fixed order (trims fewest maneuvers away
//! from hover first, hover last), each trim updated Jacobi-style: its M_p tables from the
//! current J, then its J nodes in parallel. After each full sweep (a Bellman backup of
//! every node, which records each node's best action), up to `EVALUATIONS_PER_SWEEP`
//! policy evaluations re-value every node with its recorded action only (modified policy
//! iteration, Puterman 1994 ch. 6.5): a few stencils per node instead of the search over
//! all (tau, p), and they contract the robust retry loops (J = c + w J, which the backups
//! alone shrink by only w per sweep). Two exact prunings keep the search cheap: a distance
//! bound, and the interpolated minimum over p of M_p (see `Sweeper::update_m`).
//! Measured (`cost-tables bench`, 2 cores): default robust table 9.96 s -> 4.5 s, 16 -> 8
//! full sweeps, values within 2.3e-4 s of the previous solver's.
//! The first-level bound also takes the smallest M of the two distance rows a coast end
//! falls between (see [`Sweeper::coast_bound`]): the envelope library's robust table (`cost-tables build --library
//! envelope --policy robust`, 2 cores) 50.3 s -> 44.0 s, the same 8 sweeps. A pass-through
//! table starts from the hover table ([`solve_from`]): 1.2-1.5x faster, values within
//! 1e-5 s. A trim's backup never reads its own J (every
//! maneuver changes trim), so nodes are independent within a block, the order is fixed,
//! and the residual is a max: the output is bit-identical for any thread count. The inner
//! loop works on stack arrays and allocates nothing.
//!
//! Convergence: start from J = BIG outside the goal (the iteration then decreases
//! monotonically), stop when no node still above the reachability threshold decreased and
//! max |J_new - J_old| over reachable nodes < `tolerance_s`. A node whose robust backup
//! refers to itself through the perturbed ends that miss the goal (J = c + w J, w < 1: the
//! expected time of "try, and with weight w start over") decreases from BIG geometrically
//! and turns finite after a few sweeps; stopping when no node *crossed* the threshold
//! would end the iteration before that.

use std::time::Instant;

use automaton::frame::{closest_approach_m, goal_after, RigidF32};
use automaton::grid::{GridSpec, Stencil, BIG_S, UNREACHABLE_ABOVE};
use automaton::model::Model;
use automaton::table::{
    hex, Convergence, CostTable, NodeAction, SolverSettings, TableHeader, Terminal, NO_ACTION,
};
use automaton::{Library, PolicySpec};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

mod coast;
mod m_tables;
mod sectors;
use coast::{Best, Scratch};
use m_tables::{row_term, MTables};
use sectors::{Sectors, SECTORS};

/// Most maneuvers that may leave one trim (stack arrays in the inner loop): as many as the
/// online policy handles, so every table built can be flown.
pub const MAX_MANEUVERS_PER_TRIM: usize = automaton::policy::MAX_QUERY_MANEUVERS;
/// Most perturbation points of one trim (7 for the `axes` expectation).
const MAX_TRIM_POINTS: usize = 8;
/// Policy evaluations after each full sweep, at most (fewer once they stop changing J).
const EVALUATIONS_PER_SWEEP: u32 = 4;
/// The first sweeps, in which a node not yet reachable scans only every
/// `COARSE_STRIDE`-th coast sample (see [`Sweeper::backup`]).
const COARSE_SWEEPS: u32 = 2;
const COARSE_STRIDE: usize = 8;
/// A node's scan is skipped when its gap exceeds the M tables' decrease by this much
/// (absolute, s, and relative to the value): the values' f32 roundings.
const GAP_MARGIN_S: f32 = 1e-4;
const GAP_MARGIN_REL: f32 = 1e-5;
/// The row-minimum bound, shrunk by a few float roundings: the bilinear weights of a
/// stencil sum to 1 only up to rounding.
const ROW_BOUND_SHRINK: f32 = 1.0 - 8.0 * f32::EPSILON;
/// Taken off the closest approach of a coast ([`Sweeper::coast_floor`]), m: the samples'
/// f32 distances round around the exact one.
const CLOSEST_MARGIN_M: f64 = 1e-4;

#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error(
        "trim {trim}: {count} maneuvers leave it; at most {MAX_MANEUVERS_PER_TRIM} are supported"
    )]
    TooManyManeuvers { trim: u32, count: usize },
    #[error("invalid policy: {0}")]
    Policy(String),
    #[error("invalid grid: {0}")]
    Grid(String),
}

/// Figures of one build.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Stats {
    pub states: u64,
    /// Full sweeps (Bellman backups of every node).
    pub sweeps: u32,
    /// Policy-evaluation sweeps between them (modified policy iteration).
    pub evaluation_sweeps: u32,
    pub residual: f64,
    pub wall_s: f64,
    /// Node backups done (nodes x sweeps).
    pub backups: u64,
    pub backups_per_s: f64,
    pub converged: bool,
    pub unreachable_nodes: u64,
}

/// Coasting samples of one trim: durations and, per duration, the motion for each trim
/// perturbation point (duration-major).
struct CoastSamples {
    taus: Vec<f32>,
    motions: Vec<RigidF32>,
    weights: Vec<f32>,
}

/// Per-trim preparation: its maneuvers (positions), the interleaved M buffer, coasting.
struct TrimWork {
    maneuvers: Vec<usize>,
    coast: CoastSamples,
    /// Smallest time cost of any point of any maneuver leaving the trim (pruning bound).
    min_cost_s: f32,
    /// Per trim point i, a lower bound on the points after it: their weights times
    /// `min_cost_s`, less 0.1 % for the sums' rounding (folded with weight 1: added to a
    /// mean, and below the max so far in the worst case, where every point is at least
    /// `min_cost_s`), for [`Sweeper::coast_bound`]'s early decision.
    rest_s: [f32; MAX_TRIM_POINTS],
}

fn coast_samples(
    model: &Model,
    q: usize,
    lib: &Library,
    grid: &GridSpec,
    s: &SolverSettings,
) -> CoastSamples {
    let pts = &model.trim_points[q];
    let weights = pts.iter().map(|p| p.w).collect();
    if !model.moves[q] {
        return CoastSamples {
            taus: Vec::new(),
            motions: Vec::new(),
            weights,
        };
    }
    let tau_list = model.coast_taus(lib, q, grid, s);
    let n = tau_list.len();
    let mut taus = Vec::with_capacity(n);
    let mut motions = Vec::with_capacity(n * pts.len());
    for &tau in &tau_list {
        taus.push(tau as f32);
        for p in pts {
            motions.push(RigidF32::from(p.coast(tau)));
        }
    }
    CoastSamples {
        taus,
        motions,
        weights,
    }
}

/// Trims in update order: by number of maneuvers needed to reach hover (fewest first),
/// hover last, ties in library order.
pub(crate) fn update_order(lib: &Library) -> Vec<usize> {
    let n = lib.trims.len();
    let mut hops = vec![usize::MAX; n];
    hops[lib.hover] = 0;
    for _ in 0..n {
        for p in 0..lib.maneuvers.len() {
            let (f, t) = (lib.from_of(p), lib.to_of(p));
            if hops[t] != usize::MAX && hops[t] + 1 < hops[f] {
                hops[f] = hops[t] + 1;
            }
        }
    }
    let mut order: Vec<usize> = (0..n).filter(|&q| q != lib.hover).collect();
    order.sort_by_key(|&q| hops[q]);
    order.push(lib.hover);
    order
}

/// Runs the value iteration. Call inside a rayon pool to choose the thread count.
/// `progress(sweep, residual_s)` is called after every sweep.
pub fn solve(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<(CostTable, Stats), SolveError> {
    solve_with_terminal(lib, grid, policy, settings, None, progress)
}

/// [`solve`] for a pass-through goal: entering the target circle in any trim ends the leg
/// at the terminal's cost (see `automaton::table::Terminal`); None: hover in the circle.
pub fn solve_with_terminal(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    terminal: Option<Terminal>,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<(CostTable, Stats), SolveError> {
    solve_from(lib, grid, policy, settings, terminal, None, progress)
}

/// [`solve_with_terminal`] from a warm start: `upper` holds, per node, a value known to be
/// at least the solution's (e.g. the time of some policy that reaches the goal, see
/// `passthrough::upper_bound_from_hover`). The iteration decreases monotonically from any
/// such bound to the same fixed point as from +inf; from a finite bound every node is
/// reachable from the first sweep, so the pruning works at once, and the sweeps that
/// carry "not reachable yet" from the goal outward are not needed.
pub fn solve_from(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    terminal: Option<Terminal>,
    upper: Option<&[f32]>,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<(CostTable, Stats), SolveError> {
    if let Some(u) = upper {
        if u.len() != grid.len() || u.iter().any(|v| !(*v >= 0.0)) {
            return Err(SolveError::Grid(format!(
                "warm start: {} values, want {} that are >= 0",
                u.len(),
                grid.len()
            )));
        }
    }
    policy.validate().map_err(SolveError::Policy)?;
    if let Some(t) = &terminal {
        if t.values_s.len() != grid.n_bearing * lib.trims.len()
            || t.values_s.iter().any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(SolveError::Grid(format!(
                "terminal cost: {} values, want {} finite and >= 0",
                t.values_s.len(),
                grid.n_bearing * lib.trims.len()
            )));
        }
    }
    if grid.n_d < 2
        || grid.n_bearing < 4
        || !(grid.dd_m > 0.0)
        || !(grid.radius_m >= 0.0)
        || grid.n_trims != lib.trims.len()
    {
        return Err(SolveError::Grid(format!("{grid:?}")));
    }
    let start = Instant::now();
    let (values, actions, mut stats) = iterate(
        lib,
        grid,
        policy,
        settings,
        terminal.as_ref(),
        upper,
        progress,
    )?;
    stats.wall_s = start.elapsed().as_secs_f64();
    stats.backups_per_s = stats.backups as f64 / stats.wall_s.max(1e-9);
    let header = TableHeader {
        library_name: lib.meta.name.clone(),
        library_hash: hex(&lib.content_hash()),
        trim_ids: lib.trims.iter().map(|t| t.id).collect(),
        grid,
        policy,
        solver: settings,
        convergence: Convergence {
            sweeps: stats.sweeps,
            residual_s: stats.residual,
            converged: stats.converged,
            unreachable_nodes: stats.unreachable_nodes,
        },
        terminal,
    };
    Ok((
        CostTable {
            header,
            values,
            actions,
        },
        stats,
    ))
}

/// A node's best action, packed as the table stores it ([`NodeAction`]); `NO_ACTION`
/// until the node first improves from BIG.
#[inline]
fn pack_action(coast_sample: Option<usize>, pi: usize) -> u32 {
    NodeAction {
        coast_sample,
        maneuver_pos: pi,
    }
    .pack()
}

/// Everything a sweep reads that does not change between sweeps.
struct Sweeper<'a> {
    model: &'a Model,
    grid: GridSpec,
    work: &'a [TrimWork],
    /// Goal position of every node of a slab in the body frame.
    node_xy: Vec<(f32, f32)>,
    goal_rows: usize,
    last_row: usize,
    inv_dd: f32,
    inv_speed: f32,
    sectors: Sectors,
    hover: usize,
    terminal: Option<&'a Terminal>,
}

impl Sweeper<'_> {
    /// Phase B, the Bellman backup: J_q from M_q (coast tau, then maneuver), in place
    /// (J_q is not read by its own backup: a maneuver always changes trim), recording each
    /// improved node's action. Returns (residual over reachable nodes, nodes improving
    /// while still above the reachability threshold).
    /// Coast samples are scanned in order of duration, until the duration alone is no
    /// better than the best value so far.
    ///
    /// With `stride` > 1 (the first [`COARSE_SWEEPS`] sweeps from J = +inf), a node not
    /// yet reachable scans only every `stride`-th coast sample. Its value stays an upper
    /// bound of the solution (it is still some action's value, and J only decreases),
    /// and the sweeps after them are exact backups, so the iteration reaches the same
    /// fixed point; convergence is only declared after an exact sweep. Those first
    /// sweeps did most of a cold build's work and little of its progress: every node
    /// still far above the reachability threshold scanned every sample and valued the
    /// ones that improved on values near BIG. Measured (`cost-tables build`, 2 cores):
    /// envelope robust 13.0 s -> 7.5 s with one sweep more (9), values and actions
    /// identical to the exact sweeps' (`examples/tablediff.rs`); the paper library's
    /// within 1.2e-4 s, the same actions.
    ///
    /// A node's coast scan is skipped when every coast candidate but its best was above
    /// the best by more than the M tables have come down since (`gq`, the gaps the scans
    /// leave, [`Sweeper::scan_coasts`]; `MTables::decrease_s`): a candidate's value is a
    /// weighted mean or max of M values plus constants, so it came down by no more, and
    /// only the recorded action is valued again. Exact (the tables are bit-identical);
    /// measured (`cost-tables build`, 2 cores, in turn): envelope robust 7.6 -> 6.9 s,
    /// ardupilot-heli robust 4.2 -> 3.5 s, envelope nominal 3.45 -> 3.0 s.
    fn backup(
        &self,
        q: usize,
        m: &MTables,
        (jq, aq, gq): (&mut [f32], &mut [u32], &mut [f32]),
        stride: usize,
    ) -> (f64, u64) {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        let nb = self.grid.n_bearing;
        let decrease = m.decrease_s;
        jq.par_chunks_mut(nb)
            .zip(aq.par_chunks_mut(nb))
            .zip(gq.par_chunks_mut(nb))
            .enumerate()
            .map(|(k, ((out, act), gaps))| {
                let mut res = 0.0f64;
                let mut newly = 0u64;
                if (q == self.hover || self.terminal.is_some()) && k < self.goal_rows {
                    return (res, newly);
                }
                let mut scratch = Scratch::default();
                for b in 0..nb {
                    let node = k * nb + b;
                    // From J = +inf the iteration decreases monotonically (also in floats:
                    // positive weights, monotone rounding), so the backup is <= the old
                    // value and candidates >= it can be skipped exactly.
                    let old = out[b];
                    let mut best = Best {
                        value: old,
                        action: NO_ACTION,
                        from_coast: false,
                        second: f32::INFINITY,
                    };
                    for (pi, &v) in m.values[node * np..(node + 1) * np].iter().enumerate() {
                        if v < best.value {
                            (best.value, best.action) = (v, pack_action(None, pi));
                        }
                    }
                    if gaps[b] > decrease + GAP_MARGIN_S + best.value * GAP_MARGIN_REL {
                        // Every other coast candidate is still above the best: only the
                        // recorded action can have come down.
                        if let Some(NodeAction {
                            coast_sample: Some(t),
                            maneuver_pos: pi,
                        }) = NodeAction::unpack(act[b])
                        {
                            let v = self.coast_action_value(q, m, node, t, pi);
                            if v < best.value {
                                (best.value, best.action) = (v, act[b]);
                            }
                        }
                        gaps[b] -= decrease;
                    } else {
                        gaps[b] =
                            self.scan_coasts(q, m, node, old, stride, &mut best, &mut scratch);
                    }
                    let v = best.value.min(BIG_S);
                    out[b] = v;
                    if best.action != NO_ACTION {
                        act[b] = best.action;
                    }
                    if old >= UNREACHABLE_ABOVE {
                        // Not reachable yet, but improving: a retry loop (J = c + w J, w < 1:
                        // some perturbed ends miss the goal and start over) shrinks from BIG
                        // geometrically before it turns finite.
                        if v < old {
                            newly += 1;
                        }
                    } else {
                        res = res.max((old - v).abs() as f64);
                    }
                }
                (res, newly)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0.max(b.0), a.1 + b.1))
    }

    /// Policy evaluation (modified policy iteration): J_q from M_q with every node's
    /// recorded action instead of the minimum over all actions, a few stencils per node.
    /// Starting from values the backups made (J >= T J), min(J, T_mu J) keeps decreasing
    /// monotonically towards the fixed point from above, so the backups' exact pruning
    /// stays valid; it contracts the robust retry loops (J = c + w J) many times per full
    /// sweep. Returns the largest decrease.
    fn evaluate(&self, q: usize, m: &MTables, jq: &mut [f32], aq: &[u32]) -> f64 {
        let w = &self.work[q];
        let np = w.maneuvers.len();
        let nb = self.grid.n_bearing;
        jq.par_chunks_mut(nb)
            .zip(aq.par_chunks(nb))
            .enumerate()
            .map(|(k, (out, act))| {
                let mut res = 0.0f64;
                if (q == self.hover || self.terminal.is_some()) && k < self.goal_rows {
                    return res;
                }
                for b in 0..nb {
                    let Some(a) = NodeAction::unpack(act[b]) else {
                        continue;
                    };
                    let node = k * nb + b;
                    let pi = a.maneuver_pos;
                    let v = match a.coast_sample {
                        None => m.values[node * np + pi],
                        Some(t) => self.coast_action_value(q, m, node, t, pi),
                    };
                    let old = out[b];
                    if v < old {
                        out[b] = v.min(BIG_S);
                        if old < UNREACHABLE_ABOVE {
                            res = res.max((old - v) as f64);
                        }
                    }
                }
                res
            })
            .reduce(|| 0.0, f64::max)
    }
}

/// The sweeps on one grid, from J = +inf outside the goal: full backups, each followed by
/// up to `EVALUATIONS_PER_SWEEP` policy evaluations (see [`Sweeper::evaluate`]).
fn iterate(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    terminal: Option<&Terminal>,
    upper: Option<&[f32]>,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<(Vec<f32>, Vec<u32>, Stats), SolveError> {
    let model = Model::new(lib, policy);
    let nq = lib.trims.len();
    let slab = grid.slab();
    let nb = grid.n_bearing;

    let mut work = Vec::with_capacity(nq);
    for q in 0..nq {
        let maneuvers = model.outgoing[q].clone();
        if maneuvers.len() > MAX_MANEUVERS_PER_TRIM {
            return Err(SolveError::TooManyManeuvers {
                trim: lib.trims[q].id,
                count: maneuvers.len(),
            });
        }
        let min_cost_s = model.min_cost_s(&grid, terminal, q);
        let coast = coast_samples(&model, q, lib, &grid, &settings);
        let mut rest_s = [0.0; MAX_TRIM_POINTS];
        for (i, r) in rest_s.iter_mut().enumerate().take(coast.weights.len()) {
            *r = coast.weights[i + 1..].iter().sum::<f32>() * min_cost_s * 0.999;
        }
        work.push(TrimWork {
            maneuvers,
            coast,
            min_cost_s,
            rest_s,
        });
    }

    let mut node_xy = Vec::with_capacity(slab);
    for k in 0..grid.n_d {
        for m in 0..nb {
            let (s, c) = grid.bearing(m).sin_cos();
            let d = grid.distance(k);
            node_xy.push(((d * c) as f32, (d * s) as f32));
        }
    }
    let goal_rows = (0..grid.n_d)
        .filter(|&k| grid.distance(k) <= grid.radius_m)
        .count();
    let sweeper = Sweeper {
        model: &model,
        grid,
        work: &work,
        node_xy,
        goal_rows,
        last_row: grid.n_d - 2,
        inv_dd: (1.0 / grid.dd_m) as f32,
        inv_speed: 1.0 / model.speed_bound(),
        sectors: Sectors::new(nb),
        hover: lib.hover,
        terminal,
    };

    let mut j = match upper {
        Some(u) => u.iter().map(|v| v.min(BIG_S)).collect(),
        None => vec![BIG_S; grid.len()],
    };
    for k in 0..goal_rows {
        match terminal {
            None => {
                let i = grid.index(lib.hover, k, 0);
                j[i..i + nb].fill(0.0);
            }
            Some(t) => {
                for q in 0..nq {
                    let i = grid.index(q, k, 0);
                    j[i..i + nb].copy_from_slice(&t.values_s[q * nb..(q + 1) * nb]);
                }
            }
        }
    }
    let mut actions = vec![NO_ACTION; grid.len()];
    // Per node: by how much its coast candidates other than the best were above the best
    // at its last scan, less the M tables' decrease since (0: scan it).
    let mut gaps = vec![0.0f32; grid.len()];
    // Per trim and distance row: whether any M value of the row is below BIG (reachable,
    // or on its way: see the convergence note). Flagging only rows below the reachability
    // threshold is 8 % faster on the default robust table (43.9 s against 47.5 s) but can
    // skip a coast whose value is still shrinking from BIG, which delays (and in a loop
    // that needs the coast, would block) its turning finite.
    let mut m_tables: Vec<MTables> = work
        .iter()
        .map(|w| MTables::new(slab, grid.n_d, w.maneuvers.len()))
        .collect();
    let order = update_order(lib);
    let mut sweeps = 0;
    let mut evaluations = 0;
    let mut residual = f64::INFINITY;
    let mut converged = false;
    while sweeps < settings.max_sweeps {
        sweeps += 1;
        // From a warm start every node is reachable already: exact sweeps from the first.
        let stride = if upper.is_none() && sweeps <= COARSE_SWEEPS {
            COARSE_STRIDE
        } else {
            1
        };
        let mut sweep_res = 0.0f64;
        let mut sweep_newly = 0u64;
        for &q in &order {
            sweeper.update_m(q, &j, &mut m_tables[q]);
            let (res, newly) = sweeper.backup(
                q,
                &m_tables[q],
                (
                    &mut j[q * slab..(q + 1) * slab],
                    &mut actions[q * slab..(q + 1) * slab],
                    &mut gaps[q * slab..(q + 1) * slab],
                ),
                stride,
            );
            // The gaps are now relative to these M tables.
            m_tables[q].decrease_s = 0.0;
            sweeper.mark_needed(q, &m_tables[q], &actions[q * slab..(q + 1) * slab]);
            sweep_res = sweep_res.max(res);
            sweep_newly += newly;
        }
        residual = sweep_res;

        progress(sweeps, residual);
        if stride == 1 && sweep_newly == 0 && residual < settings.tolerance_s {
            converged = true;
            break;
        }
        for _ in 0..EVALUATIONS_PER_SWEEP {
            evaluations += 1;
            let mut eval_res = 0.0f64;
            for &q in &order {
                sweeper.update_m_needed(q, &j, &mut m_tables[q]);
                let res = sweeper.evaluate(
                    q,
                    &m_tables[q],
                    &mut j[q * slab..(q + 1) * slab],
                    &actions[q * slab..(q + 1) * slab],
                );
                eval_res = eval_res.max(res);
            }
            if eval_res < settings.tolerance_s * 0.1 {
                break;
            }
        }
    }
    let unreachable_nodes = j.iter().filter(|&&v| v >= UNREACHABLE_ABOVE).count() as u64;
    let states = grid.len() as u64;
    let stats = Stats {
        states,
        sweeps,
        evaluation_sweeps: evaluations,
        residual,
        wall_s: 0.0,
        backups: states * sweeps as u64,
        backups_per_s: 0.0,
        converged,
        unreachable_nodes,
    };
    Ok((j, actions, stats))
}
