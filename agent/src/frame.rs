//! The command frame at the link ([`CommandFrame`], stated in `automaton::frame`): the
//! estimate the guidance sees and the set-points it sends, in the frame the library was
//! characterized in. `Body`: the estimate as measured, body velocity and yaw rate out.
//! `Course`: heading, (u, v) and r about the course heading the agent integrates
//! ([`CourseHeading`]), NED velocity with that heading as yaw target out; with the
//! library's `command_shaping`, that velocity shaped here first ([`VelocityShaper`]).

use crate::guidance::Estimate;
use crate::link::Link;
use crate::shaping::VelocityShaper;
use anyhow::Result;
use automaton::frame::{
    heading_frame_from_ned, ned_from_heading_frame, wrap_pi, CommandFrame, CourseHeading,
};

/// The estimate `e` (heading frame = the nose) seen about the course heading `course_rad`
/// turning at `r_rad_s`: the same position and NED velocity.
pub fn in_course_frame(e: Estimate, course_rad: f64, r_rad_s: f64) -> Estimate {
    let (vn, ve) = ned_from_heading_frame(e.heading_rad, e.u_m_s, e.v_m_s);
    let (u, v) = heading_frame_from_ned(course_rad, vn, ve);
    Estimate {
        heading_rad: wrap_pi(course_rad),
        u_m_s: u,
        v_m_s: v,
        r_rad_s,
        ..e
    }
}

/// Estimates in and set-points out, in one command frame.
#[derive(Clone, Debug)]
pub struct Commander {
    frame: CommandFrame,
    course: Option<CourseHeading>,
    last_t_s: f64,
    feedforward: bool,
    shaper: Option<VelocityShaper>,
    /// The last estimate's NED velocity, m/s, kept while shaping: where it starts again.
    last_vel_ned: [f64; 2],
}

impl Commander {
    pub fn new(frame: CommandFrame) -> Self {
        Commander {
            frame,
            course: None,
            last_t_s: 0.0,
            feedforward: false,
            shaper: None,
            last_vel_ned: [0.0; 2],
        }
    }

    /// The commander a library is flown with: its frame, its feed-forward, its shaping.
    pub fn of_library(meta: &automaton::library::Meta) -> Self {
        Commander::new(meta.command_frame)
            .with_feedforward(meta.accel_feedforward)
            .with_shaping(meta.command_shaping)
    }

    /// Course frame: the commanded velocity is shaped within these limits and sent with
    /// its acceleration (`Meta::command_shaping`); no effect in the body frame.
    pub fn with_shaping(mut self, shaping: Option<automaton::library::Shaping>) -> Self {
        self.shaper = shaping
            .filter(|_| self.frame == CommandFrame::Course)
            .map(VelocityShaper::new);
        self
    }

    /// Course frame: each set-point also carries the commanded velocity's acceleration
    /// (`Meta::accel_feedforward`); no effect in the body frame.
    pub fn with_feedforward(mut self, on: bool) -> Self {
        self.feedforward = on && self.frame == CommandFrame::Course;
        self
    }

    pub fn frame(&self) -> CommandFrame {
        self.frame
    }

    /// The estimate in the command frame. The course heading starts at the first
    /// estimate's yaw.
    pub fn estimate(&mut self, e: Estimate) -> Estimate {
        self.last_t_s = e.t_s;
        if self.shaper.is_some() {
            let (vn, ve) = ned_from_heading_frame(e.heading_rad, e.u_m_s, e.v_m_s);
            self.last_vel_ned = [vn, ve];
        }
        match self.frame {
            CommandFrame::Body => e,
            CommandFrame::Course => {
                let c = self
                    .course
                    .get_or_insert_with(|| CourseHeading::new(e.heading_rad, e.t_s));
                let psi = c.at(e.t_s);
                in_course_frame(e, psi, c.rate())
            }
        }
    }

    /// The estimate in the command frame, if there is one.
    pub fn estimate_opt(&mut self, e: Option<Estimate>) -> Option<Estimate> {
        e.map(|e| self.estimate(e))
    }

    /// Sends the velocity-control-system command (u, v along the frame's heading, vz down,
    /// r its rate), answering the last estimate.
    pub async fn velocity(&mut self, link: &Link, u: f64, v: f64, vz: f64, r: f64) -> Result<()> {
        match self.frame {
            CommandFrame::Body => link.velocity_body(u, v, vz, r).await,
            CommandFrame::Course => {
                let Some(c) = self.course.as_mut() else {
                    // No estimate yet: nothing to hold a course about; hover.
                    return link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                };
                let psi = c.at(self.last_t_s);
                c.command(r);
                match self.shaper.as_mut() {
                    None => {
                        link.velocity_course(psi, [u, v, vz], c.rate(), self.feedforward)
                            .await
                    }
                    Some(shaper) => {
                        let command = (psi, [u, v, vz], c.rate());
                        link.velocity_course_shaped(
                            command,
                            shaper,
                            self.last_t_s,
                            self.last_vel_ned,
                        )
                        .await
                    }
                }
            }
        }
    }

