//! The mission's DO commands and conditions, carried out at their place in the sequence
//! as ArduPilot's AP_Mission does (see `missions::sequence`): the ones found before a
//! leg's waypoint run, one at a time, while that leg is flown; a condition holds back the
//! ones after it until it is met; the ones still waiting when the leg ends are dropped.
//!
//! Payload commands (camera, mount, servo, relay, ROI, gripper) go to the autopilot as
//! COMMAND_LONG, resent until their COMMAND_ACK ([`ma_link::command_client`]); the answer
//! is reported. A synchronous state machine fed by the control loop on every state
//! message: it never waits, so the set-points keep going out.

use ma_link::command_client::Command as CommandLong;
use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage, COMMAND_ACK_DATA};
use missions::Command;
use serde::Serialize;
use std::time::{Duration, Instant};

/// Longest wait for a command's ACK before it is reported unanswered.
pub const ACK_TIMEOUT: Duration = Duration::from_secs(5);

/// One DO command or condition of the mission, at the leg it runs on.
#[derive(Clone, Debug, PartialEq)]
pub struct Pending {
    /// The item's mission number.
    pub seq: u32,
    pub command: Command,
    /// "line 7" or "mission.items[3]".
    pub origin: String,
}

impl Pending {
    /// The DO command or condition of mission item `it`, to run.
    pub fn of(it: &missions::Item) -> Pending {
        Pending {
            seq: it.seq,
            command: it.command,
            origin: it.origin.clone(),
        }
    }
}

/// What became of one DO command (`--json` `actions`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ActionReport {
    /// The item's mission number.
    pub seq: u32,
    /// MAV_CMD number and name.
    pub command: u32,
    pub name: String,
    /// The waypoint (1-based leg of the flight) during whose leg it ran; 0 after the
    /// last.
    pub leg: usize,
    pub lap: u32,
    /// The autopilot's MAV_RESULT name ("MAV_RESULT_ACCEPTED"), "no answer", "done" for
    /// conditions met, or "dropped" when its leg ended first.
    pub result: String,
    /// Vehicle time it started and ended, s.
    pub started_s: f64,
    pub ended_s: f64,
}

impl ActionReport {
    pub fn accepted(&self) -> bool {
        matches!(self.result.as_str(), "MAV_RESULT_ACCEPTED" | "done")
    }
}

/// A command on its way to the autopilot.
struct InFlight {
    cmd: CommandLong,
    resend_at: Instant,
    deadline: Instant,
}

/// The DO commands of every leg and where the flight is in them.
pub struct Actions {
    /// Per leg of the flight: its DO commands and conditions, and its lap.
    legs: Vec<(Vec<Pending>, u32)>,
    /// Started when the last leg is reached (AP_Mission starts only the first).
    after: Option<Pending>,
    leg: usize,
    /// The flight's legs (the mission's end and its DO command come after).
    n_legs: usize,
    head: usize,
    /// When the head became the head (vehicle time, s).
    head_since_s: Option<f64>,
    in_flight: Option<InFlight>,
    /// (target system, component), (own system, component).
    ids: ((u8, u8), (u8, u8)),
    pub reports: Vec<ActionReport>,
}

/// What the control loop tells the runner each step.
#[derive(Clone, Copy, Debug)]
pub struct Where {
    /// The leg being flown (0-based over the whole flight); `legs.len()` when done.
    pub leg: usize,
    pub t_s: f64,
    /// Distance to the leg's waypoint, m.
    pub distance_m: f64,
}

impl Actions {
    pub fn new(
        legs: Vec<(Vec<Pending>, u32)>,
        after: Option<Pending>,
        target: (u8, u8),
        own: (u8, u8),
    ) -> Actions {
        Actions {
            n_legs: legs.len(),
            legs,
            after,
            leg: 0,
            head: 0,
            head_since_s: None,
            in_flight: None,
            ids: (target, own),
            reports: Vec::new(),
        }
    }

