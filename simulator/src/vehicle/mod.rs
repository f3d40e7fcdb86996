//! The simulated helicopter as an ArduPilot Copter (trad heli) vehicle: modes, arming,
//! motor interlock and rotor run-up, GUIDED set-points, missions, parameters, telemetry.
//! Conventions follow `shared/design/mavlink.md` (checked against ArduCopter's source).
//!
//! Synchronous and deterministic: the I/O edge (`crate::link`) feeds it messages with
//! [`Vehicle::handle`], calls [`Vehicle::step`] every 0.01 s of simulated time and routes
//! what it leaves in the outbox. All times are simulated seconds.
//!
//! Deviations from ArduCopter, on purpose:
//! - There is no pilot. STABILIZE and ALT_HOLD hold the current velocity at zero and the
//!   altitude, like a pilot letting go of a well-trimmed helicopter.
//! - AUTO (flying the stored mission on board) is not simulated: the mode change is refused
//!   with a STATUSTEXT saying so. Missions are stored and served for the guidance agent.
//! - Acceleration-only GUIDED targets are not simulated: the vehicle stops (with a
//!   STATUSTEXT), as ArduCopter does for target types it does not accept.

// ArduPilot still speaks the deprecated parts of MAVLink (MISSION_REQUEST, MISSION_ITEM,
// SET_MODE, the *_INT global frames, BODY_OFFSET_NED), so a faithful vehicle uses them.
#![allow(deprecated)]

pub mod battery;
mod command;
mod guided;
mod nav;
pub mod params;
pub mod payload;
pub mod telemetry;

use crate::autopilot::{Gains, VelocityCommand, VelocityController};
use crate::disturbance::{perturb_params, DisturbanceConfig};
use crate::model::{ix, Inputs, Model, State, DT_S};
use crate::params::{Controls, Params as PhysParams};
use crate::sensors::{Estimate, SensorConfig, Sensors};
use crate::sim::Sim;
use crate::trim::{trim, TrimSpec};
use automaton::frame::wrap_pi;
use mavlink::dialects::ardupilotmega::*;
use nalgebra::Vector3;

pub use ma_link::mission_server::{self as mission, Missions};

pub use command::SigningChange;
pub use ma_link::peer::{LinkId, Outgoing, Peer};

/// ArduCopter flight modes this vehicle knows (custom_mode numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Stabilize = 0,
    AltHold = 2,
    Auto = 3,
    Guided = 4,
    Loiter = 5,
    Rtl = 6,
    Land = 9,
    Brake = 17,
}

impl Mode {
    pub fn from_number(n: u32) -> Option<Self> {
        Some(match n {
            0 => Self::Stabilize,
            2 => Self::AltHold,
            3 => Self::Auto,
            4 => Self::Guided,
            5 => Self::Loiter,
            6 => Self::Rtl,
            9 => Self::Land,
            17 => Self::Brake,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Stabilize => "STABILIZE",
            Self::AltHold => "ALT_HOLD",
            Self::Auto => "AUTO",
            Self::Guided => "GUIDED",
            Self::Loiter => "LOITER",
            Self::Rtl => "RTL",
            Self::Land => "LAND",
            Self::Brake => "BRAKE",
        }
    }
    /// Modes with the horizontal position controller (HEARTBEAT GUIDED_ENABLED flag).
    fn position_controlled(self) -> bool {
        matches!(
            self,
            Self::Auto | Self::Guided | Self::Loiter | Self::Rtl | Self::Brake
        )
    }
    fn armable(self) -> bool {
        !matches!(self, Self::Rtl | Self::Land | Self::Auto)
    }
}

/// Home: the NED origin, on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_amsl_m: f64,
}

impl Default for Home {
    /// ArduPilot SITL's default location (CMAC, Canberra).
    fn default() -> Self {
        Self {
            lat_deg: -35.363262,
            lon_deg: 149.165237,
            alt_amsl_m: 584.0,
        }
    }
}

