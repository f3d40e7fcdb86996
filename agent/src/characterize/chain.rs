//! Chained runs (`--chain`): what to fly next, and whether the box has room for it.
//!
//! Without chaining every run starts from a hover repositioned so that its nominal path is
//! centred on home: most of a campaign's vehicle time is spent flying back to start points.
//! Chained, a maneuver steps from the trim the last one settled in, `dwell_s` after its
//! settling point, when the predicted path (the maneuver, then braking to a hover) stays in
//! the box; else the start trim is flown from wherever the vehicle is until settled in its
//! band (at most `settle_s`); only when neither fits does the vehicle reposition. The
//! measurement is the same either way: from the step, in the heading frame at the step,
//! until settled in the end trim's band.

use super::safety::{SafetyBox, BOX_MARGIN_M, MANEUVER_PATH_S};
use crate::guidance::Estimate;
use automaton::catalog::CatalogTrim;

/// The acceleration the box check lets the velocity slew towards each command at, m/s^2:
/// a little below the slowest measured (ArduPilot trad-heli GUIDED, hover to 10 m/s in
/// 4.32 s, 2.3 m/s^2; `cost-tables/library/ardupilot-heli-characterized.md`), so that braking distances
/// are over- rather than under-estimated.
pub(super) const SLEW_M_S2: f64 = 2.0;

/// Prediction step, s.
const DT_S: f64 = 0.05;

/// Where the vehicle is and how it moves: position, command-frame heading and NED velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Pose {
    pub(super) north_m: f64,
    pub(super) east_m: f64,
    pub(super) heading_rad: f64,
    pub(super) vn_m_s: f64,
    pub(super) ve_m_s: f64,
}

impl Pose {
    /// The pose of a command-frame state sample (its heading is the frame's).
    pub(super) fn of(e: &Estimate) -> Pose {
        let (s, c) = e.heading_rad.sin_cos();
        Pose {
            north_m: e.north_m,
            east_m: e.east_m,
            heading_rad: e.heading_rad,
            vn_m_s: c * e.u_m_s - s * e.v_m_s,
            ve_m_s: s * e.u_m_s + c * e.v_m_s,
        }
    }

    /// One prediction step under command (u, v, r): the velocity slews towards the
    /// command at [`SLEW_M_S2`], the heading turns at r.
    fn advance(&mut self, (u, v, r): (f64, f64, f64)) {
        let (s, c) = self.heading_rad.sin_cos();
        let (dn, de) = (c * u - s * v - self.vn_m_s, s * u + c * v - self.ve_m_s);
        let d = dn.hypot(de);
        let k = if d > SLEW_M_S2 * DT_S {
            SLEW_M_S2 * DT_S / d
        } else {
            1.0
        };
        self.vn_m_s += k * dn;
        self.ve_m_s += k * de;
        self.north_m += self.vn_m_s * DT_S;
        self.east_m += self.ve_m_s * DT_S;
        self.heading_rad += r * DT_S;
    }
}

/// One part of a plan: `cmd` for `secs`, the course stepping by `step_rad` at its start.
#[derive(Clone, Copy, Debug)]
pub(super) struct Segment<'a> {
    pub(super) cmd: &'a CatalogTrim,
    pub(super) step_rad: f64,
    pub(super) secs: f64,
}

/// Whether flying `plan` from `pose`, then braking to a hover, keeps the predicted path
/// inside `bx` less its margins.
pub(super) fn fits(bx: &SafetyBox, pose: Pose, plan: &[Segment]) -> bool {
    let (lim_n, lim_e) = (bx.north_m - BOX_MARGIN_M, bx.east_m - BOX_MARGIN_M);
    let inside = |p: &Pose| p.north_m.abs() <= lim_n && p.east_m.abs() <= lim_e;
    let mut p = pose;
    if !inside(&p) {
        return false;
    }
    for seg in plan {
        p.heading_rad += seg.step_rad;
        let cmd = (seg.cmd.u_cmd, seg.cmd.v_cmd, seg.cmd.r_cmd);
        for _ in 0..(seg.secs / DT_S).ceil() as usize {
            p.advance(cmd);
            if !inside(&p) {
                return false;
            }
        }
    }
    let stop_steps = (p.vn_m_s.hypot(p.ve_m_s) / (SLEW_M_S2 * DT_S)).ceil() as usize + 1;
    for _ in 0..stop_steps {
        p.advance((0.0, 0.0, 0.0));
        if !inside(&p) {
            return false;
        }
    }
    true
}

/// A maneuver run still to fly: its start and end trims and course step.
#[derive(Clone, Copy, Debug)]
pub(super) struct Todo<'a> {
    pub(super) from: &'a CatalogTrim,
    pub(super) to: &'a CatalogTrim,
    pub(super) step_rad: f64,
}

/// How the chosen run starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Start {
    /// Step from the trim the vehicle is settled in, after the dwell.
    Chained,
    /// Fly the start trim for `settle_s` from here, then step.
    FromHere,
    /// Reposition to the run's start point first (the unchained protocol).
    Reposition,
}

