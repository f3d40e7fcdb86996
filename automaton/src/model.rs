//! A library prepared for a policy: every perturbed maneuver (Eqs. 11-13) and every
//! perturbed trim (Eqs. 8-10) as ready-to-use numbers, shared by the offline solver and
//! the online policy so that both evaluate exactly the same backup.

use crate::frame::{coast, goal_after, Motion, RigidF32};
use crate::grid::GridSpec;
use crate::library::Library;
use crate::perturbation::{Aggregate, PolicySpec};
use crate::table::Terminal;

/// A trim slower than this, and turning slower than [`MIN_COAST_RATE_RAD_S`], is treated as
/// stationary: coasting in it makes no progress. A characterized hover has a mean drift of
/// a millimetre per second (measurement noise, not motion); coasting on it would let the
/// planner "wait" for minutes on interpolation error instead of starting a maneuver.
pub const MIN_COAST_SPEED_M_S: f64 = 0.05;
/// See [`MIN_COAST_SPEED_M_S`].
pub const MIN_COAST_RATE_RAD_S: f64 = 0.01;

/// One perturbed execution of a maneuver: weight, time cost (T_p + j eps_T) and
/// body-frame displacement (dx + j eps_dx, dy + j eps_dy, dpsi + j eps_dpsi).
#[derive(Clone, Copy, Debug)]
pub struct ManeuverPoint {
    pub w: f32,
    pub cost_s: f32,
    pub motion: RigidF32,
}

/// One perturbed trim: weight and body velocities/yaw rate (u + i eps_u, ...).
#[derive(Clone, Copy, Debug)]
pub struct TrimPoint {
    pub w: f32,
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub r_rad_s: f64,
}

impl TrimPoint {
    /// The motion of coasting `tau_s` in this perturbed trim.
    pub fn coast(&self, tau_s: f64) -> Motion {
        coast(self.u_m_s, self.v_m_s, self.r_rad_s, tau_s)
    }
}

#[derive(Clone, Debug)]
pub struct PreparedManeuver {
    pub id: u32,
    pub from: usize,
    pub to: usize,
    /// Mean motion and duration (the nominal primitive, used by the planner).
    pub mean: Motion,
    pub mean_duration_s: f64,
    pub points: Vec<ManeuverPoint>,
}

/// The library prepared for one policy.
#[derive(Clone, Debug)]
pub struct Model {
    pub spec: PolicySpec,
    pub agg: Aggregate,
    pub hover: usize,
    pub maneuvers: Vec<PreparedManeuver>,
    /// Per trim: its perturbation points.
    pub trim_points: Vec<Vec<TrimPoint>>,
    /// Per trim: the maneuvers that leave it.
    pub outgoing: Vec<Vec<usize>>,
    /// Per trim: whether coasting in it moves the vehicle: nominal speed at least
    /// [`MIN_COAST_SPEED_M_S`] or turn rate at least [`MIN_COAST_RATE_RAD_S`].
    pub moves: Vec<bool>,
    /// Per trim: whether it is stationary (nominal speed under [`MIN_COAST_SPEED_M_S`]:
    /// hover and the turns on the spot). Lookups into a stationary trim do not blend
    /// across the target radius (`GridSpec::stencil_for`).
    pub stationary: Vec<bool>,
}

impl Model {
    /// The value of being at body goal coordinates (gx, gy) in trim q if that is in the
    /// goal set: hover inside the target radius (0), or, with a pass-through
    /// [`Terminal`], any trim inside it (the terminal cost). None: not in the goal set.
    #[inline]
    pub fn goal_value(
        &self,
        grid: &GridSpec,
        terminal: Option<&Terminal>,
        q: usize,
        gx: f32,
        gy: f32,
    ) -> Option<f32> {
        let r = grid.radius_m as f32;
        if gx * gx + gy * gy > r * r {
            return None;
        }
        match terminal {
            Some(t) => Some(t.at(grid, q, gx, gy)),
            None if q == self.hover => Some(0.0),
            None => None,
        }
    }

    /// Value of starting maneuver position `p` with the goal at body coordinates
    /// (gx, gy): `AGG_j [T_p + j eps_T + J(m_j(s), to(p))]` (Eq. 15's inner term), J read
    /// from `values` (all trims' slabs, as in [`crate::table::CostTable`]) or, in the goal
    /// set, its value ([`Model::goal_value`]). The solver's M_p tables and the online
    /// policy both evaluate it here.
    #[inline]
    pub fn maneuver_value(
        &self,
        grid: &GridSpec,
        terminal: Option<&Terminal>,
        values: &[f32],
        gx: f32,
        gy: f32,
        p: usize,
    ) -> f32 {
        let m = &self.maneuvers[p];
        let slab = grid.slab();
        let to_slab = &values[m.to * slab..(m.to + 1) * slab];
        let to_stationary = self.stationary[m.to];
        let mut acc = self.agg.init();
        for pt in &m.points {
            let (x, y) = goal_after(gx, gy, &pt.motion);
            let jv = match self.goal_value(grid, terminal, m.to, x, y) {
                Some(v) => v,
                None => grid.stencil_for(to_stationary, x, y).apply(to_slab),
            };
            acc = self.agg.fold(acc, pt.w, pt.cost_s + jv);
        }
        acc
    }

