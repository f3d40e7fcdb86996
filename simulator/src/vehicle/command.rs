//! Commands (COMMAND_LONG / COMMAND_INT) and the state changes they ask for: modes, the
//! motor interlock, arming and take-off, with ArduCopter's results and STATUSTEXT reasons;
//! and the routing of incoming messages (which are for us, FTP refused).

use super::*;

/// The target system of the messages the vehicle handles.
fn target_system(msg: &MavMessage) -> Option<u8> {
    Some(match msg {
        MavMessage::COMMAND_LONG(m) => m.target_system,
        MavMessage::COMMAND_INT(m) => m.target_system,
        MavMessage::SET_MODE(m) => m.target_system,
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => m.target_system,
        MavMessage::RC_CHANNELS_OVERRIDE(m) => m.target_system,
        MavMessage::PARAM_REQUEST_LIST(m) => m.target_system,
        MavMessage::PARAM_REQUEST_READ(m) => m.target_system,
        MavMessage::PARAM_SET(m) => m.target_system,
        MavMessage::FILE_TRANSFER_PROTOCOL(m) => m.target_system,
        MavMessage::MISSION_COUNT(m) => m.target_system,
        MavMessage::MISSION_ITEM_INT(m) => m.target_system,
        MavMessage::MISSION_ITEM(m) => m.target_system,
        MavMessage::MISSION_REQUEST_LIST(m) => m.target_system,
        MavMessage::MISSION_REQUEST_INT(m) => m.target_system,
        MavMessage::MISSION_REQUEST(m) => m.target_system,
        MavMessage::MISSION_CLEAR_ALL(m) => m.target_system,
        MavMessage::MISSION_SET_CURRENT(m) => m.target_system,
        MavMessage::SETUP_SIGNING(m) => m.target_system,
        _ => return None,
    })
}