/// The run to fly next (an index into `todo`) and how it starts, or None when none is left.
///
/// Chained runs first: among those stepping from `settled_in` that fit, the one whose end
/// trim has the most runs left to step from it (so the chain goes on), then the earliest.
/// Then runs flown from here, preferring start trims with the most runs left from them;
/// else the earliest such run is repositioned for.
pub(super) fn choose(
    todo: &[Todo],
    settled_in: Option<u32>,
    pose: Option<Pose>,
    bx: &SafetyBox,
    (dwell_s, settle_s): (f64, f64),
) -> Option<(usize, Start)> {
    let left_from = |trim: u32, except: usize| {
        let from = todo.iter().enumerate();
        from.filter(|&(j, t)| j != except && t.from.id == trim)
            .count()
    };
    fn plan<'a>(t: &Todo<'a>, hold_s: f64) -> [Segment<'a>; 2] {
        [
            Segment {
                cmd: t.from,
                step_rad: 0.0,
                secs: hold_s,
            },
            Segment {
                cmd: t.to,
                step_rad: t.step_rad,
                secs: MANEUVER_PATH_S,
            },
        ]
    }
    let best = |start: Start, hold_s: f64, score: &dyn Fn(usize, &Todo) -> usize| {
        let pose = pose?;
        let ok = todo.iter().enumerate().filter(|&(_, t)| {
            (start != Start::Chained || Some(t.from.id) == settled_in)
                && fits(bx, pose, &plan(t, hold_s))
        });
        // Highest score, then the earliest.
        ok.max_by_key(|&(i, t)| (score(i, t), std::cmp::Reverse(i)))
            .map(|(i, _)| (i, start))
    };
    if todo.is_empty() {
        return None;
    }
    best(Start::Chained, dwell_s, &|i, t| left_from(t.to.id, i))
        .or_else(|| {
            best(Start::FromHere, settle_s, &|_, t| {
                left_from(t.from.id, usize::MAX)
            })
        })
        .or(Some((0, Start::Reposition)))
}

/// Whether a trim's run (`settle_s` then `window_s` in it) fits from `pose`.
pub(super) fn trim_fits(bx: &SafetyBox, pose: Option<Pose>, t: &CatalogTrim, secs: f64) -> bool {
    let seg = Segment {
        cmd: t,
        step_rad: 0.0,
        secs,
    };
    pose.is_some_and(|p| fits(bx, p, &[seg]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trim(id: u32, u: f64, r: f64) -> CatalogTrim {
        CatalogTrim {
            id,
            description: String::new(),
            u_cmd: u,
            v_cmd: 0.0,
            r_cmd: r,
        }
    }

    fn at(north_m: f64, heading_deg: f64, speed_m_s: f64) -> Pose {
        let h = heading_deg.to_radians();
        Pose {
            north_m,
            east_m: 0.0,
            heading_rad: h,
            vn_m_s: speed_m_s * h.cos(),
            ve_m_s: speed_m_s * h.sin(),
        }
    }

    #[test]
    fn the_box_check_counts_the_braking_distance() {
        let bx: SafetyBox = "60,60,5,30".parse().unwrap();
        let fast = trim(8, 10.0, 0.0);
        let seg = |secs| Segment {
            cmd: &fast,
            step_rad: 0.0,
            secs,
        };
        // At 10 m/s from home: 2 s more is 20 m, braking 25 m more: inside 55 m.
        assert!(fits(&bx, at(0.0, 0.0, 10.0), &[seg(2.0)]));
        // 4 s more is 40 m, then 25 m of braking: past the 55 m margin.
        assert!(!fits(&bx, at(0.0, 0.0, 10.0), &[seg(4.0)]));
        // From 20 m north heading south, the same run has room.
        assert!(fits(&bx, at(20.0, 180.0, 10.0), &[seg(4.0)]));
        // A course step of 180 deg turns it round.
        let back = Segment {
            step_rad: std::f64::consts::PI,
            ..seg(4.0)
        };
        // From hover 30 m north: 16 m accelerating and 16 m braking.
        assert!(fits(&bx, at(30.0, 0.0, 0.0), &[back]));
        assert!(!fits(&bx, at(30.0, 0.0, 0.0), &[seg(4.0)]));
    }

    #[test]
    fn a_chain_goes_on_from_the_trim_it_settled_in_and_repositions_only_without_room() {
        let bx: SafetyBox = "60,60,5,30".parse().unwrap();
        let (hover, slow, fast) = (trim(1, 0.0, 0.0), trim(2, 1.0, 0.0), trim(3, 10.0, 0.0));
        let todo = [
            Todo {
                from: &hover,
                to: &fast,
                step_rad: 0.0,
            },
            Todo {
                from: &slow,
                to: &hover,
                step_rad: 0.0,
            },
            Todo {
                from: &hover,
                to: &slow,
                step_rad: 0.0,
            },
        ];
        let times = (1.0, 4.0);
        // Settled in hover at home: both hover runs fit; the one ending in `slow` goes on.
        let home = Some(at(0.0, 0.0, 0.0));
        assert_eq!(
            choose(&todo, Some(1), home, &bx, times),
            Some((2, Start::Chained))
        );
        // Settled in `slow` near the north wall facing south: its run steps from it.
        let near = Some(at(50.0, 180.0, 1.0));
        assert_eq!(
            choose(&todo, Some(2), near, &bx, times),
            Some((1, Start::Chained))
        );
        // Near the wall facing it, the run to 10 m/s fits neither chained nor from here.
        let facing = Some(at(40.0, 0.0, 0.0));
        assert_eq!(
            choose(&todo[..1], Some(1), facing, &bx, times),
            Some((0, Start::Reposition))
        );
        // Not settled in a trim: from here, the earliest of equally busy start trims.
        assert_eq!(
            choose(&todo[1..], None, facing, &bx, times),
            Some((0, Start::FromHere))
        );
        // Without a pose (the campaign's start), reposition.
        assert_eq!(
            choose(&todo, None, None, &bx, times),
            Some((0, Start::Reposition))
        );
        assert_eq!(choose(&[], Some(1), home, &bx, times), None);
    }
}
