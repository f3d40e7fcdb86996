//! `ma-agent fly`.

use anyhow::{bail, Result};
use std::path::PathBuf;

/// `ma-agent fly`'s arguments.
#[derive(clap::Args, Debug)]
pub struct FlyArgs {
    /// The mission file (omit with --from-vehicle).
    #[arg(
        required_unless_present = "from_vehicle",
        conflicts_with = "from_vehicle"
    )]
    pub mission: Option<PathBuf>,
    /// Download the mission from the vehicle (mission protocol) instead of a file.
    #[arg(long)]
    pub from_vehicle: bool,
    /// Vehicle connection (pymavlink style: tcp:HOST:PORT, udpin:HOST:PORT,
    /// udpout:HOST:PORT, serial:DEVICE:BAUD). Without it, the bundled simulator is
    /// started on a free loopback port, configured by MISSION's NAME.sim.toml sidecar.
    #[arg(long)]
    pub connect: Option<String>,
    /// Cost table file (default: the cached table of --library for --policy, built on
    /// first use).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Primitive library: `envelope` (the built-in full-envelope library up to 10 m/s,
    /// cost-tables/library/xcell-envelope.toml), `paper` (the paper's 3 m/s library,
    /// cost-tables/library/xcell.toml), `ardupilot-heli` (characterized on ArduPilot's
    /// trad-heli SITL) or a library file. Default: the built-in library characterized on
    /// the vehicle met, else `envelope`.
    #[arg(long)]
    pub library: Option<cost_tables::defaults::LibraryArg>,
    /// robust (Eq. 15), nominal (Eq. 7), wpnav (ArduPilot-like waypoint navigation:
    /// WPNAV_SPEED 10 m/s, WPNAV_ACCEL 2.5 m/s^2, corners at WPNAV_RADIUS 2 m) or pursuit
    /// (the conventional baseline: turn to the goal, fly at it, stop).
    #[arg(long, value_enum, default_value_t = agent::fly::FlyPolicy::Robust)]
    pub policy: agent::fly::FlyPolicy,
    /// Acceptance radius when the mission gives none, m.
    #[arg(long, default_value_t = 0.5)]
    pub radius: f64,
    /// Goal radius of the hover table, m: the circle it flies the last waypoint and every
    /// hold into, and that values what follows a pass-through waypoint. Default: 0.8 of
    /// the mission's smallest acceptance radius, rounded down to 0.1 m, but not below the
    /// smaller of that radius and 0.5 m.
    #[arg(long, value_name = "M")]
    pub goal_radius: Option<f64>,
    /// Speed-up of the bundled simulator (default: the sidecar's, else 10).
    #[arg(long)]
    pub speedup: Option<f64>,
    /// Refuse waypoints farther than this from home, m.
    #[arg(long, default_value_t = 1000.0)]
    pub max_range: f64,
    /// Give up after this much flight time, s (vehicle time).
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    /// Our MAVLink system and component ids.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    #[arg(long, default_value_t = 191)]
    pub compid: u8,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write flight.csv (state, commands, decisions) and flight.svg (flown over planned) here.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Control rate, Hz (vehicle time): state is requested at this rate and every state
    /// message is answered with a set-point.
    #[arg(long, default_value_t = 20.0)]
    pub rate: f64,
    /// Reach every waypoint in hover. By default an intermediate waypoint without a hold
    /// time is passed through: reached on entering its acceptance radius at any speed.
    #[arg(long)]
    pub stop_at_waypoints: bool,
    /// How long to wait for the vehicle to be flyable, s: heartbeat, home position,
    /// position estimate (ArduPilot has none for its first 20-40 s), pre-arm checks;
    /// arming is retried on pre-arm failures until then.
    #[arg(long, default_value_t = 120.0)]
    pub ready_timeout: f64,
    /// Fly the whole mission even if the journal ($MA_JOURNAL_DIR, default
    /// ~/.cache/ma-guidance/journal) says an earlier, interrupted run reached some of it.
    #[arg(long)]
    pub restart: bool,
    /// Fly intermediate waypoints with the hover table and a look-ahead instead of
    /// pass-through tables. By default every intermediate waypoint without a hold is
    /// flown with a pass-through table (its goal: entering the waypoint's circle at
    /// any speed, valued by what follows) from the precomputed family shared by every
    /// mission (4 next distances x 12 turns; each member built on first use and
    /// cached, so missions whose waypoints round to members already built start at
    /// once).
    #[arg(long)]
    pub no_pass_tables: bool,
    /// The default: pass-through tables from the precomputed family.
    #[arg(long, conflicts_with_all = ["no_pass_tables", "exact_pass_tables"])]
    pub pass_family: bool,
    /// Solve this mission's own pass-through tables (exact turns and distances, each
    /// valued by the rest of the mission; cached by content) instead of taking the
    /// family's.
    #[arg(long, conflicts_with = "no_pass_tables")]
    pub exact_pass_tables: bool,
    /// With --connect, pass-through tables that are not cached build in the background,
    /// from when the mission is known, while the vehicle arms and takes off. Not all
    /// there after the take-off, the vehicle holds its position (a GUIDED position target
    /// where it is, with progress on stderr and as STATUSTEXT) for at most this long, s;
    /// then the mission starts with the members ready (the hover table's look-ahead
    /// elsewhere) and takes each of the others as it comes, in the order the flight needs
    /// them; at the end the agent finishes them, for the next flight, unless interrupted.
    /// 0: start at once. The bundled simulator started by `fly` waits for them all.
    #[arg(long, value_name = "S", default_value_t = 20.0)]
    pub pass_wait: f64,
    /// Aim the last seconds of a straight approach to a pass-through waypoint into its
    /// circle from the measured track: the set-point turned, at its speed, by up to 1 m/s
    /// sideways when the velocity line passes 0.5-2 radii off (`guidance::aim`). Off by
    /// default: on ArduPilot's SITL it changed the mean mission time by -0.13 s [-1.24,
    /// +0.89] over 24 missions, and slowed the legs after some pushed entries.
    #[arg(long)]
    pub aim: bool,
    /// Decide from the position the velocity error is taking the vehicle to: moved by the
    /// measured velocity less the trim's, times S (at most 1.5 m; `guidance::lead`). 0:
    /// from the position. On ArduPilot's SITL the default had no capture in 60 missions,
    /// against 5 with 0 (docs/results.md, stop 46).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub lead: f64,
    /// Course frame: start the course heading at the vehicle's yaw, instead of turning it
    /// first, in hover and by at most half the library's course step, to the offset whose
    /// open-loop plan of the mission is quickest (`fly::align`: the legs then lie closer
    /// to the courses its steps reach).
    #[arg(long)]
    pub no_align_course: bool,
    /// Break near-ties between the table's best action and its runner-up (within 0.5 s)
    /// by the open-loop plan of the rest of this leg, valued through a pass-through
    /// waypoint by the next leg's table from the plan's entry (`guidance::rollout`).
    #[arg(long)]
    pub rollout: bool,
    /// Hand the stop at each waypoint that ends in hover (the last, holds) to the
    /// autopilot's position controller: its position target at the waypoint where the
    /// table would start the maneuver into hover within 8 m (`guidance::reach`).
    #[arg(long)]
    pub stop_handover: bool,
    /// Fly a mission that has items the agent does not fly (the error lists them by
    /// line; DO_CHANGE_SPEED among them), leaving them out with a warning each.
    #[arg(long)]
    pub skip_unsupported: bool,
    /// A DO_JUMP that repeats for ever (repeat -1) is followed until this lap; the
    /// mission then goes on after it (Ctrl-C ends it earlier, in hover).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub max_laps: u32,
    /// The vehicle's speed limit, m/s: trims of the library faster than this are not
    /// flown (the tables of the reduced library are built on first use and cached),
    /// set-points are clamped to it, and wpnav's WPNAV_SPEED is at most this. Default:
    /// the library's envelope (10 m/s for `envelope`, 3 m/s for `paper`).
    #[arg(long, value_name = "M_S")]
    pub max_speed: Option<f64>,
    /// MAVLink 2 signing with the key in this file (32 bytes, or 64 hex digits): every
    /// frame sent is signed and only validly signed frames are heard (the vehicle must
    /// have the key: `xcell-sim --signing-key`, MAVProxy's `signing setup`).
    #[arg(long, value_name = "FILE", conflicts_with = "passphrase")]
    pub signing_key: Option<PathBuf>,
    /// MAVLink 2 signing with the SHA-256 of this passphrase as the key (as MAVProxy's
    /// `signing setup PASSPHRASE`).
    #[arg(long)]
    pub passphrase: Option<String>,
}