impl Home {
    /// Flat-earth conversion of a NED offset to latitude/longitude (deg)
    /// ([`automaton::frame::geo_from_ned`]).
    pub fn to_geo(&self, north_m: f64, east_m: f64) -> (f64, f64) {
        automaton::frame::geo_from_ned((self.lat_deg, self.lon_deg), north_m, east_m)
    }
    /// Inverse of [`Home::to_geo`] ([`automaton::frame::ned_from_geo`]).
    pub fn to_ned(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        automaton::frame::ned_from_geo((self.lat_deg, self.lon_deg), lat_deg, lon_deg)
    }
}

/// `--airborne N,E,ALT,HEADING_DEG,SPEED`: start in trimmed forward flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airborne {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_m: f64,
    pub heading_deg: f64,
    pub speed_m_s: f64,
}

/// Everything that configures a vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleConfig {
    /// Trad-heli motor interlock on RC channel 8 (ArduPilot's default for helicopters).
    pub interlock: bool,
    pub home: Home,
    pub sensors: SensorConfig,
    pub disturbances: DisturbanceConfig,
    pub seed: u64,
    pub airborne: Option<Airborne>,
    /// Request mission items with MISSION_REQUEST_INT instead of ArduPilot's MISSION_REQUEST.
    pub mission_request_int: bool,
    pub system_id: u8,
    /// Vehicle time, s, before the navigation filter has a position: until then no
    /// LOCAL_POSITION_NED, GLOBAL_POSITION_INT or HOME_POSITION, and arming is refused
    /// ("PreArm: Need Position Estimate"), as ArduPilot behaves for its first 20-40 s.
    pub ekf_ready_after_s: f64,
    /// Vehicle time, s, during which a transient pre-arm check fails ("PreArm: Gyros
    /// inconsistent", as ArduPilot's SITL reports while its IMUs warm up).
    pub prearm_fail_until_s: f64,
    /// Laxer than ArduPilot, for quick experiments: telemetry streams to a new link before
    /// it asks, RC overrides from any system id, GUIDED while the rotor runs up. Strict
    /// (false, the default) as ArduCopter: streams at 0 until requested (SRn_ rates),
    /// RC_CHANNELS_OVERRIDE only from MAV_GCS_SYSID (older SYSID_MYGCS) (`GCS_MAVLINK::handle_rc_channels_override`),
    /// no mode without manual throttle while spooling up ("runup not complete",
    /// `Copter::set_mode`, heli frames).
    pub lenient: bool,
    /// The velocity control system's gains (a vehicle tuned otherwise than the default,
    /// e.g. to check a library characterized on it against the default one).
    pub gains: Gains,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            interlock: true,
            home: Home::default(),
            sensors: SensorConfig::default(),
            disturbances: DisturbanceConfig::default(),
            seed: 1,
            airborne: None,
            mission_request_int: false,
            system_id: 1,
            ekf_ready_after_s: 0.0,
            prearm_fail_until_s: 0.0,
            lenient: false,
            gains: Gains::default(),
        }
    }
}

/// Yaw behaviour of a GUIDED target.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Yaw {
    Hold(f64),
    Rate(f64),
    Angle(f64),
}

/// What the guidance is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Nav {
    /// On the ground, rotor at whatever the interlock says.
    Ground,
    Takeoff {
        alt_m: f64,
        north_m: f64,
        east_m: f64,
        yaw: f64,
    },
    Hold {
        north_m: f64,
        east_m: f64,
        yaw: Yaw,
    },
    /// Decelerating to a stop at WPNAV_ACCEL; then holds where it stopped.
    Brake {
        vel_ne: (f64, f64),
        yaw: f64,
    },
    Velocity {
        vel_ned: Vector3<f64>,
        yaw: Yaw,
        since_s: f64,
    },
    Position {
        north_m: f64,
        east_m: f64,
        alt_m: f64,
        yaw: Yaw,
    },
    RtlClimb {
        alt_m: f64,
        north_m: f64,
        east_m: f64,
        yaw: f64,
    },
    RtlReturn {
        alt_m: f64,
    },
    Land {
        north_m: f64,
        east_m: f64,
        yaw: f64,
    },
}

/// Landed state as EXTENDED_SYS_STATE reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Landed {
    OnGround,
    InAir,
    Takeoff,
    Landing,
}

