//! The course heading a mission starts on (course frame). In hover the course heading is
//! the agent's to choose: there is no velocity to turn, and the yaw target follows it.
//! From a course heading psi the library reaches the courses psi + k step without a turn
//! (`Library::course_lattice_rad`: 22.5 deg for `ardupilot-heli`), so a leg whose line falls
//! between two of them is flown off its line and mended by further steps. Before the first
//! set-point the course is turned by the offset, within half a step of the yaw, whose
//! open-loop plan of the whole mission (each leg with the table it is flown with, from
//! where the plan of the last one left it: `Guidance::plan_legs_s`) is quickest. The candidates
//! are the yaw and the offsets that put one leg's line exactly on the lattice.

use super::estimate;
use super::summary::{FlyOptions, StartPlan};
use crate::frame::Commander;
use crate::guidance::Guidance;
use crate::legs::Leg;
use crate::link::Link;
use automaton::frame::Pose;
use automaton::Library;

/// Smallest gain, s, for which the course is turned off the yaw.
const MIN_GAIN_S: f64 = 0.05;
/// The share of each waypoint's radius the mission plan has to enter: the whole circle. With
/// the pass-through members' 0.8 (`guidance::rollout`'s) the SITL flew 14 missions 0.89 s
/// slower a mission [-0.30, +2.10], with 3 captures against 1 (`docs/results.md`, stop 49).
const ALIGN_CIRCLE_OF_RADIUS: f64 = 1.0;
/// Fastest the vehicle may be moving for the course to be chosen, m/s.
const HOVER_MAX_M_S: f64 = 0.5;

/// Turns the commander's course heading to the offset whose plan of the legs still to fly
/// is quickest (course frame, hovering, with tables; unless `--no-align-course`); says so
/// on stderr. Returns what it chose (the yaw itself if no offset gains
/// [`MIN_GAIN_S`]), for the summary.
pub(super) fn start_course(
    opts: &FlyOptions,
    commander: &mut Commander,
    guidance: &Guidance,
    lib: &Library,
    link: &Link,
) -> Option<StartPlan> {
    let e = estimate(link).filter(|_| opts.align_course)?;
    let hovering = e.u_m_s.hypot(e.v_m_s) <= HOVER_MAX_M_S;
    let step = lib
        .course_lattice_rad()
        .filter(|_| hovering && commander.frame() == automaton::frame::CommandFrame::Course)?;
    let yaw = e.heading_rad;
    let all = guidance.leg()..guidance.legs().len();
    let plan = |offset: f64| {
        let start = Pose::new(e.north_m, e.east_m, yaw + offset);
        guidance.plan_legs_s(all.clone(), start, lib.hover, ALIGN_CIRCLE_OF_RADIUS)
    };
    let at_yaw = plan(0.0)?;
    let legs = &guidance.legs()[guidance.leg()..];
    let (offset, best) = leg_offsets(legs, (e.north_m, e.east_m), yaw, step)
        .into_iter()
        .filter_map(|o| plan(o).map(|t| (o, t)))
        .fold((0.0, at_yaw), |b, c| if c.1 < b.1 { c } else { b });
    let gain_s = at_yaw - best;
    let (offset, planned_s) = if gain_s < MIN_GAIN_S {
        (0.0, at_yaw)
    } else {
        (offset, best)
    };
    if offset != 0.0 {
        commander.restart_course(yaw + offset, e.t_s);
        eprintln!(
            "ma-agent: course heading started {:+.1} deg off the yaw: the mission planned in {planned_s:.2} s, {gain_s:.2} s quicker",
            offset.to_degrees(),
        );
    }
    Some(StartPlan {
        course_offset_deg: offset.to_degrees(),
        planned_mission_s: planned_s,
    })
}

/// The offsets from `yaw`, in [-step/2, step/2), that put one leg's line (from `from`,
/// then waypoint to waypoint; legs under 1 m left out) on the course lattice.
fn leg_offsets(legs: &[Leg], from: (f64, f64), yaw: f64, step: f64) -> Vec<f64> {
    let mut at = from;
    let mut out = Vec::new();
    for l in legs {
        let (dn, de) = (l.north_m - at.0, l.east_m - at.1);
        if dn.hypot(de) > 1.0 {
            let a = (de.atan2(dn) - yaw).rem_euclid(step);
            out.push(if a >= step / 2.0 { a - step } else { a });
        }
        at = (l.north_m, l.east_m);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(north_m: f64, east_m: f64) -> Leg {
        Leg {
            north_m,
            east_m,
            alt_m: 10.0,
            radius_m: 1.0,
            hold_s: 0.0,
            pass_through: true,
        }
    }

    #[test]
    fn each_leg_offers_the_offset_that_puts_its_line_on_the_lattice() {
        // The zigzag (missions/zigzag.waypoints): legs at 36.9, -56.3, +56.3, -56.3 deg.
        let legs = [
            leg(8.0, 6.0),
            leg(16.0, -6.0),
            leg(24.0, 6.0),
            leg(32.0, -6.0),
        ];
        let deg = |v: Vec<f64>| v.iter().map(|o| o.to_degrees()).collect::<Vec<_>>();
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 0.05);
        // 45 deg steps from a yaw of 0: +45 is 8.1 deg off the first, 45 + 11.3 = 56.3.
        let o = deg(leg_offsets(&legs, (0.0, 0.0), 0.0, 45f64.to_radians()));
        assert!(close(&o, &[-8.13, -11.31, 11.31, -11.31]), "{o:?}");
        // 22.5 deg steps: the three last legs' offsets agree within 0.12 deg (their turns
        // of 112.6 deg are five steps), so one start puts them all on the lattice.
        let o = deg(leg_offsets(&legs, (0.0, 0.0), 0.0, 22.5f64.to_radians()));
        assert!(close(&o, &[-8.13, 11.19, -11.19, 11.19]), "{o:?}");
        // From a yaw of 30 deg, relative to it; a leg under 1 m is left out.
        let o = deg(leg_offsets(
            &legs[..2],
            (7.5, 5.8),
            30f64.to_radians(),
            45f64.to_radians(),
        ));
        assert_eq!(o.len(), 1);
        assert!((o[0] - (-56.31 - 30.0 + 90.0)).abs() < 0.05, "{o:?}");
    }

    #[test]
    fn the_course_lattice_is_the_finest_course_step_at_speed() {
        use cost_tables::defaults::Builtin;
        let lattice = |b: Builtin| b.load().unwrap().course_lattice_rad().map(f64::to_degrees);
        assert_eq!(lattice(Builtin::ArduPilotHeli), Some(ARDUPILOT_LATTICE_DEG));
        // The bundled simulator's libraries are flown in the body frame: no course steps.
        assert_eq!(lattice(Builtin::Envelope), None);
        assert_eq!(lattice(Builtin::Paper), None);
    }

    /// The built-in `ardupilot-heli`'s finest course step at speed, deg.
    const ARDUPILOT_LATTICE_DEG: f64 = 22.5;
}
