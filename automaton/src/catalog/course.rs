//! The course-frame catalogues ([`crate::frame::CommandFrame::Course`]: NED velocity about a
//! course heading, for ArduPilot's GUIDED velocity input): [`Catalog::course`], its variants
//! with faster turns ([`Catalog::course_fast`]), finer course steps
//! ([`Catalog::course_fine`]), wider ones ([`Catalog::course_wide`]) and more starts
//! ([`Catalog::course_starts`]), and the speeds, steps and accelerations they are built from.

use super::{Catalog, CatalogTrim};

/// Forward speeds of the course-frame catalogue ([`Catalog::course`]), m/s.
pub const COURSE_FORWARD_M_S: [f64; 7] = [0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0];
/// Course steps of the course catalogue, deg: at the start of a maneuver from hover, or
/// from forward flight at the same speed ([`COURSE_STEP_SPEEDS_M_S`]), the course
/// heading jumps by the step and the end trim is flown about it. ArduPilot's GUIDED
/// velocity loop does not wait for the nose: a new velocity vector is reached at its
/// acceleration limit, so a corner or a start towards a goal behind costs the velocity
/// change alone, not a turn at a trim's rate (the coordinated turns stay for the arcs).
pub const COURSE_STEPS_DEG: [f64; 7] = [45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0];
/// The forward speeds the course steps are flown at, m/s (from hover: every step; at
/// speed: the 45 and 90 deg ones).
pub const COURSE_STEP_SPEEDS_M_S: [f64; 4] = [1.0, 2.0, 3.0, 5.0];
/// Corners of the course catalogue: (from, to) forward speeds, m/s, of the course steps
/// that change speed as they turn, by the 45 and 90 deg steps. At a waypoint the
/// steps at one speed left two choices: slow to 1-3 m/s and step there, or stop and step
/// from hover. ArduPilot's velocity loop moves the velocity vector straight to the new
/// one at its acceleration limit, so braking and turning (or turning and speeding up)
/// in one step is the shorter velocity change. On the SITL (`docs/results.md`, stop 36) the
/// library with them flew 12 benchmark missions 1.64 s a mission faster [-3.40, +0.06]
/// than the one without.
pub const COURSE_CORNERS_M_S: [(f64, f64); 12] = [
    (2.0, 1.0),
    (3.0, 1.0),
    (3.0, 2.0),
    (5.0, 2.0),
    (5.0, 3.0),
    (7.0, 3.0),
    (7.0, 5.0),
    (1.0, 2.0),
    (1.0, 3.0),
    (2.0, 3.0),
    (2.0, 5.0),
    (3.0, 5.0),
];
/// The finer course steps of [`Catalog::course_fine`], deg: between the 45 and 90 deg ones
/// of [`COURSE_STEPS_DEG`], so that after a corner of any angle the new course can point at
/// the next waypoint within 11 deg (a 112 deg corner, the zigzag's, is 90 + 22.5; with 45
/// deg steps alone it was flown as three or four of them, zig-zagging along the leg).
pub const COURSE_FINE_STEPS_DEG: [f64; 4] = [22.5, -22.5, 67.5, -67.5];
/// The course steps [`Catalog::course_starts`] adds to the starts from hover, deg: with
/// [`COURSE_STEPS_DEG`] a start from hover points in any of 16 directions (every 22.5 deg),
/// so a stop at a corner of any angle is left on a course within 11 deg of the next
/// waypoint (the zigzag's 112.6 deg corners were left at 135 deg and mended by a 45 deg
/// step at speed).
pub const COURSE_START_STEPS_DEG: [f64; 8] =
    [22.5, -22.5, 67.5, -67.5, 112.5, -112.5, 157.5, -157.5];