    /// The course (course frame only) starts again at `psi_rad`, not turning.
    pub fn restart_course(&mut self, psi_rad: f64, t_s: f64) {
        if let Some(s) = self.shaper.as_mut() {
            s.reset();
        }
        if self.frame == CommandFrame::Course {
            self.course = Some(CourseHeading::new(psi_rad, t_s));
            self.last_t_s = t_s;
        }
    }

    /// The course (course frame only) steps by `step_rad` now, at the last estimate's
    /// time: a maneuver with a course step starts (`Maneuver::course_step_deg`). The
    /// next estimate is seen about the new course.
    pub fn step_course(&mut self, step_rad: f64) {
        if let Some(c) = self.course.as_mut().filter(|_| step_rad.is_finite()) {
            c.step(self.last_t_s, step_rad);
        }
    }

    /// A set-point other than a velocity (a position target) went out: the course holds.
    pub fn hold_course(&mut self) {
        if let Some(s) = self.shaper.as_mut() {
            s.reset();
        }
        if let Some(c) = self.course.as_mut() {
            c.at(self.last_t_s);
            c.command(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(heading_rad: f64, u: f64, v: f64) -> Estimate {
        Estimate {
            t_s: 1.0,
            north_m: 3.0,
            east_m: 4.0,
            alt_m: 10.0,
            heading_rad,
            u_m_s: u,
            v_m_s: v,
            r_rad_s: 0.7,
        }
    }

    #[test]
    fn the_course_frame_keeps_the_ned_velocity_and_position() {
        // Nose east, flying north at 2 m/s (body: u 0, v -2); course north: u 2, v 0.
        let e = in_course_frame(est(std::f64::consts::FRAC_PI_2, 0.0, -2.0), 0.0, 0.3);
        assert!(
            (e.u_m_s - 2.0).abs() < 1e-12 && e.v_m_s.abs() < 1e-12,
            "{e:?}"
        );
        assert_eq!(
            (e.north_m, e.east_m, e.heading_rad, e.r_rad_s),
            (3.0, 4.0, 0.0, 0.3)
        );
    }

    #[test]
    fn the_course_heading_turns_at_the_commanded_rate_in_vehicle_time() {
        let mut c = CourseHeading::new(1.0, 10.0);
        c.command(0.5);
        assert_eq!(c.at(12.0), 2.0);
        assert_eq!(c.at(11.0), 2.0, "time never runs backwards");
        c.command(f64::NAN);
        assert_eq!(
            (c.at(20.0), c.rate()),
            (2.0, 0.0),
            "a non-finite rate holds"
        );
    }

    #[test]
    fn a_course_step_turns_the_frame_at_once_and_keeps_the_rate() {
        // Flying north at 3 m/s, course north turning at 0.2 rad/s; the course steps
        // +90 deg: the same NED velocity is now 3 m/s to the left of the course.
        let mut k = Commander::new(CommandFrame::Course);
        let e = Estimate {
            r_rad_s: 0.0,
            ..est(0.0, 3.0, 0.0)
        };
        k.estimate(e);
        k.course.as_mut().unwrap().command(0.2);
        k.step_course(std::f64::consts::FRAC_PI_2);
        let seen = k.estimate(e);
        assert!((seen.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(
            seen.u_m_s.abs() < 1e-12 && (seen.v_m_s + 3.0).abs() < 1e-12,
            "{seen:?}"
        );
        assert_eq!(seen.r_rad_s, 0.2, "the course rate goes on");
        // Nothing to step in the body frame, or without an estimate yet.
        let mut b = Commander::new(CommandFrame::Body);
        b.step_course(1.0);
        assert_eq!(b.estimate(e), e);
        let mut fresh = Commander::new(CommandFrame::Course);
        fresh.step_course(1.0);
        assert_eq!(fresh.estimate(e).heading_rad, 0.0);
    }

    #[test]
    fn the_body_frame_is_the_estimate_as_measured() {
        let mut k = Commander::new(CommandFrame::Body);
        let e = est(0.4, 1.0, 0.5);
        assert_eq!(k.estimate(e), e);
    }
}