/// The vehicle.
pub struct Vehicle {
    pub cfg: VehicleConfig,
    pub sim: Sim,
    sensors: Sensors,
    pub est: Estimate,
    ap: VelocityController,
    pub params: params::Params,
    pub missions: Missions,
    /// Servo, relay and camera state the mission's payload commands set.
    pub payload: payload::Payload,
    pub mode: Mode,
    pub armed: bool,
    /// Motor interlock (true: rotor allowed to run).
    pub interlock_on: bool,
    rc8_override: Option<(u16, f64)>,
    runup: f64,
    nav: Nav,
    h_cmd_m: f64,
    idle_since_s: f64,
    /// When the failing pre-arm check was last reported (ArduPilot repeats it every 30 s).
    prearm_reported_s: Option<f64>,
    pub battery: battery::Battery,
    pub last_command: VelocityCommand,
    pub last_controls: Controls,
    guided_speed_m_s: Option<f64>,
    outbox: Vec<Outgoing>,
    boot_unix_us: u64,
    /// Home as HOME_POSITION, mission item 0 and GLOBAL_POSITION_INT's relative altitude
    /// report it: `cfg.home` at boot, moved by DO_SET_HOME. `cfg.home` stays the origin
    /// of the local frame (ArduPilot's EKF origin, which DO_SET_HOME does not move).
    home: Home,
}

/// Above this speed "stop" means braking first, m/s.
const BRAKE_ABOVE_M_S: f64 = 0.2;

/// Position-hold gain, 1/s. The velocity control system's velocity loop closes at about
/// 0.6 rad/s (xcell-model.md 2.2), so the position loop around it stays well below that.
const POSITION_KP_1_S: f64 = 0.25;

/// MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming/disarming.
const FORCE_MAGIC: f32 = 21196.0;
/// Rotor speed that counts as run up, fraction of nominal.
const RUNUP_OMEGA_FRACTION: f64 = 0.97;

impl Vehicle {
    pub fn new(cfg: VehicleConfig) -> Self {
        let phys = perturb_params(
            &PhysParams::XCELL_60,
            cfg.disturbances.param_spread,
            cfg.seed,
        );
        let model = Model::new(phys);
        let (state, airborne) = match cfg.airborne {
            Some(a) => {
                let t = trim(
                    &Model::default(),
                    TrimSpec {
                        u_m_s: a.speed_m_s,
                        v_m_s: 0.0,
                        r_rad_s: 0.0,
                    },
                )
                .expect("trim in forward flight exists for the speeds the CLI accepts");
                let mut s = t.state;
                let (roll, pitch, _) = s.euler();
                s.set_attitude(roll, pitch, a.heading_deg.to_radians());
                s.set_pos([a.north_m, a.east_m, -a.alt_m]);
                (s, true)
            }
            None => (State::at_rest([0.0, 0.0, 0.0], 0.0), false),
        };
        let mut sim = Sim::new(model, state, &cfg.disturbances, cfg.seed);
        sim.on_ground = !airborne;
        let mut sensors = Sensors::new(cfg.sensors, cfg.seed);
        let est = sensors.measure(&sim.state, &sim.aux, DT_S);
        let mut missions = Missions::default();
        missions.request_int = cfg.mission_request_int;
        let boot_unix_us = 1_700_000_000_000_000;
        let mut v = Self {
            sim,
            sensors,
            est,
            ap: VelocityController::new(cfg.gains),
            params: params::Params::default(),
            missions,
            payload: Default::default(),
            mode: if airborne {
                Mode::Guided
            } else {
                Mode::Stabilize
            },
            armed: airborne,
            interlock_on: airborne,
            rc8_override: None,
            runup: if airborne { 1.0 } else { 0.0 },
            nav: Nav::Ground,
            h_cmd_m: 0.0,
            idle_since_s: 0.0,
            prearm_reported_s: None,
            battery: battery::Battery::default(),
            last_command: VelocityCommand::default(),
            last_controls: Controls::default(),
            guided_speed_m_s: None,
            outbox: Vec::new(),
            boot_unix_us,
            home: cfg.home,
            cfg,
        };
        v.params.set(params::P::MavSysid, v.cfg.system_id as f32);
        if let Some(a) = v.cfg.airborne {
            let hdg = a.heading_deg.to_radians();
            v.nav = Nav::Velocity {
                vel_ned: Vector3::new(a.speed_m_s * hdg.cos(), a.speed_m_s * hdg.sin(), 0.0),
                yaw: Yaw::Rate(0.0),
                since_s: 0.0,
            };
            v.h_cmd_m = a.alt_m;
        }
        v
    }