/// The wide course steps of [`Catalog::course_wide`], deg: at speed, past the 90 deg ones of
/// [`COURSE_STEPS_DEG`], for corners sharper than a right angle (the zigzag's 112.6 deg ones
/// were flown as a stop to hover and a start at -135 deg, or two steps of 67.5 and 90 deg).
pub const COURSE_WIDE_STEPS_DEG: [f64; 4] = [112.5, -112.5, 135.0, -135.0];
/// Fastest trim, from or to, of [`Catalog::course_wide`]'s wide steps, m/s: such a step
/// reverses most of the velocity, so it is a corner flown slowly.
pub const COURSE_WIDE_MAX_M_S: f64 = 3.0;
/// Lateral acceleration of the course catalogue's coordinated turns, m/s^2: 80 % of
/// ArduPilot's default WPNAV_ACCEL (2.5 m/s^2), the limit its GUIDED velocity input is
/// shaped with, so a turn is flown as commanded rather than sliding outwards.
pub const COURSE_LATERAL_M_S2: f64 = 2.0;
/// Lateral acceleration of [`Catalog::course_fast`]'s turns, m/s^2: 80 % of ArduPilot's
/// default corner acceleration in AUTO (WPNAV_ACCEL_C, twice WPNAV_ACCEL: 5 m/s^2), a lean
/// of 22 deg.
pub const COURSE_FAST_LATERAL_M_S2: f64 = 4.0;

impl Catalog {
    /// The course-frame catalogue ([`crate::frame::CommandFrame::Course`]): for a vehicle
    /// whose velocity loop is a point mass with a horizontal acceleration limit, as
    /// ArduPilot's GUIDED velocity input is (its position controller shapes the target
    /// with WPNAV_ACCEL, 2.5 m/s^2 by default, and PSC_JERK_XY). Trims: hover; forward
    /// ([`COURSE_FORWARD_M_S`]); sideways at 0.5 m/s; course turns on the spot at 1 rad/s;
    /// coordinated turns left and right at 1-10 m/s at r = min(1 rad/s, A / u) with the
    /// lateral acceleration A = [`COURSE_LATERAL_M_S2`]. Maneuvers: up and down the
    /// forward ladder one and two steps, hover to and from every speed, the hover-based
    /// ones, each turn from and to the straight trim of its speed, corners (from the next
    /// speed up straight into each turn and out of it straight to the next speed up), the
    /// 1-3 m/s turns to hover; then, numbered after them, the course steps
    /// ([`COURSE_STEPS_DEG`]): hover to forward at 1-5 m/s with every step, and forward
    /// at 1-5 m/s to the same speed with the 45 and 90 deg ones; last, the corners
    /// ([`COURSE_CORNERS_M_S`]) with the 45 and 90 deg steps.
    pub fn course() -> Catalog {
        Catalog::course_with("course", COURSE_LATERAL_M_S2)
    }

    /// [`Catalog::course`] with coordinated turns at [`COURSE_FAST_LATERAL_M_S2`], for a
    /// vehicle flown with the turn's acceleration as feed-forward (`ma-agent characterize
    /// --accel-feedforward`): ArduPilot adds it to the correction it shapes with
    /// WPNAV_ACCEL, so a turn is no longer held to that limit.
    pub fn course_fast() -> Catalog {
        Catalog::course_with("course-fast", COURSE_FAST_LATERAL_M_S2)
    }

    /// [`Catalog::course`] plus the [`COURSE_FINE_STEPS_DEG`] course steps, appended so the
    /// course catalogue's ids stay: wherever it steps by 45 or 90 deg (from hover and at
    /// speed, on its corners too), also by +/-22.5 and +/-67.5 deg.
    pub fn course_fine() -> Catalog {
        let mut c = Catalog::course();
        c.name = "course-fine".into();
        let steps: Vec<(u32, u32)> = c
            .maneuvers
            .iter()
            .filter(|m| m.course_step_deg == 45.0)
            .map(|m| (m.from, m.to))
            .collect();
        for (from, to) in steps {
            for &step in &COURSE_FINE_STEPS_DEG {
                c.link_stepped(from, to, step);
            }
        }
        c
    }

    /// [`Catalog::course`] plus the starts from hover (to 1, 2, 3, 5 m/s) with the
    /// [`COURSE_START_STEPS_DEG`] course steps, appended so the course catalogue's ids
    /// stay: a start from hover in any of 16 directions. The steps at speed are the
    /// course catalogue's.
    pub fn course_starts() -> Catalog {
        let mut c = Catalog::course();
        c.name = "course-starts".into();
        let hover = c.trims[0].id;
        let starts: Vec<(u32, u32)> = c
            .maneuvers
            .iter()
            .filter(|m| m.from == hover && m.course_step_deg == 45.0)
            .map(|m| (m.from, m.to))
            .collect();
        for (from, to) in starts {
            for &step in &COURSE_START_STEPS_DEG {
                c.link_stepped(from, to, step);
            }
        }
        c
    }