    /// Whether nothing is left to run or to wait for.
    pub fn idle(&self) -> bool {
        self.in_flight.is_none() && self.queue().is_none_or(|q| self.head >= q.len())
    }

    fn queue(&self) -> Option<&Vec<Pending>> {
        self.legs.get(self.leg).map(|(q, _)| q)
    }

    fn lap(&self) -> u32 {
        self.legs
            .get(self.leg)
            .or(self.legs.last())
            .map_or(1, |(_, lap)| *lap)
    }

    /// One step: the ACKs received since the last, and where the flight is. Returns the
    /// COMMAND_LONG to send now, if any.
    pub fn step(
        &mut self,
        at: Where,
        acks: &[COMMAND_ACK_DATA],
        now: Instant,
    ) -> Option<MavMessage> {
        while at.leg > self.leg {
            self.end_leg(at.t_s);
        }
        // The command in flight: its answer, a resend, or no answer.
        if let Some(f) = &mut self.in_flight {
            let answered = acks.iter().any(|a| f.cmd.accept(a));
            if answered || now >= f.deadline {
                let result = match f.cmd.result() {
                    Some(r) => format!("{r:?}"),
                    None => "no answer".into(),
                };
                self.in_flight = None;
                self.finish_head(result, at.t_s);
            } else if now >= f.resend_at {
                let (msg, wait) = f.cmd.request();
                f.resend_at = now + wait;
                return msg;
            } else {
                return None;
            }
        }
        loop {
            let p = self.head_item().cloned()?;
            let since = *self.head_since_s.get_or_insert(at.t_s);
            match p.command {
                Command::ConditionDelay { time_s } => {
                    if at.t_s - since < time_s {
                        return None;
                    }
                    self.finish_head("done".into(), at.t_s);
                }
                Command::ConditionDistance { distance_m } => {
                    if at.distance_m > distance_m {
                        return None;
                    }
                    self.finish_head("done".into(), at.t_s);
                }
                Command::Payload { command, params } => {
                    let Some(mav) = mav_cmd(command) else {
                        self.finish_head("not a MAV_CMD of this dialect".into(), at.t_s);
                        continue;
                    };
                    let p = params.map(|v| if v.is_finite() { v as f32 } else { 0.0 });
                    let mut cmd = CommandLong::new(self.ids.0, self.ids.1, mav, p);
                    let (msg, wait) = cmd.request();
                    self.in_flight = Some(InFlight {
                        cmd,
                        resend_at: now + wait,
                        deadline: now + ACK_TIMEOUT,
                    });
                    return msg;
                }
                // Markers and commands the guidance itself carries out (CONDITION_YAW at
                // the waypoint's hold, DO_SET_HOME for the return): done here.
                _ => self.finish_head("done".into(), at.t_s),
            }
        }
    }

    /// A ground station's jump to leg `leg` of the flight (`current::jump_target`): what
    /// the active leg still had waiting is dropped, as at a leg's end; the legs passed
    /// over run nothing (`AP_Mission::set_current_cmd` starts the DO commands from the
    /// item set current); leg `leg`'s run from its start, again after a jump back.
    pub fn jump_to(&mut self, leg: usize, t_s: f64) {
        if leg == self.leg {
            return;
        }
        self.end_leg(t_s);
        self.leg = leg.min(self.legs.len());
        self.head = 0;
        self.head_since_s = None;
    }

    /// The mission's end: the leg past the last; the DO command after it starts.
    pub fn finish(&mut self, t_s: f64) {
        while self.leg < self.legs.len() {
            self.end_leg(t_s);
        }
        if let Some(p) = self.after.take() {
            self.legs.push((vec![p], self.lap()));
        }
    }

    fn head_item(&self) -> Option<&Pending> {
        self.queue()?.get(self.head)
    }