impl FlyArgs {
    /// The options of the flight, checked.
    fn options(self) -> Result<agent::fly::FlyOptions> {
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            bail!("--radius must be a positive number of metres");
        }
        if let Some(r) = self.goal_radius {
            if !(r > 0.0 && r.is_finite()) {
                bail!("--goal-radius must be a positive number of metres");
            }
        }
        super::check_rate(self.rate)?;
        Ok(agent::fly::FlyOptions {
            mission: self.mission,
            connect: self.connect,
            policy: self.policy,
            table: self.table,
            library: self.library,
            radius_m: self.radius,
            goal_radius_m: self.goal_radius,
            speedup: self.speedup,
            max_range_m: self.max_range,
            timeout_s: self.timeout,
            system_id: self.sysid,
            component_id: self.compid,
            record: self.record,
            rate_hz: self.rate,
            stop_at_waypoints: self.stop_at_waypoints,
            ready_timeout: super::ready_timeout(self.ready_timeout)?,
            restart: self.restart,
            pass_tables: !self.no_pass_tables && !self.stop_at_waypoints,
            pass_family: !self.exact_pass_tables,
            pass_wait: std::time::Duration::try_from_secs_f64(self.pass_wait)
                .map_err(|_| anyhow::anyhow!("--pass-wait must be a number of seconds >= 0"))?,
            skip_unsupported: self.skip_unsupported,
            aim: self.aim,
            lead_s: self.lead,
            align_course: !self.no_align_course,
            rollout: self.rollout,
            stop_handover: self.stop_handover,
            max_laps: self.max_laps,
            max_speed_m_s: self.max_speed,
            signing: agent::link::SigningArg::from_options(self.signing_key, self.passphrase),
        })
    }
}

/// Flies, prints the summary (a line per waypoint, or `--json`); exit status 2 when not
/// every waypoint was reached.
pub fn run(args: FlyArgs) -> Result<()> {
    let json = args.json;
    let summary = super::runtime()?.block_on(agent::fly::fly(args.options()?))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {} in {:.2} s, final error {}",
            if summary.reached {
                "REACHED"
            } else {
                "NOT REACHED"
            },
            summary.message,
            summary.flight_time_s,
            summary
                .final_error_m
                .map_or("-".into(), |e| format!("{e:.2} m"))
        );
        for w in &summary.waypoints {
            println!(
                "  waypoint {}: {}  flown {}  table predicted {}  error {}",
                w.index + 1,
                if w.reached { "reached" } else { "missed" },
                w.flown_time_s.map_or("-".into(), |t| format!("{t:.2} s")),
                w.predicted_time_s
                    .map_or("-".into(), |t| format!("{t:.2} s")),
                w.error_m.map_or("-".into(), |e| format!("{e:.2} m")),
            );
        }
    }
    if !summary.reached {
        std::process::exit(2);
    }
    Ok(())
}
