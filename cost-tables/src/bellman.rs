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
//! current J, then its J nodes in parallel. A trim's backup never reads its own J (every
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

use automaton::frame::{goal_after, RigidF32};
use automaton::grid::{GridSpec, BIG_S, UNREACHABLE_ABOVE};
use automaton::model::Model;
use automaton::table::{hex, Convergence, CostTable, SolverSettings, TableHeader};
use automaton::{Library, PolicySpec};
use rayon::prelude::*;

/// Most maneuvers that may leave one trim (stack arrays in the inner loop).
pub const MAX_MANEUVERS_PER_TRIM: usize = 32;
/// Most perturbation points of one trim (7 for the `axes` expectation).
const MAX_TRIM_POINTS: usize = 8;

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
    pub sweeps: u32,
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
}

/// Largest speed any primitive point can make good: trim speeds, and maneuver
/// displacement over duration. `(d - radius) / speed` is then a lower bound on the time
/// to reach the goal from distance d, which lets the coast loop skip samples that cannot
/// beat the best action found so far (exact pruning: the result is unchanged).
fn speed_bound(model: &Model) -> f32 {
    let trims = model
        .trim_points
        .iter()
        .flatten()
        .map(|p| p.u_m_s.hypot(p.v_m_s) as f32);
    let mans = model.maneuvers.iter().flat_map(|m| {
        m.points
            .iter()
            .map(|p| p.motion.dx.hypot(p.motion.dy) / p.cost_s.max(1e-3))
    });
    trims.chain(mans).fold(0.1f32, f32::max) * 1.01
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
fn update_order(lib: &Library) -> Vec<usize> {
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
    policy.validate().map_err(SolveError::Policy)?;
    if grid.n_d < 2
        || grid.n_bearing < 4
        || !(grid.dd_m > 0.0)
        || !(grid.radius_m >= 0.0)
        || grid.n_trims != lib.trims.len()
    {
        return Err(SolveError::Grid(format!("{grid:?}")));
    }
    let start = Instant::now();
    let (values, mut stats) = iterate(lib, grid, policy, settings, progress)?;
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
    };
    Ok((CostTable { header, values }, stats))
}

