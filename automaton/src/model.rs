//! A library prepared for a policy: every perturbed maneuver (Eqs. 11-13) and every
//! perturbed trim (Eqs. 8-10) as ready-to-use numbers, shared by the offline solver and
//! the online policy so that both evaluate exactly the same backup.

use crate::frame::{coast, Motion, RigidF32};
use crate::library::Library;
use crate::perturbation::{Aggregate, PolicySpec};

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
    /// Per trim: whether coasting in it moves the vehicle (nominal speed or rate not 0).
    pub moves: Vec<bool>,
}

impl Model {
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
            .map(|t| t.u.hypot(t.v) > 1e-6 || t.r.abs() > 1e-6)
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