    /// [`Catalog::course_fine`] plus the [`COURSE_WIDE_STEPS_DEG`] course steps, appended
    /// so its ids stay: wherever it steps by 90 deg at speed between forward trims of at
    /// most [`COURSE_WIDE_MAX_M_S`] (1-3 m/s, the same speed or a corner), also by
    /// +/-112.5 and +/-135 deg.
    pub fn course_wide() -> Catalog {
        let mut c = Catalog::course_fine();
        c.name = "course-wide".into();
        let hover = c.trims[0].id;
        let slow = |c: &Catalog, id: u32| {
            c.trim(id)
                .is_some_and(|t| t.u_cmd > 0.0 && t.u_cmd <= COURSE_WIDE_MAX_M_S)
        };
        let steps: Vec<(u32, u32)> = c
            .maneuvers
            .iter()
            .filter(|m| m.course_step_deg == 90.0 && m.from != hover)
            .filter(|m| slow(&c, m.from) && slow(&c, m.to))
            .map(|m| (m.from, m.to))
            .collect();
        for (from, to) in steps {
            for &step in &COURSE_WIDE_STEPS_DEG {
                c.link_stepped(from, to, step);
            }
        }
        c
    }

    fn course_with(name: &str, lateral_m_s2: f64) -> Catalog {
        let mut c = Catalog {
            name: name.into(),
            trims: Vec::new(),
            maneuvers: Vec::new(),
            frame: crate::frame::CommandFrame::Course,
        };
        let mut add = |d: String, u: f64, v: f64, r: f64| -> u32 {
            let id = c.trims.len() as u32 + 1;
            c.trims.push(CatalogTrim {
                id,
                description: d,
                u_cmd: u,
                v_cmd: v,
                r_cmd: r,
            });
            id
        };
        let hover = add("hover".into(), 0.0, 0.0, 0.0);
        let forward: Vec<u32> = COURSE_FORWARD_M_S
            .iter()
            .map(|&u| add(format!("forward at {u} m/s"), u, 0.0, 0.0))
            .collect();
        let around_hover = [
            add("right sideways at 0.5 m/s".into(), 0.0, 0.5, 0.0),
            add("left sideways at 0.5 m/s".into(), 0.0, -0.5, 0.0),
            add("right turn on the spot".into(), 0.0, 0.0, 1.0),
            add("left turn on the spot".into(), 0.0, 0.0, -1.0),
        ];
        // (turn id, index of its speed in COURSE_FORWARD_M_S)
        let mut turns: Vec<(u32, usize)> = Vec::new();
        for (k, &u) in COURSE_FORWARD_M_S.iter().enumerate() {
            if u < 1.0 {
                continue;
            }
            let r = (lateral_m_s2 / u * 100.0).floor().min(100.0) / 100.0;
            for (side, sign) in [("right", 1.0), ("left", -1.0)] {
                turns.push((
                    add(
                        format!("{side} turn at {u} m/s, {r} rad/s"),
                        u,
                        0.0,
                        sign * r,
                    ),
                    k,
                ));
            }
        }
        let n = forward.len();
        for k in 0..n {
            c.link(hover, forward[k]);
            c.link(forward[k], hover);
            for step in [1, 2] {
                if k + step < n && (step == 1 || COURSE_FORWARD_M_S[k] >= 1.0) {
                    c.link(forward[k], forward[k + step]);
                    c.link(forward[k + step], forward[k]);
                }
            }
        }
        for &t in &around_hover {
            c.link(hover, t);
            c.link(t, hover);
        }
        for &(t, k) in &turns {
            c.link(forward[k], t);
            c.link(t, forward[k]);
            if k + 1 < n {
                c.link(forward[k + 1], t);
                c.link(t, forward[k + 1]);
            }
            if COURSE_FORWARD_M_S[k] <= 3.0 {
                c.link(t, hover);
            }
        }
        for &u in &COURSE_STEP_SPEEDS_M_S {
            let k = COURSE_FORWARD_M_S
                .iter()
                .position(|&x| x == u)
                .expect("a course-step speed is on the forward ladder");
            for &step in &COURSE_STEPS_DEG {
                c.link_stepped(hover, forward[k], step);
            }
            for &step in COURSE_STEPS_DEG.iter().filter(|s| s.abs() <= 90.0) {
                c.link_stepped(forward[k], forward[k], step);
            }
        }
        let at = |u: f64| {
            let k = COURSE_FORWARD_M_S.iter().position(|&x| x == u);
            forward[k.expect("a corner speed is on the forward ladder")]
        };
        for &(a, b) in &COURSE_CORNERS_M_S {
            for &step in COURSE_STEPS_DEG.iter().filter(|s| s.abs() <= 90.0) {
                c.link_stepped(at(a), at(b), step);
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::super::CatalogManeuver;
    use super::*;

    #[test]
    fn the_fine_course_steps_extend_the_course_catalogue_without_renumbering_it() {
        let (base, c) = (Catalog::course(), Catalog::course_fine());
        assert_eq!(Catalog::by_name("course-fine"), Some(c.clone()));
        assert_eq!(c.trims, base.trims);
        assert_eq!(c.maneuvers[..base.maneuvers.len()], base.maneuvers[..]);
        let extra = &c.maneuvers[base.maneuvers.len()..];
        // Every (from, to) pair with a 45 deg step gets the four finer ones: from hover to
        // 1, 2, 3, 5 m/s, at those speeds, and on the 12 corners.
        assert_eq!(extra.len(), 4 * (4 + 4 + COURSE_CORNERS_M_S.len()));
        for (k, m) in extra.iter().enumerate() {
            assert_eq!(m.id as usize, base.maneuvers.len() + k + 1);
            assert!(COURSE_FINE_STEPS_DEG.contains(&m.course_step_deg), "{m:?}");
            assert!(
                base.maneuvers
                    .iter()
                    .any(|b| (b.from, b.to, b.course_step_deg) == (m.from, m.to, 45.0)),
                "{m:?}"
            );
        }
    }

    #[test]
    fn the_wide_steps_turn_slow_corners_past_a_right_angle_without_renumbering() {
        let (base, c) = (Catalog::course_fine(), Catalog::course_wide());
        assert_eq!(Catalog::by_name("course-wide"), Some(c.clone()));
        assert_eq!(c.maneuvers[..base.maneuvers.len()], base.maneuvers[..]);
        let extra = &c.maneuvers[base.maneuvers.len()..];
        // 1, 2, 3 m/s to the same speed, and the six corners among them.
        assert_eq!(extra.len(), 4 * (3 + 6));
        for m in extra {
            assert!(COURSE_WIDE_STEPS_DEG.contains(&m.course_step_deg), "{m:?}");
            for id in [m.from, m.to] {
                let u = c.trim(id).unwrap().u_cmd;
                assert!((1.0..=COURSE_WIDE_MAX_M_S).contains(&u), "{m:?}");
            }
        }
    }

    #[test]
    fn the_course_starts_leave_hover_in_sixteen_directions_without_renumbering() {
        let (base, c) = (Catalog::course(), Catalog::course_starts());
        assert_eq!(Catalog::by_name("course-starts"), Some(c.clone()));
        assert_eq!(c.trims, base.trims);
        assert_eq!(c.maneuvers[..base.maneuvers.len()], base.maneuvers[..]);
        let hover = c.trims[0].id;
        for to in COURSE_STEP_SPEEDS_M_S.map(|u| {
            let t = c
                .trims
                .iter()
                .find(|t| t.u_cmd == u && t.r_cmd == 0.0 && t.v_cmd == 0.0);
            t.expect("a forward trim").id
        }) {
            let mut steps: Vec<f64> = c
                .maneuvers
                .iter()
                .filter(|m| (m.from, m.to) == (hover, to) && m.course_step_deg != 0.0)
                .map(|m| m.course_step_deg)
                .collect();
            steps.sort_by(f64::total_cmp);
            let every: Vec<f64> = (-7..=8)
                .filter(|&k| k != 0)
                .map(|k| 22.5 * f64::from(k))
                .collect();
            assert_eq!(steps, every, "hover to trim {to}");
        }
        let extra = &c.maneuvers[base.maneuvers.len()..];
        assert_eq!(
            extra.len(),
            COURSE_START_STEPS_DEG.len() * COURSE_STEP_SPEEDS_M_S.len()
        );
        assert!(extra.iter().all(|m| m.from == hover));
    }

    #[test]
    fn the_course_catalogue_turns_within_its_lateral_acceleration() {
        let c = Catalog::course();
        assert_eq!(Catalog::by_name("course"), Some(c.clone()));
        assert!(Catalog::NAMES.iter().all(|n| Catalog::by_name(n).is_some()));
        let max_u = c.trims.iter().map(|t| t.u_cmd).fold(0.0, f64::max);
        assert_eq!(max_u, 10.0);
        for t in c.trims.iter().filter(|t| t.u_cmd >= 1.0 && t.r_cmd != 0.0) {
            assert!(
                t.u_cmd * t.r_cmd.abs() <= COURSE_LATERAL_M_S2 + 1e-9,
                "{t:?}"
            );
        }
        // The fast one: the same primitives, turns at up to 4 m/s^2 (twice as fast at speed).
        let f = Catalog::course_fast();
        assert_eq!(Catalog::by_name("course-fast"), Some(f.clone()));
        assert_eq!(f.trims.len(), c.trims.len());
        let links = |c: &Catalog| -> Vec<(u32, u32, u32, f64)> {
            c.maneuvers
                .iter()
                .map(|m| (m.id, m.from, m.to, m.course_step_deg))
                .collect()
        };
        assert_eq!(links(&f), links(&c));
        for (a, b) in f.trims.iter().zip(&c.trims) {
            assert!(
                a.u_cmd * a.r_cmd.abs() <= COURSE_FAST_LATERAL_M_S2 + 1e-9,
                "{a:?}"
            );
            assert!(
                a.r_cmd.abs() >= b.r_cmd.abs() && a.u_cmd == b.u_cmd,
                "{a:?} {b:?}"
            );
        }
        let turn = |c: &Catalog, u: f64| {
            c.trims
                .iter()
                .find(|t| t.u_cmd == u && t.r_cmd > 0.0)
                .map(|t| t.r_cmd)
        };
        assert_eq!((turn(&c, 5.0), turn(&f, 5.0)), (Some(0.4), Some(0.8)));
        // Every trim is entered and left, and every maneuver links trims of the catalogue.
        for t in &c.trims {
            assert!(
                c.maneuvers.iter().any(|m| m.to == t.id),
                "{t:?} is never entered"
            );
            assert!(
                c.maneuvers.iter().any(|m| m.from == t.id),
                "{t:?} is never left"
            );
        }
        for m in &c.maneuvers {
            assert!(c.trim(m.from).is_some() && c.trim(m.to).is_some());
            assert!(m.from != m.to || m.course_step_deg != 0.0, "{m:?}");
        }
        let mut links: Vec<(u32, u32, i64)> = c
            .maneuvers
            .iter()
            .map(|m| (m.from, m.to, m.course_step_deg as i64))
            .collect();
        links.sort();
        links.dedup();
        assert_eq!(links.len(), c.maneuvers.len(), "no maneuver twice");
        // The course steps come after the rest (the earlier ids keep their meaning): from
        // hover every step at 1-5 m/s, at speed the 45 and 90 deg ones, then the corners.
        let stepped: Vec<&CatalogManeuver> = c
            .maneuvers
            .iter()
            .filter(|m| m.course_step_deg != 0.0)
            .collect();
        assert_eq!(stepped.len(), 4 * (7 + 4) + 4 * COURSE_CORNERS_M_S.len());
        assert_eq!(c.maneuvers.len(), 184);
        assert_eq!(
            stepped[0].id as usize,
            c.maneuvers.len() - stepped.len() + 1
        );
        assert!(stepped
            .iter()
            .any(|m| m.from == 1 && m.course_step_deg == 180.0));
    }
}