    /// The smallest time any action from trim q can cost: a maneuver point's, or, with a
    /// pass-through terminal (a coast can end in the circle with no maneuver), its least
    /// value in q. A pruning bound of the solver and the policy.
    pub fn min_cost_s(&self, grid: &GridSpec, terminal: Option<&Terminal>, q: usize) -> f32 {
        let t_min = terminal.map_or(f32::INFINITY, |t| t.min_s(grid.n_bearing, q));
        self.outgoing[q]
            .iter()
            .flat_map(|&p| self.maneuvers[p].points.iter().map(|pt| pt.cost_s))
            .fold(t_min, f32::min)
    }

    /// Largest speed any primitive point can make good: trim speeds, and maneuver
    /// displacement over duration. `(d - radius) / speed` is then a lower bound on the time
    /// to reach the goal from distance d, which lets the solver and the policy skip coast
    /// samples that cannot beat the best action found so far (exact pruning).
    pub fn speed_bound(&self) -> f32 {
        let trims = self
            .trim_points
            .iter()
            .flatten()
            .map(|p| p.u_m_s.hypot(p.v_m_s) as f32);
        let mans = self.maneuvers.iter().flat_map(|m| {
            m.points
                .iter()
                .map(|p| p.motion.dx.hypot(p.motion.dy) / p.cost_s.max(1e-3))
        });
        trims.chain(mans).fold(0.1f32, f32::max) * 1.01
    }

    pub fn new(lib: &Library, spec: PolicySpec) -> Model {
        let maneuvers = lib
            .maneuvers
            .iter()
            .enumerate()
            .map(|(p, m)| {
                let points = spec
                    .maneuver_points(m)
                    .into_iter()
                    .map(|(w, [dt, dx, dy, dpsi])| ManeuverPoint {
                        w: w as f32,
                        cost_s: (m.duration + dt) as f32,
                        motion: Motion {
                            dx_m: m.dx + dx,
                            dy_m: m.dy + dy,
                            dpsi_rad: m.dpsi_deg.to_radians() + dpsi,
                        }
                        .into(),
                    })
                    .collect();
                PreparedManeuver {
                    id: m.id,
                    from: lib.from_of(p),
                    to: lib.to_of(p),
                    mean: Motion {
                        dx_m: m.dx,
                        dy_m: m.dy,
                        dpsi_rad: m.dpsi_deg.to_radians(),
                    },
                    mean_duration_s: m.duration,
                    points,
                }
            })
            .collect();
        let trim_points = lib
            .trims
            .iter()
            .map(|t| {
                spec.trim_points(t)
                    .into_iter()
                    .map(|(w, [du, dv, dr])| TrimPoint {
                        w: w as f32,
                        u_m_s: t.u + du,
                        v_m_s: t.v + dv,
                        r_rad_s: t.r + dr,
                    })
                    .collect()
            })
            .collect();
        let moves = lib
            .trims
            .iter()
            .map(|t| t.u.hypot(t.v) >= MIN_COAST_SPEED_M_S || t.r.abs() >= MIN_COAST_RATE_RAD_S)
            .collect();
        let stationary = lib
            .trims
            .iter()
            .map(|t| t.u.hypot(t.v) < MIN_COAST_SPEED_M_S)
            .collect();
        Model {
            spec,
            agg: Aggregate(spec.risk),
            hover: lib.hover,
            maneuvers,
            trim_points,
            outgoing: (0..lib.trims.len())
                .map(|q| lib.outgoing(q).to_vec())
                .collect(),
            moves,
            stationary,
        }
    }

    /// Mean (nominal) trim velocities.
    pub fn mean_trim(&self, lib: &Library, q: usize) -> TrimPoint {
        let t = &lib.trims[q];
        TrimPoint {
            w: 1.0,
            u_m_s: t.u,
            v_m_s: t.v,
            r_rad_s: t.r,
        }
    }
}

impl Model {
    /// The coasting durations the solver and the policy consider in trim position q: a
    /// step `dtau` that moves `coast_cells_per_step` grid cells (distance step at the trim's
    /// fastest perturbed speed, or bearing step at its fastest turn rate), up to one full
    /// turn (turning trims) or twice the grid range (straight trims), capped by
    /// `max_coast_s`. Empty for a trim that does not move.
    pub fn coast_taus(
        &self,
        lib: &Library,
        q: usize,
        grid: &crate::grid::GridSpec,
        s: &crate::table::SolverSettings,
    ) -> Vec<f64> {
        if !self.moves[q] {
            return Vec::new();
        }
        let pts = &self.trim_points[q];
        let t = &lib.trims[q];
        let speed = pts
            .iter()
            .map(|p| p.u_m_s.hypot(p.v_m_s))
            .fold(0.0, f64::max);
        let rate = pts.iter().map(|p| p.r_rad_s.abs()).fold(0.0, f64::max);
        let mut dtau = f64::INFINITY;
        if speed > 1e-9 {
            dtau = dtau.min(grid.dd_m / speed);
        }
        if rate > 1e-9 {
            dtau = dtau.min(grid.bearing_step_rad() / rate);
        }
        dtau *= s.coast_cells_per_step;
        let mut tau_max = s.max_coast_s;
        if t.r.abs() >= MIN_COAST_RATE_RAD_S {
            tau_max = tau_max.min(2.0 * std::f64::consts::PI / t.r.abs());
        } else {
            tau_max = tau_max.min(2.0 * grid.d_max_m() / t.u.hypot(t.v).max(MIN_COAST_SPEED_M_S));
        }
        let n = (tau_max / dtau).ceil().max(1.0) as usize;
        (1..=n).map(|k| k as f64 * dtau).collect()
    }
}
