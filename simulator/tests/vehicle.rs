//! The vehicle's flight logic without sockets (the pymavlink tests cover the wire).

// ArduCopter needs BODY_OFFSET_NED (9), which MAVLink marks deprecated.
#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::*;
use simulator::vehicle::{Peer, Vehicle, VehicleConfig};

const GCS: Peer = Peer {
    link: 1,
    system: 255,
    component: 190,
};

fn cmd(v: &mut Vehicle, command: MavCmd, p: [f32; 7]) -> MavResult {
    v.handle(
        GCS,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }),
    );
    let out = v.drain();
    out.iter()
        .find_map(|o| match &o.msg {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
        .expect("an ACK")
}

fn run(v: &mut Vehicle, seconds: f64, mut each: impl FnMut(&mut Vehicle, usize)) {
    let n = (seconds / 0.01).round() as usize;
    for k in 0..n {
        each(v, k);
        v.step();
        v.drain();
    }
}

fn airborne_hover() -> Vehicle {
    let mut v = Vehicle::new(VehicleConfig::default());
    v.params.set_named("H_RSC_RUNUP_TIME", 2.0);
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 4.0, 0., 0., 0., 0., 0.]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0., 0., 0., 0., 0., 0.]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_DO_AUX_FUNCTION,
            [32.0, 2.0, 0., 0., 0., 0., 0.]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    run(&mut v, 5.0, |_, _| {});
    assert!(v.runup_complete());
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0., 0., 0., 0., 0., 0., 10.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    run(&mut v, 15.0, |_, _| {});
    assert!(
        (v.est.altitude_m() - 10.0).abs() < 0.3,
        "altitude {}",
        v.est.altitude_m()
    );
    v
}

fn velocity(vx: f32, yaw_rate: f32) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_BODY_OFFSET_NED,
        type_mask: PositionTargetTypemask::from_bits_truncate(1479),
        vx,
        yaw_rate,
        ..Default::default()
    })
}

#[test]
fn stops_and_hovers_when_setpoints_stop() {
    let mut v = airborne_hover();
    run(&mut v, 10.0, |v, k| {
        if k % 10 == 0 {
            v.handle(GCS, &velocity(3.0, 0.1))
        }
    });
    let speed = |v: &Vehicle| v.true_state().vel_ned().xy().norm();
    assert!(speed(&v) > 2.8);
    let mut worst_after_12 = 0.0f64;
    run(&mut v, 20.0, |v, k| {
        if k % 100 == 0 {
            eprintln!("t+{:.0}s speed {:.3}", k as f64 * 0.01, speed(v));
        }
        if k as f64 * 0.01 > 12.0 {
            worst_after_12 = worst_after_12.max(speed(v));
        }
    });
    assert!(
        worst_after_12 < 0.1,
        "still moving at {worst_after_12:.3} m/s"
    );
}

/// Issue 15: a finite but absurd guided target (999 m/s, 1e30 rad/s) is limited as
/// ArduCopter limits it (WPNAV_SPEED, ATC_RATE_Y_MAX): the vehicle keeps its height and
/// does not fly faster than the navigation speed.
#[test]
fn absurd_guided_targets_are_limited_to_the_navigation_limits() {
    let mut v = airborne_hover();
    let wpnav_m_s = v.params.wpnav_speed_m_s();
    let yaw_max = v.params.yaw_rate_max_rad_s();
    let (mut top_speed, mut top_rate, mut lowest) = (0.0f64, 0.0f64, f64::INFINITY);
    let mut mean_rate = 0.0f64;
    run(&mut v, 7.0, |v, k| {
        if k % 10 == 0 {
            v.handle(GCS, &velocity(999.0, 0.0))
        }
        top_speed = top_speed.max(v.true_state().vel_ned().xy().norm());
        lowest = lowest.min(v.est.altitude_m());
    });
    assert!(top_speed < wpnav_m_s * 1.1, "flew at {top_speed:.1} m/s");
    assert!(lowest > 8.0, "sank to {lowest:.1} m");
    run(&mut v, 6.0, |v, k| {
        if k % 10 == 0 {
            v.handle(GCS, &velocity(0.0, 1e30))
        }
        if k >= 300 {
            // the last 3 s, after the entry transient (braking from the navigation speed)
            top_rate = top_rate.max(v.true_state().heading_rate().abs());
            mean_rate += v.true_state().heading_rate().abs() / 300.0;
        }
    });
    assert!(
        top_rate < yaw_max * 1.25 && mean_rate < yaw_max * 1.05,
        "turned at {mean_rate:.2} rad/s, {top_rate:.2} at most (limit {yaw_max:.2})"
    );
}

fn command_int(
    v: &mut Vehicle,
    command: MavCmd,
    frame: MavFrame,
    p: [f32; 4],
    x: i32,
    y: i32,
    z: f32,
) -> MavResult {
    v.handle(
        GCS,
        &MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            x,
            y,
            z,
            command,
            target_system: 1,
            target_component: 1,
            frame,
            ..Default::default()
        }),
    );
    v.drain()
        .iter()
        .find_map(|o| match &o.msg {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
        .expect("an ACK")
}

/// Issue 16: MAVSDK's `action.goto_location` is DO_REPOSITION as COMMAND_INT in GUIDED;
/// ArduCopter flies there and holds. As COMMAND_LONG it is not supported.
#[test]
fn do_reposition_flies_to_the_point_and_holds() {
    let mut v = airborne_hover();
    let (lat, lon) = v.cfg.home.to_geo(20.0, -10.0);
    let r = command_int(
        &mut v,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        [-1.0, 0.0, 0.0, f32::NAN],
        (lat * 1e7).round() as i32,
        (lon * 1e7).round() as i32,
        12.0,
    );
    assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED);
    run(&mut v, 25.0, |_, _| {});
    let p = v.true_state().pos();
    assert!(
        (p[0] - 20.0).abs() < 0.5 && (p[1] + 10.0).abs() < 0.5,
        "{p:?}"
    );
    assert!((v.est.altitude_m() - 12.0).abs() < 0.5);
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_DO_REPOSITION,
            [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0]
        ),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
}

/// Issue 16: BATTERY_STATUS on request, with a pack that drains with the rotor power;
/// SYS_STATUS reports the same pack. (The stream path, SET_MESSAGE_INTERVAL 147 as MAVSDK's
/// `telemetry.set_rate_battery` sends it, is in tests/test_simulator_vehicle.py.)
#[test]
fn battery_status_follows_the_rotor_power() {
    let mut v = airborne_hover();
    let battery = |v: &mut Vehicle| {
        v.handle(
            GCS,
            &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: 147.0,
                command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        );
        v.drain()
            .into_iter()
            .find_map(|o| match o.msg {
                MavMessage::BATTERY_STATUS(b) => Some(b),
                _ => None,
            })
            .expect("a BATTERY_STATUS")
    };
    let first = battery(&mut v);
    run(&mut v, 30.0, |_, _| {});
    let last = battery(&mut v);
    // Hover draws about 36 A: 30 s take 300 mAh and sag the cells.
    assert!(
        (last.current_consumed - first.current_consumed - 300).abs() < 30,
        "{first:?} {last:?}"
    );
    assert!(last.current_battery > 3000 && last.voltages[0] < first.voltages[0]);
    assert!(last.battery_remaining < first.battery_remaining && last.voltages[6] == u16::MAX);
}
