//! The straightforward reference of the solver's backup (issue 12), kept for the
//! benchmark's ratio and for a test that the fast solver's pruning is exact: the same
//! equations as `bellman` (Eq. 15 with M_p interpolated at the coast end points, the
//! same coasting samples, the same sweep order), written as plain loops on one thread:
//! no pruning, no policy evaluations, no parallelism.

use automaton::frame::{goal_after, RigidF32};
use automaton::grid::{GridSpec, BIG_S, UNREACHABLE_ABOVE};
use automaton::model::Model;
use automaton::{Library, PolicySpec, SolverSettings};

/// Value iteration from J = BIG outside the goal (hover in the circle) until the largest
/// change over reachable nodes is below the tolerance; returns J and the sweeps.
pub fn solve_reference(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
) -> (Vec<f32>, u32) {
    let model = Model::new(lib, policy);
    let (nq, nb, slab) = (lib.trims.len(), grid.n_bearing, grid.slab());
    let node_xy = |k: usize, m: usize| {
        let (s, c) = grid.bearing(m).sin_cos();
        let d = grid.distance(k);
        ((d * c) as f32, (d * s) as f32)
    };
    let in_goal = |q: usize, k: usize| q == lib.hover && grid.distance(k) <= grid.radius_m;
    let mut j = vec![BIG_S; grid.len()];
    for k in 0..grid.n_d {
        if in_goal(lib.hover, k) {
            j[grid.index(lib.hover, k, 0)..grid.index(lib.hover, k, 0) + nb].fill(0.0);
        }
    }
    let coasts: Vec<Vec<(f32, Vec<RigidF32>)>> = (0..nq)
        .map(|q| {
            model
                .coast_taus(lib, q, &grid, &settings)
                .into_iter()
                .map(|tau| {
                    let pts = model.trim_points[q]
                        .iter()
                        .map(|p| RigidF32::from(p.coast(tau)));
                    (tau as f32, pts.collect())
                })
                .collect()
        })
        .collect();
    let order = crate::bellman::update_order(lib);
    let mut sweeps = 0;
    while sweeps < settings.max_sweeps {
        sweeps += 1;
        let mut residual = 0.0f64;
        let mut newly = false;
        for &q in &order {
            let out = &model.outgoing[q];
            // M_p at every node of trim q, from the current J.
            let mut m_tab = vec![0.0f32; slab * out.len()];
            for k in 0..grid.n_d {
                for m in 0..nb {
                    let (gx, gy) = node_xy(k, m);
                    for (pi, &p) in out.iter().enumerate() {
                        let v = model.maneuver_value(&grid, None, &j, gx, gy, p);
                        m_tab[(k * nb + m) * out.len() + pi] = v.min(BIG_S);
                    }
                }
            }
            for k in 0..grid.n_d {
                if in_goal(q, k) {
                    continue;
                }
                for m in 0..nb {
                    let node = k * nb + m;
                    let (gx, gy) = node_xy(k, m);
                    let mut best = BIG_S;
                    for pi in 0..out.len() {
                        best = best.min(m_tab[node * out.len() + pi]);
                    }
                    for (tau, motions) in &coasts[q] {
                        for pi in 0..out.len() {
                            let mut acc = model.agg.init();
                            for (pt, mo) in model.trim_points[q].iter().zip(motions) {
                                let (x, y) = goal_after(gx, gy, mo);
                                let st = grid.stencil_for(model.stationary[q], x, y);
                                acc = model.agg.fold(
                                    acc,
                                    pt.w,
                                    st.apply_strided(&m_tab, out.len(), pi),
                                );
                            }
                            best = best.min(tau + acc);
                        }
                    }
                    let i = q * slab + node;
                    let old = j[i];
                    let v = best.min(old).min(BIG_S);
                    if old >= UNREACHABLE_ABOVE {
                        newly |= v < old;
                    } else {
                        residual = residual.max((old - v) as f64);
                    }
                    j[i] = v;
                }
            }
        }
        if !newly && residual < settings.tolerance_s {
            break;
        }
    }
    (j, sweeps)
}