    fn finish_head(&mut self, result: String, t_s: f64) {
        if let Some(p) = self.head_item().cloned() {
            self.report(&p, result, self.head_since_s.unwrap_or(t_s), t_s);
        }
        self.head += 1;
        self.head_since_s = None;
    }

    /// The leg is over: what is still waiting is dropped (AP_Mission).
    fn end_leg(&mut self, t_s: f64) {
        if self.in_flight.take().is_some() {
            self.finish_head("no answer before the leg ended".into(), t_s);
        }
        let rest: Vec<Pending> = self
            .queue()
            .map(|q| q.iter().skip(self.head).cloned().collect())
            .unwrap_or_default();
        for p in rest {
            self.report(&p, "dropped".into(), t_s, t_s);
        }
        self.leg += 1;
        self.head = 0;
        self.head_since_s = None;
    }

    fn report(&mut self, p: &Pending, result: String, started_s: f64, ended_s: f64) {
        let command = command_number(&p.command);
        let name = missions::command_name(command).unwrap_or("?").to_string();
        let leg = if self.leg < self.n_legs {
            self.leg + 1
        } else {
            0
        };
        if !matches!(result.as_str(), "MAV_RESULT_ACCEPTED" | "done") {
            eprintln!(
                "ma-agent: warning: {} {name} ({command}): {result}",
                p.origin
            );
        }
        self.reports.push(ActionReport {
            seq: p.seq,
            command,
            name,
            leg,
            lap: self.lap(),
            result,
            started_s,
            ended_s,
        });
    }
}

/// The MAV_CMD number of a DO command or condition.
fn command_number(c: &Command) -> u32 {
    match c {
        Command::Payload { command, .. } => *command,
        Command::ConditionDelay { .. } => 112,
        Command::ConditionDistance { .. } => 114,
        Command::ConditionYaw { .. } => 115,
        Command::ChangeSpeed { .. } => 178,
        Command::SetHome { .. } => 179,
        Command::LandStart => 189,
        Command::Jump { .. } => 177,
        _ => 0,
    }
}

fn mav_cmd(command: u32) -> Option<MavCmd> {
    num_traits::FromPrimitive::from_u32(command)
}