/// This vehicle has no MAVLink FTP server: answer every FTP request with a NAK (file not
/// found for opens, unknown command otherwise), so ground stations that try FTP first (MAVProxy
/// fetches parameters through `@PARAM/param.pck`) fall back to the PARAM protocol at once.
fn ftp_refusal(f: &FILE_TRANSFER_PROTOCOL_DATA) -> Option<MavMessage> {
    const OP_TERMINATE: u8 = 1;
    const OP_RESET: u8 = 2;
    const OP_OPEN_RO: u8 = 4;
    const OP_ACK: u8 = 128;
    const OP_NAK: u8 = 129;
    const ERR_UNKNOWN_COMMAND: u8 = 7;
    const ERR_FILE_NOT_FOUND: u8 = 10;
    let req = &f.payload;
    let opcode = req[3];
    if opcode == OP_ACK || opcode == OP_NAK {
        return None;
    }
    let seq = u16::from_le_bytes([req[0], req[1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = req[2];
    payload[5] = opcode;
    if opcode == OP_TERMINATE || opcode == OP_RESET {
        payload[3] = OP_ACK;
    } else {
        payload[3] = OP_NAK;
        payload[4] = 1;
        payload[12] = if opcode == OP_OPEN_RO {
            ERR_FILE_NOT_FOUND
        } else {
            ERR_UNKNOWN_COMMAND
        };
    }
    Some(MavMessage::FILE_TRANSFER_PROTOCOL(
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 0,
            target_component: 0,
            payload,
        },
    ))
}

/// What an accepted SETUP_SIGNING asks of every link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SigningChange {
    /// Sign with this key from now on.
    Key([u8; 32]),
    /// Signing off (an all-zero key with a zero initial timestamp).
    Off,
}

impl Vehicle {
    /// SETUP_SIGNING as `GCS_MAVLINK::handle_setup_signing` (`GCS_Signing.cpp`): ignored
    /// when addressed to another system; refused while armed with "ERROR: Won't setup
    /// signing when armed" (so a peer on the radio cannot lock the operator out in flight;
    /// the all-zero key cannot turn signing off then either); otherwise the key for every
    /// link at once, off when key and initial timestamp are all zero (`load_signing_key`).
    /// The link applies the change. A frame that reaches here passed the link's signature
    /// check: with signing on, an unsigned SETUP_SIGNING is never seen.
    pub fn setup_signing(&mut self, peer: Peer, s: &SETUP_SIGNING_DATA) -> Option<SigningChange> {
        if !self.addressed_to_me(s.target_system) {
            return None;
        }
        if self.armed {
            // To the sender's link only (`GCS_MAVLINK::send_text`), with the severity the
            // SITL sends (WARNING) and the text of its source.
            self.outbox.push(Outgoing::to(
                peer.link,
                MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                    severity: MavSeverity::MAV_SEVERITY_WARNING,
                    text: "ERROR: Won't setup signing when armed".into(),
                    id: 0,
                    chunk_seq: 0,
                }),
            ));
            return None;
        }
        let off = s.initial_timestamp == 0 && s.secret_key.iter().all(|&b| b == 0);
        Some(if off {
            SigningChange::Off
        } else {
            SigningChange::Key(s.secret_key)
        })
    }

    fn addressed_to_me(&self, target_system: u8) -> bool {
        target_system == 0 || target_system == self.cfg.system_id
    }

    /// ArduPilot's `GCS_MAVLINK::accept_packet`: with MAV_OPTIONS bit 0 set, only messages
    /// from MAV_GCS_SYSID, from our own system id (a companion computer) and the radio's
    /// RADIO_STATUS / RADIO are used; everything else is ignored, commands and mission
    /// uploads included.
    pub fn accepts(&self, peer: Peer, msg: &MavMessage) -> bool {
        let enforce = self.params.gcs_only();
        !enforce
            || peer.system == self.cfg.system_id
            || peer.system as f32 == self.params.gcs_sysid()
            || matches!(msg, MavMessage::RADIO_STATUS(_) | MavMessage::RADIO(_))
    }

    /// Handle one received message.
    pub fn handle(&mut self, peer: Peer, msg: &MavMessage) {
        let now = self.time_s();
        // Messages addressed to another system are not ours (0 is broadcast).
        if let Some(t) = target_system(msg) {
            if !self.addressed_to_me(t) {
                return;
            }
        }
        match msg {
            MavMessage::COMMAND_LONG(c) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                let mark = self.outbox.len();
                if let Some(r) = self.command(peer, c.command, p, None) {
                    self.command_ack_at(mark, peer, c.command, r);
                }
            }
            MavMessage::COMMAND_INT(c) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                let mark = self.outbox.len();
                if let Some(r) = self.command(peer, c.command, p, Some(c)) {
                    self.command_ack_at(mark, peer, c.command, r);
                }
            }
            MavMessage::SET_MODE(m) => {
                let mark = self.outbox.len();
                let r = self.mode_request(m.custom_mode);
                // ArduPilot answers SET_MODE with a COMMAND_ACK whose `command` is the message
                // id 11, which the mavlink crate's MavCmd enum cannot carry; we answer with
                // DO_SET_MODE (176). Clients should confirm the mode from the next HEARTBEAT.
                self.command_ack_at(mark, peer, MavCmd::MAV_CMD_DO_SET_MODE, r);
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) => self.position_target(t),
            MavMessage::RC_CHANNELS_OVERRIDE(_)
                if !self.cfg.lenient && peer.system as f32 != self.params.gcs_sysid() => {}
            MavMessage::RC_CHANNELS_OVERRIDE(rc) => match rc.chan8_raw {
                u16::MAX => {}
                0 => {
                    self.rc8_override = None;
                    self.rc8_changed(1000);
                }
                pwm => {
                    self.rc8_override = Some((pwm, now));
                    self.rc8_changed(pwm);
                }
            },
            MavMessage::PARAM_REQUEST_LIST(_) => {
                for i in 0..self.params.len() {
                    self.outbox
                        .push(Outgoing::to(peer.link, self.params.value_msg(i)));
                }
            }
            MavMessage::PARAM_REQUEST_READ(m) => {
                if let Some(v) = self.params.read(m) {
                    self.outbox.push(Outgoing::to(peer.link, v));
                }
            }
            MavMessage::PARAM_SET(m) => {
                // ArduPilot takes every parameter this vehicle has while armed and in
                // flight too (measured on its SITL: MAV_SYSID, FRAME_CLASS, H_RSC_*,
                // ARMING_CHECK, MAV_GCS_SYSID all echoed); FRAME_CLASS acts at reboot.
                if let Some((id, v)) = self.params.write(m) {
                    if id == params::P::MavSysid {
                        // In use at once: the next HEARTBEAT comes from the new id.
                        self.cfg.system_id = self.params.get(id) as u8;
                    }
                    // ArduPilot broadcasts the new value to every link.
                    self.outbox.push(Outgoing::all(v));
                }
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                if let Some(reply) = ftp_refusal(f) {
                    self.outbox.push(Outgoing::to(peer.link, reply));
                }
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                self.outbox.push(Outgoing::to(
                    peer.link,
                    MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (self.time_s() * 1e9) as i64,
                        ts1: t.ts1,
                        target_system: peer.system,
                        target_component: peer.component,
                    }),
                ));
            }
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ITEM(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
            | MavMessage::MISSION_SET_CURRENT(_) => {
                let home = self.home_item();
                let out = self.missions.handle(peer, msg, now, home);
                self.outbox.extend(out);
            }
            _ => {}
        }
    }

    pub(super) fn mode_request(&mut self, custom_mode: u32) -> MavResult {
        match Mode::from_number(custom_mode) {
            Some(m) => match self.set_mode(m) {
                Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                Err(why) => {
                    self.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &format!("Mode change to {} failed: {why}", m.name()),
                    );
                    MavResult::MAV_RESULT_FAILED
                }
            },
            None => {
                self.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    &format!("Mode change to {custom_mode} failed: unknown or unsupported mode"),
                );
                MavResult::MAV_RESULT_FAILED
            }
        }
    }

    pub(super) fn rc8_changed(&mut self, pwm: u16) {
        // ArduPilot's 3-position switch: low < 1200 < middle < 1800 < high; the motor
        // interlock is on in middle and high.
        let on = pwm >= 1200;
        self.set_interlock(on);
    }

    pub(super) fn set_interlock(&mut self, on: bool) {
        if on == self.interlock_on {
            return;
        }
        self.interlock_on = on;
        if self.cfg.interlock && !on && self.armed && !self.sim.on_ground {
            self.statustext(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Motor interlock disabled in flight: rotor power off",
            );
        }
    }

    /// COMMAND_LONG / COMMAND_INT. Returns the ACK result (None: the handler sent it).
    pub(super) fn command(
        &mut self,
        peer: Peer,
        cmd: MavCmd,
        p: [f32; 7],
        as_int: Option<&COMMAND_INT_DATA>,
    ) -> Option<MavResult> {
        use MavCmd::*;
        use MavResult::*;
        let r = match cmd {
            MAV_CMD_COMPONENT_ARM_DISARM => {
                let force = p[1] == FORCE_MAGIC;
                if p[0] == 1.0 {
                    self.arm(force)
                } else if p[0] == 0.0 {
                    self.disarm(force)
                } else {
                    MAV_RESULT_DENIED
                }
            }
            MAV_CMD_NAV_TAKEOFF => {
                if let Some(c) = as_int {
                    if c.frame != MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT {
                        return Some(MAV_RESULT_DENIED);
                    }
                }
                self.takeoff(p[6] as f64)
            }
            MAV_CMD_DO_SET_MODE => {
                if (p[0] as u32) & 1 == 0 {
                    self.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Mode change failed: custom mode flag not set",
                    );
                    MAV_RESULT_DENIED
                } else {
                    self.mode_request(p[1] as u32)
                }
            }
            MAV_CMD_NAV_LAND => self.mode_request(Mode::Land as u32),
            MAV_CMD_NAV_RETURN_TO_LAUNCH => self.mode_request(Mode::Rtl as u32),
            MAV_CMD_NAV_LOITER_UNLIM => self.mode_request(Mode::Loiter as u32),
            MAV_CMD_MISSION_START => {
                if p[0] != 0.0 || p[1] != 0.0 {
                    MAV_RESULT_DENIED
                } else {
                    self.mode_request(Mode::Auto as u32)
                }
            }
            MAV_CMD_DO_SET_MISSION_CURRENT => {
                if self.missions.set_current(p[0] as u16) {
                    let mc = self.mission_current();
                    self.outbox.push(Outgoing::all(mc));
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_DENIED
                }
            }
            MAV_CMD_DO_AUX_FUNCTION => {
                // Aux function 32 = motor interlock; switch position 0 low, 1 middle, 2 high.
                if p[0] as u32 == 32 && (0.0..=2.0).contains(&p[1]) {
                    self.rc8_override = None;
                    self.set_interlock(p[1] >= 1.0);
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_UNSUPPORTED
                }
            }
            MAV_CMD_CONDITION_YAW => {
                if self.mode != Mode::Guided || self.sim.on_ground {
                    MAV_RESULT_FAILED
                } else {
                    let dir = if p[2] < 0.0 { -1.0 } else { 1.0 };
                    let angle = (p[0] as f64).to_radians();
                    let target = if p[3] != 0.0 {
                        self.est.yaw_rad + dir * angle
                    } else {
                        angle
                    };
                    self.set_guided_yaw(Yaw::Angle(wrap_pi(target)));
                    MAV_RESULT_ACCEPTED
                }
            }
            MAV_CMD_DO_REPOSITION => match as_int {
                Some(c) => self.reposition(c),
                // ArduCopter takes DO_REPOSITION as COMMAND_INT only.
                None => MAV_RESULT_UNSUPPORTED,
            },
            MAV_CMD_DO_CHANGE_SPEED => {
                if p[1] > 0.0 && p[1].is_finite() {
                    self.guided_speed_m_s = Some(p[1] as f64);
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_DENIED
                }
            }
            // GCS_MAVLINK::handle_preflight_reboot: refused while armed (FAILED, measured
            // on the SITL). Disarmed, ArduPilot reboots; this simulator does not, and says
            // so with UNSUPPORTED.
            MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN if self.armed => MAV_RESULT_FAILED,
            MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN => MAV_RESULT_UNSUPPORTED,
            // GCS_MAVLINK::_handle_command_preflight_calibration: "Disarm to allow
            // calibration" and FAILED while armed. Disarmed, the simulated sensors need
            // no calibration: accepted at once.
            MAV_CMD_PREFLIGHT_CALIBRATION if self.armed => {
                self.statustext(
                    MavSeverity::MAV_SEVERITY_NOTICE,
                    "Disarm to allow calibration",
                );
                MAV_RESULT_FAILED
            }
            MAV_CMD_PREFLIGHT_CALIBRATION => MAV_RESULT_ACCEPTED,
            // GCS_MAVLINK::handle_command_do_set_home: accepted armed or not (measured on
            // the SITL); p1 = 1 uses the current position, else p5-p7 lat, lon, alt AMSL.
            MAV_CMD_DO_SET_HOME => self.do_set_home(p, as_int),
            MAV_CMD_GET_HOME_POSITION => match self.message(telemetry::id::HOME_POSITION) {
                Some(h) => {
                    self.outbox.push(Outgoing::to(peer.link, h));
                    MAV_RESULT_ACCEPTED
                }
                None => MAV_RESULT_FAILED,
            },
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                let v = self.autopilot_version();
                self.outbox.push(Outgoing::to(peer.link, v));
                MAV_RESULT_ACCEPTED
            }
            MAV_CMD_REQUEST_MESSAGE => match self.message(p[0] as u32) {
                Some(m) => {
                    self.outbox.push(Outgoing::to(peer.link, m));
                    MAV_RESULT_ACCEPTED
                }
                // A message it has, but not yet (no position estimate): a refusal, not
                // "unsupported", so a client knows to ask again.
                None if !self.position_ok() => MAV_RESULT_FAILED,
                None => MAV_RESULT_UNSUPPORTED,
            },
            c => self.payload.command(c, p).unwrap_or(MAV_RESULT_UNSUPPORTED),
        };
        Some(r)
    }

    pub(super) fn set_guided_yaw(&mut self, yaw: Yaw) {
        match &mut self.nav {
            Nav::Hold { yaw: y, .. }
            | Nav::Position { yaw: y, .. }
            | Nav::Velocity { yaw: y, .. } => *y = yaw,
            _ => {}
        }
    }

    /// Has the navigation filter a position yet (see [`VehicleConfig::ekf_ready_after_s`])?
    pub fn position_ok(&self) -> bool {
        self.time_s() >= self.cfg.ekf_ready_after_s
    }

    /// The failing pre-arm check, if any (ArduPilot's STATUSTEXT wording): what the
    /// SYS_STATUS pre-arm bit and the periodic "PreArm:" messages report.
    pub fn prearm_failure(&self) -> Option<&'static str> {
        (!self.position_ok()).then_some("PreArm: Need Position Estimate")
    }

    /// Why an arming attempt fails now, if it does: the pre-arm checks, and the IMU
    /// consistency check that ArduPilot runs again at arming and that flickers while its
    /// SITL IMUs warm up ("Arm: Gyros inconsistent", [`VehicleConfig::prearm_fail_until_s`]).
    pub fn arm_check_failure(&self) -> Option<&'static str> {
        self.prearm_failure()
            .or((self.time_s() < self.cfg.prearm_fail_until_s).then_some("Arm: Gyros inconsistent"))
    }

    pub(super) fn arm(&mut self, force: bool) -> MavResult {
        if self.armed {
            return MavResult::MAV_RESULT_ACCEPTED;
        }
        if !force {
            if let Some(why) = self.arm_check_failure() {
                self.statustext(MavSeverity::MAV_SEVERITY_CRITICAL, why);
                return MavResult::MAV_RESULT_FAILED;
            }
            if !self.mode.armable() {
                self.statustext(MavSeverity::MAV_SEVERITY_CRITICAL, "Arm: Mode not armable");
                return MavResult::MAV_RESULT_FAILED;
            }
            if self.cfg.interlock && self.interlock_on {
                self.statustext(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    "Arm: Motor Interlock Enabled",
                );
                return MavResult::MAV_RESULT_FAILED;
            }
        }
        self.armed = true;
        self.idle_since_s = self.time_s();
        self.ap.reset();
        MavResult::MAV_RESULT_ACCEPTED
    }

    pub(super) fn disarm(&mut self, force: bool) -> MavResult {
        if !self.armed {
            return MavResult::MAV_RESULT_ACCEPTED;
        }
        if !self.sim.on_ground && !force {
            self.statustext(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Disarm: vehicle is flying (force with param2=21196)",
            );
            return MavResult::MAV_RESULT_FAILED;
        }
        self.armed = false;
        MavResult::MAV_RESULT_ACCEPTED
    }

    pub(super) fn takeoff(&mut self, alt_m: f64) -> MavResult {
        let fail = |v: &mut Self, why: &str| {
            v.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                &format!("Takeoff: {why}"),
            );
            MavResult::MAV_RESULT_FAILED
        };
        if !matches!(self.mode, Mode::Guided | Mode::Loiter) {
            return fail(self, &format!("not supported in {}", self.mode.name()));
        }
        if !self.armed {
            return fail(self, "vehicle not armed");
        }
        if !self.sim.on_ground {
            return fail(self, "already flying");
        }
        if !self.runup_complete() {
            return fail(self, "rotor run-up not complete");
        }
        if !(alt_m.is_finite() && alt_m > self.est.altitude_m() + 0.5) {
            return fail(self, "target altitude must be above the vehicle");
        }
        self.ap.reset();
        self.nav = Nav::Takeoff {
            alt_m,
            north_m: self.est.pos_ned_m[0],
            east_m: self.est.pos_ned_m[1],
            yaw: self.est.yaw_rad,
        };
        self.h_cmd_m = alt_m;
        MavResult::MAV_RESULT_ACCEPTED
    }
}