    /// Set the wall-clock time of boot (for SYSTEM_TIME and the tlog).
    pub fn set_boot_unix_us(&mut self, us: u64) {
        self.boot_unix_us = us;
    }

    pub fn time_s(&self) -> f64 {
        self.sim.time_s
    }

    pub fn time_boot_ms(&self) -> u32 {
        (self.sim.time_s * 1000.0) as u32
    }

    pub fn unix_us(&self) -> u64 {
        self.boot_unix_us + (self.sim.time_s * 1e6) as u64
    }

    /// Take what is waiting to be sent.
    pub fn drain(&mut self) -> Vec<Outgoing> {
        std::mem::take(&mut self.outbox)
    }

    pub fn landed(&self) -> Landed {
        match self.nav {
            _ if self.sim.on_ground => Landed::OnGround,
            Nav::Takeoff { .. } => Landed::Takeoff,
            Nav::Land { .. } => Landed::Landing,
            _ => Landed::InAir,
        }
    }

    /// Rotor up to speed, so a take-off is allowed.
    pub fn runup_complete(&self) -> bool {
        self.runup >= 1.0
            && self.sim.state.omega()
                >= RUNUP_OMEGA_FRACTION * self.sim.model.params.omega_nom_rad_s
    }

    fn statustext(&mut self, severity: MavSeverity, text: &str) {
        tracing::info!(target: "vehicle", "STATUSTEXT {text}");
        self.outbox
            .push(Outgoing::all(MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity,
                text: text.into(),
                id: 0,
                chunk_seq: 0,
            })));
    }

    fn stopping_point(&self) -> (f64, f64) {
        let a = self.params.wpnav_accel_m_s2();
        let v = self.est.vel_ned_m_s;
        let speed = v.xy().norm();
        let d = speed * speed / (2.0 * a);
        let (n, e) = (self.est.pos_ned_m[0], self.est.pos_ned_m[1]);
        if speed > 1e-3 {
            (n + v[0] / speed * d, e + v[1] / speed * d)
        } else {
            (n, e)
        }
    }

    /// Come to a stop and hover there, holding the heading (ArduCopter's guided/loiter
    /// init and GUID_TIMEOUT behaviour). A moving vehicle first brakes along a velocity ramp,
    /// then holds the position where it stopped.
    fn hold_here(&mut self) {
        if self.sim.on_ground {
            self.nav = Nav::Ground;
            return;
        }
        if matches!(self.nav, Nav::Brake { .. } | Nav::Hold { .. }) {
            return; // already stopping or stopped
        }
        let v = self.est.vel_ned_m_s;
        self.nav = if v.xy().norm() > BRAKE_ABOVE_M_S {
            Nav::Brake {
                vel_ne: (v[0], v[1]),
                yaw: self.est.yaw_rad,
            }
        } else {
            Nav::Hold {
                north_m: self.est.pos_ned_m[0],
                east_m: self.est.pos_ned_m[1],
                yaw: Yaw::Hold(self.est.yaw_rad),
            }
        };
        self.h_cmd_m = self.est.altitude_m();
    }

    /// Change mode; Err carries the reason for the STATUSTEXT.
    pub fn set_mode(&mut self, mode: Mode) -> Result<(), String> {
        if mode == Mode::Auto {
            return Err(
                "AUTO is not simulated (the mission is flown by a guidance agent in GUIDED)".into(),
            );
        }
        if mode == self.mode {
            return Ok(());
        }
        // Heli frames: no mode without manual throttle while the rotor spools up (the
        // checks are skipped when disarmed, as ArduCopter's `ignore_checks`).
        let manual_throttle = matches!(mode, Mode::Stabilize);
        let spooling_up = self.armed && self.interlock_on && !self.runup_complete();
        if !self.cfg.lenient && self.cfg.interlock && !manual_throttle && spooling_up {
            return Err("runup not complete".into());
        }
        self.mode = mode;
        match mode {
            Mode::Rtl => {
                if self.sim.on_ground {
                    self.nav = Nav::Ground;
                } else {
                    let rtl_alt = self.params.rtl_alt_m();
                    let (n, e) = self.stopping_point();
                    self.nav = Nav::RtlClimb {
                        alt_m: rtl_alt.max(self.est.altitude_m()),
                        north_m: n,
                        east_m: e,
                        yaw: self.est.yaw_rad,
                    };
                }
            }
            Mode::Land => self.start_land(),
            _ => self.hold_here(),
        }
        Ok(())
    }

    fn start_land(&mut self) {
        if self.sim.on_ground {
            self.nav = Nav::Ground;
        } else {
            let (n, e) = self.stopping_point();
            self.nav = Nav::Land {
                north_m: n,
                east_m: e,
                yaw: self.est.yaw_rad,
            };
        }
    }

    /// Queue a COMMAND_ACK ahead of what the command itself queued from `mark` on: like
    /// ArduPilot, the ACK goes out at once, and STATUSTEXTs and requested messages after it.
    fn command_ack_at(&mut self, mark: usize, peer: Peer, command: MavCmd, result: MavResult) {
        self.outbox.insert(
            mark,
            Outgoing::to(
                peer.link,
                MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command,
                    result,
                    progress: 0,
                    result_param2: 0,
                    target_system: peer.system,
                    target_component: peer.component,
                }),
            ),
        );
    }

    pub fn home_item(&self) -> mission::HomeItem {
        mission::HomeItem {
            lat_e7: (self.home.lat_deg * 1e7).round() as i32,
            lon_e7: (self.home.lon_deg * 1e7).round() as i32,
            alt_amsl_m: self.home.alt_amsl_m as f32,
        }
    }

    /// Home now (see the field).
    pub fn home(&self) -> Home {
        self.home
    }

    /// MAV_CMD_DO_SET_HOME: p1 = 1 the current position, else p5, p6, p7 latitude,
    /// longitude (deg; COMMAND_INT: degE7) and altitude AMSL (m). ArduPilot refuses a home
    /// far from the EKF origin (`AP_AHRS::set_home`, 50 km here as a bound); the new home
    /// is sent as HOME_POSITION to every link.
    pub(super) fn do_set_home(
        &mut self,
        p: [f32; 7],
        as_int: Option<&COMMAND_INT_DATA>,
    ) -> MavResult {
        if !self.position_ok() {
            return MavResult::MAV_RESULT_FAILED;
        }
        let home = if p[0] == 1.0 {
            let (lat, lon) = self
                .cfg
                .home
                .to_geo(self.est.pos_ned_m[0], self.est.pos_ned_m[1]);
            Home {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: self.cfg.home.alt_amsl_m + self.est.altitude_m(),
            }
        } else {
            let (lat, lon) = match as_int {
                Some(c) => (c.x as f64 / 1e7, c.y as f64 / 1e7),
                None => (p[4] as f64, p[5] as f64),
            };
            Home {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: p[6] as f64,
            }
        };
        let finite =
            home.lat_deg.is_finite() && home.lon_deg.is_finite() && home.alt_amsl_m.is_finite();
        if !finite || home.lat_deg.abs() > 90.0 || home.lon_deg.abs() > 180.0 {
            return MavResult::MAV_RESULT_DENIED;
        }
        let (n, e) = self.cfg.home.to_ned(home.lat_deg, home.lon_deg);
        if n.hypot(e) > 50_000.0 {
            return MavResult::MAV_RESULT_FAILED;
        }
        self.home = home;
        let hp = self.home_position();
        self.outbox.push(Outgoing::all(hp));
        MavResult::MAV_RESULT_ACCEPTED
    }

    /// Advance the vehicle by one physics step (0.01 s of simulated time).
    pub fn step(&mut self) {
        let now = self.time_s();
        let throttle = if self.armed {
            self.sim.aux.throttle
        } else {
            0.0
        };
        self.battery.step(throttle, DT_S);
        // Failing pre-arm checks are announced, disarmed, every 30 s (ArduPilot's
        // PREARM_DISPLAY_PERIOD), so a ground station shows why it cannot arm.
        if let (false, Some(why)) = (self.armed, self.prearm_failure()) {
            if self.prearm_reported_s.is_none_or(|t| now - t >= 30.0) {
                self.prearm_reported_s = Some(now);
                self.statustext(MavSeverity::MAV_SEVERITY_CRITICAL, why);
            }
        }
        // RC override timeout (RC_OVERRIDE_TIME, -1 = never): channel 8 falls back low.
        let override_time = self.params.rc_override_time_s();
        if let Some((_, since)) = self.rc8_override {
            if override_time >= 0.0 && now - since > override_time {
                self.rc8_override = None;
                self.rc8_changed(1000);
            }
        }
        // Rotor: engine and governor run when armed and (with an interlock) the interlock is on.
        let engaged = self.armed && (!self.cfg.interlock || self.interlock_on);
        let runup_time = self.params.runup_time_s().max(DT_S);
        let was_complete = self.runup_complete();
        if engaged {
            self.runup = (self.runup + DT_S / runup_time).min(1.0);
        } else {
            self.runup = 0.0;
            self.sim.state.0[ix::GOV_I] = 0.0;
        }
        let omega_nom = self.sim.model.params.omega_nom_rad_s;

        let guidance = if self.armed && engaged {
            self.guidance()
        } else {
            None
        };
        let controls = match guidance {
            Some(cmd) => {
                self.last_command = cmd;
                self.ap.update(&self.est, &cmd, DT_S)
            }
            None => {
                self.ap.reset();
                // Ground idle: flat pitch, cyclic centred, tail at its hover trim.
                Controls {
                    lat_rad: 0.0,
                    lon_rad: 0.0,
                    col_rad: 0.0,
                    tail_rad: 0.15,
                }
            }
        };
        self.last_controls = controls;
        let inputs = Inputs {
            controls,
            omega_cmd_rad_s: self.runup * omega_nom,
            engine_on: engaged,
        };
        let was_on_ground = self.sim.on_ground;
        self.sim.step(&inputs);
        if self.sim.state.0[ix::OMEGA] < 0.0 {
            self.sim.state.0[ix::OMEGA] = 0.0;
        }
        self.est = self.sensors.measure(&self.sim.state, &self.sim.aux, DT_S);
        let now = self.time_s();

        if !was_complete && self.runup_complete() {
            self.statustext(MavSeverity::MAV_SEVERITY_INFO, "RSC: run-up complete");
            self.idle_since_s = now;
        }
        if !was_on_ground && self.sim.on_ground {
            let vz = self.sim.last_touchdown_m_s.unwrap_or(0.0);
            if vz > 2.0 {
                self.statustext(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    &format!("Hard landing at {vz:.1} m/s"),
                );
            }
            self.idle_since_s = now;
            let landing = matches!(self.nav, Nav::Land { .. });
            self.nav = Nav::Ground;
            if landing && self.armed {
                self.armed = false;
                self.statustext(MavSeverity::MAV_SEVERITY_INFO, "Land complete, disarming");
            }
        }
        // Auto-disarm (DISARM_DELAY): armed on the ground with the rotor not running, or
        // (without an interlock) run up but never taken off.
        if self.armed && self.sim.on_ground && matches!(self.nav, Nav::Ground) {
            let rotor_idle = self.cfg.interlock && !self.interlock_on;
            let unused = !self.cfg.interlock && self.runup_complete();
            let delay = self.params.disarm_delay_s();
            if !(rotor_idle || unused) {
                self.idle_since_s = now;
            } else if delay > 0.0 && now - self.idle_since_s >= delay {
                self.armed = false;
                self.statustext(
                    MavSeverity::MAV_SEVERITY_INFO,
                    "Auto disarm: landed and idle",
                );
            }
        }
        let out = self.missions.tick(now);
        self.outbox.extend(out);
    }

    /// A link closed. An upload it was doing is left to the 8 s timeout, as ArduPilot
    /// does (it does not track links); this only logs it.
    pub fn link_closed(&mut self, link: LinkId) {
        if self.missions.upload_link() == Some(link) {
            tracing::info!(target: "vehicle", "link {link} closed during a mission upload");
        }
    }

    /// Truth, for tests and the characterization (never used by the vehicle's own loops).
    pub fn true_state(&self) -> &State {
        &self.sim.state
    }
}