/// The mission's end: the DO command after the last waypoint goes out, and the answers
/// still awaited come in (at most [`ACK_TIMEOUT`]), the vehicle holding its hover.
pub(super) async fn finish(
    link: &crate::link::Link,
    runner: &mut Actions,
    legs: usize,
    t_s: f64,
) -> anyhow::Result<()> {
    runner.finish(t_s);
    let until = std::time::Instant::now() + ACK_TIMEOUT + std::time::Duration::from_secs(1);
    while !runner.idle() && std::time::Instant::now() < until {
        let acks = link.take_acks();
        let t = super::estimate(link).map_or(t_s, |e| e.t_s);
        let at = Where {
            leg: legs,
            t_s: t,
            distance_m: 0.0,
        };
        if let Some(m) = runner.step(at, &acks, std::time::Instant::now()) {
            link.send(&m).await?;
        }
        link.next_message(std::time::Duration::from_millis(100))
            .await;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::MavResult;

    fn ack(command: MavCmd, result: MavResult) -> COMMAND_ACK_DATA {
        COMMAND_ACK_DATA {
            command,
            result,
            ..Default::default()
        }
    }

    fn pending(seq: u32, command: Command) -> Pending {
        Pending {
            seq,
            command,
            origin: format!("line {}", seq + 2),
        }
    }
    const SERVO: Command = Command::Payload {
        command: 183,
        params: [9.0, 1700.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    const RELAY: Command = Command::Payload {
        command: 181,
        params: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };

    fn at(leg: usize, t_s: f64, distance_m: f64) -> Where {
        Where {
            leg,
            t_s,
            distance_m,
        }
    }

    /// A servo on leg 1 goes out at once and is reported with its answer; a relay behind
    /// a 2 s delay waits for it; what waits behind a distance the leg never reaches is
    /// dropped when the leg ends.
    #[test]
    fn commands_run_in_order_behind_their_conditions() {
        let legs = vec![
            (vec![pending(2, SERVO)], 1),
            (
                vec![
                    pending(4, Command::ConditionDelay { time_s: 2.0 }),
                    pending(5, RELAY),
                    pending(6, Command::ConditionDistance { distance_m: 1.0 }),
                    pending(7, SERVO),
                ],
                1,
            ),
        ];
        let mut a = Actions::new(legs, None, (1, 1), (255, 190));
        let t0 = Instant::now();
        let m = a
            .step(at(0, 10.0, 30.0), &[], t0)
            .expect("the servo goes out");
        assert!(
            matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_SERVO && c.param2 == 1700.0)
        );
        // Not answered yet: resent after the interval, not before.
        assert!(a.step(at(0, 10.1, 29.0), &[], t0).is_none());
        assert!(a
            .step(at(0, 11.1, 25.0), &[], t0 + Duration::from_millis(1100))
            .is_some());
        let ok = ack(MavCmd::MAV_CMD_DO_SET_SERVO, MavResult::MAV_RESULT_ACCEPTED);
        assert!(a.step(at(0, 11.2, 24.0), &[ok], t0).is_none());
        assert_eq!(a.reports[0].result, "MAV_RESULT_ACCEPTED");
        assert_eq!((a.reports[0].leg, a.reports[0].seq), (1, 2));
        // Leg 2: the delay holds the relay for 2 s.
        assert!(a.step(at(1, 20.0, 30.0), &[], t0).is_none());
        assert!(a.step(at(1, 21.9, 20.0), &[], t0).is_none());
        let m = a
            .step(at(1, 22.0, 19.0), &[], t0)
            .expect("the relay goes out");
        assert!(
            matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_RELAY)
        );
        let no = ack(MavCmd::MAV_CMD_DO_SET_RELAY, MavResult::MAV_RESULT_FAILED);
        assert!(a.step(at(1, 22.1, 18.0), &[no], t0).is_none());
        // The distance is never reached: the servo behind it is dropped at the leg's end.
        assert!(a.step(at(1, 25.0, 3.0), &[], t0).is_none());
        a.finish(26.0);
        let got: Vec<(u32, &str)> = a
            .reports
            .iter()
            .map(|r| (r.seq, r.result.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (2, "MAV_RESULT_ACCEPTED"),
                (4, "done"),
                (5, "MAV_RESULT_FAILED"),
                (6, "dropped"),
                (7, "dropped")
            ]
        );
        assert!(!a.reports[2].accepted());
    }

    /// An autopilot that never answers: reported "no answer" after the timeout, and the
    /// next command goes out.
    #[test]
    fn an_unanswered_command_times_out() {
        let legs = vec![(vec![pending(2, SERVO), pending(3, RELAY)], 1)];
        let mut a = Actions::new(legs, Some(pending(9, SERVO)), (1, 1), (255, 190));
        let t0 = Instant::now();
        assert!(a.step(at(0, 0.0, 9.0), &[], t0).is_some());
        let m = a
            .step(at(0, 6.0, 9.0), &[], t0 + ACK_TIMEOUT)
            .expect("next command");
        assert!(
            matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_RELAY)
        );
        assert_eq!(a.reports[0].result, "no answer");
        let ok = ack(MavCmd::MAV_CMD_DO_SET_RELAY, MavResult::MAV_RESULT_ACCEPTED);
        assert!(a.step(at(0, 6.1, 9.0), &[ok], t0 + ACK_TIMEOUT).is_none());
        // The mission's end: the command after the last waypoint starts.
        a.finish(7.0);
        let m = a
            .step(at(1, 7.0, 0.0), &[], t0 + ACK_TIMEOUT)
            .expect("after");
        assert!(
            matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_SERVO)
        );
        assert!(!a.idle());
    }
}