/// The sweeps on one grid, from J = +inf outside the goal.
// Index loops: several parallel arrays share one index in the hot loop.
#[allow(clippy::needless_range_loop)]
fn iterate(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<(Vec<f32>, Stats), SolveError> {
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
        let min_cost_s = maneuvers
            .iter()
            .flat_map(|&p| model.maneuvers[p].points.iter().map(|pt| pt.cost_s))
            .fold(f32::INFINITY, f32::min);
        work.push(TrimWork {
            maneuvers,
            coast: coast_samples(&model, q, lib, &grid, &settings),
            min_cost_s,
        });
    }

    // Goal position of every node in the body frame.
    let mut node_xy = Vec::with_capacity(slab);
    for k in 0..grid.n_d {
        for m in 0..nb {
            let (s, c) = grid.bearing(m).sin_cos();
            let d = grid.distance(k);
            node_xy.push(((d * c) as f32, (d * s) as f32));
        }
    }
    let radius_sq = (grid.radius_m * grid.radius_m) as f32;
    let goal_rows = (0..grid.n_d)
        .filter(|&k| grid.distance(k) <= grid.radius_m)
        .count();

    let mut j = vec![BIG_S; grid.len()];
    for k in 0..goal_rows {
        let i = grid.index(lib.hover, k, 0);
        j[i..i + nb].fill(0.0);
    }
    let mut m_bufs: Vec<Vec<f32>> = work
        .iter()
        .map(|w| vec![BIG_S; slab * w.maneuvers.len()])
        .collect();
    // Per trim and distance row: whether any M value of the row is below BIG (reachable,
    // or on its way: see the convergence note). Flagging only rows below the reachability
    // threshold is 8 % faster on the default robust table (43.9 s against 47.5 s) but can
    // skip a coast whose value is still shrinking from BIG, which delays (and in a loop
    // that needs the coast, would block) its turning finite.
    let mut m_rows: Vec<Vec<bool>> = vec![vec![false; grid.n_d]; nq];
    let order = update_order(lib);
    let last_row = grid.n_d - 2;
    let inv_dd = (1.0 / grid.dd_m) as f32;

    let agg = model.agg;
    let hover = lib.hover;
    let inv_speed = 1.0 / speed_bound(&model);
    let radius = grid.radius_m as f32;
    let mut sweeps = 0;
    let mut residual = f64::INFINITY;
    let mut converged = false;
    while sweeps < settings.max_sweeps {
        sweeps += 1;
        let mut sweep_res = 0.0f64;
        let mut sweep_newly = 0u64;
        for &q in &order {
            let w = &work[q];
            let np = w.maneuvers.len();
            // Phase A: M_p for the maneuvers leaving q, from the current J (trims earlier
            // in the order already hold this sweep's values).
            if np > 0 {
                let j_ref = &j;
                m_bufs[q]
                    .par_chunks_mut(nb * np)
                    .enumerate()
                    .for_each(|(k, row)| {
                        for m in 0..nb {
                            let (gx, gy) = node_xy[k * nb + m];
                            for (pi, &p) in w.maneuvers.iter().enumerate() {
                                let man = &model.maneuvers[p];
                                let to_slab = &j_ref[man.to * slab..(man.to + 1) * slab];
                                let (to_hover, to_stationary) =
                                    (man.to == hover, model.stationary[man.to]);
                                let mut acc = agg.init();
                                for pt in &man.points {
                                    let (x, y) = goal_after(gx, gy, &pt.motion);
                                    let jv = if to_hover && x * x + y * y <= radius_sq {
                                        0.0
                                    } else {
                                        grid.stencil_for(to_stationary, x, y).apply(to_slab)
                                    };
                                    acc = agg.fold(acc, pt.w, pt.cost_s + jv);
                                }
                                row[m * np + pi] = acc.min(BIG_S);
                            }
                        }
                    });
                for (k, f) in m_rows[q].iter_mut().enumerate() {
                    *f = m_bufs[q][k * nb * np..(k + 1) * nb * np]
                        .iter()
                        .any(|&v| v < BIG_S);
                }
            }
            // Phase B: J_q from M_q (coast tau, then maneuver), in place: J_q is not read
            // by its own backup (a maneuver always changes trim).
            let mbuf = &m_bufs[q];
            let rows = &m_rows[q];
            let node_ref = &node_xy;
            let (res, newly) = j[q * slab..(q + 1) * slab]
                .par_chunks_mut(nb)
                .enumerate()
                .map(|(k, out)| {
                    let mut res = 0.0f64;
                    let mut newly = 0u64;
                    let is_goal_row = q == hover && k < goal_rows;
                    let stationary = model.stationary[q];
                    let mut acc = [0.0f32; MAX_MANEUVERS_PER_TRIM];
                    let mut tmp = [0.0f32; MAX_MANEUVERS_PER_TRIM];
                    let mut ends = [(0.0f32, 0.0f32); MAX_TRIM_POINTS];
                    let ni = w.coast.weights.len();
                    for m in 0..nb {
                        if is_goal_row {
                            continue;
                        }
                        let node = k * nb + m;
                        // From J = +inf the iteration decreases monotonically (also in
                        // floats: positive weights, monotone rounding), so the backup is
                        // <= the old value and candidates >= it can be skipped exactly.
                        let old = out[m];
                        let mut best = old;
                        for pi in 0..np {
                            best = best.min(mbuf[node * np + pi]);
                        }
                        let (gx, gy) = node_ref[node];
                        if np > 0 {
                            for (t, &tau) in w.coast.taus.iter().enumerate() {
                                if tau + w.min_cost_s >= best {
                                    break;
                                }
                                // Coast end points and the distance lower bound.
                                let mut lb = agg.init();
                                for i in 0..ni {
                                    let (x, y) = goal_after(gx, gy, &w.coast.motions[t * ni + i]);
                                    ends[i] = (x, y);
                                    let mut d = (x * x + y * y).sqrt();
                                    if stationary {
                                        d = grid.same_side_m(d);
                                    }
                                    let k0 = ((d * inv_dd) as usize).min(last_row);
                                    let lbi = if rows[k0] || rows[k0 + 1] {
                                        ((d - radius) * inv_speed).max(w.min_cost_s)
                                    } else {
                                        BIG_S // every M value around this end point is unreachable
                                    };
                                    lb = agg.fold(lb, w.coast.weights[i], lbi);
                                }
                                if tau + lb >= best || lb >= UNREACHABLE_ABOVE {
                                    continue;
                                }
                                acc[..np].fill(agg.init());
                                for i in 0..ni {
                                    let (x, y) = ends[i];
                                    let st = grid.stencil_for(stationary, x, y);
                                    st.apply_interleaved(mbuf, np, &mut tmp);
                                    let wi = w.coast.weights[i];
                                    for pi in 0..np {
                                        acc[pi] = agg.fold(acc[pi], wi, tmp[pi]);
                                    }
                                }
                                for &a in &acc[..np] {
                                    best = best.min(tau + a);
                                }
                            }
                        }
                        let v = best.min(BIG_S);
                        out[m] = v;
                        if old >= UNREACHABLE_ABOVE {
                            // Not reachable yet, but improving: a retry loop (J = c + w J,
                            // w < 1: some perturbed ends miss the goal and start over)
                            // shrinks from BIG geometrically before it turns finite.
                            if v < old {
                                newly += 1;
                            }
                        } else {
                            res = res.max((old - v).abs() as f64);
                        }
                    }
                    (res, newly)
                })
                .reduce(|| (0.0, 0), |a, b| (a.0.max(b.0), a.1 + b.1));
            sweep_res = sweep_res.max(res);
            sweep_newly += newly;
        }
        residual = sweep_res;
        progress(sweeps, residual);
        if sweep_newly == 0 && residual < settings.tolerance_s {
            converged = true;
            break;
        }
    }
    let unreachable_nodes = j.iter().filter(|&&v| v >= UNREACHABLE_ABOVE).count() as u64;
    let states = grid.len() as u64;
    let stats = Stats {
        states,
        sweeps,
        residual,
        wall_s: 0.0,
        backups: states * sweeps as u64,
        backups_per_s: 0.0,
        converged,
        unreachable_nodes,
    };
    Ok((j, stats))
}
