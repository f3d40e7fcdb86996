"""xcell-sim as an ArduPilot trad-heli vehicle, driven by pymavlink over real sockets."""
import math
import random
import socket
import subprocess
import time

import pytest

from conftest import binary
from groundstation import M, Sim, heading_frame_velocity, mavutil, send_item

HOME_LAT, HOME_LON = -35.363262, 149.165237


@pytest.fixture
def sim():
    s = Sim(binary("xcell-sim"), "--param", "H_RSC_RUNUP_TIME=3", speedup=10.0)
    yield s
    s.close()


def test_heartbeat_says_ardupilot_helicopter(sim):
    hb = sim.recv("HEARTBEAT", 3.0)
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == M.MAV_TYPE_HELICOPTER
    assert hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == 0  # STABILIZE
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert hb.mavlink_version == 3
    assert sim.m.flightmode == "STABILIZE"
    # 1 Hz in simulated time: consecutive heartbeats bracket 1 s of time_boot_ms.
    t = []
    for _ in range(3):
        assert sim.recv("HEARTBEAT", 3.0) is not None
        t.append(sim.now_ms())
    assert all(800 <= b - a <= 1300 for a, b in zip(t, t[1:])), t


def test_guided_arm_takeoff_to_10_m(sim):
    sim.takeoff(10.0)
    g = sim.recv("GLOBAL_POSITION_INT", 2.0)
    assert abs(g.relative_alt / 1000 - 10.0) < 0.5
    hb = sim.recv("HEARTBEAT", 3.0)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == 4
    assert hb.system_status == M.MAV_STATE_ACTIVE
    ext = sim.recv("EXTENDED_SYS_STATE", 3.0)
    assert ext.landed_state == M.MAV_LANDED_STATE_IN_AIR
    # Home is where it took off.
    lat, lon = g.lat / 1e7, g.lon / 1e7
    assert abs(lat - HOME_LAT) < 1e-5 and abs(lon - HOME_LON) < 1e-5


def test_body_velocity_3_m_s_forward_moves_along_the_heading(sim):
    sim.takeoff(10.0)
    sim.wait_sim(15.0, keep_alive=lambda: sim.velocity_body(vx=3.0))
    a = sim.recv("LOCAL_POSITION_NED", 2.0)
    att = sim.recv("ATTITUDE", 2.0)
    fwd, right = heading_frame_velocity(a, att.yaw)
    assert abs(fwd - 3.0) < 0.15, (fwd, right)
    assert abs(right) < 0.15
    # The position itself moves at 3 m/s over 5 s of simulated time.
    sim.wait_sim(5.0, keep_alive=lambda: sim.velocity_body(vx=3.0))
    b = sim.recv("LOCAL_POSITION_NED", 2.0)
    dt = (b.time_boot_ms - a.time_boot_ms) / 1000
    speed = math.hypot(b.x - a.x, b.y - a.y) / dt
    assert abs(speed - 3.0) < 0.15, speed
    course = math.atan2(b.y - a.y, b.x - a.x)
    assert abs(math.remainder(course - att.yaw, 2 * math.pi)) < math.radians(5)
    # Altitude held (vz = 0).
    assert abs(-b.z - 10.0) < 0.5


def test_yaw_rate_0_2_rad_s_turns_at_that_rate(sim):
    sim.takeoff(10.0)
    sim.wait_sim(5.0, keep_alive=lambda: sim.velocity_body(yaw_rate=0.2))
    a = sim.recv("ATTITUDE", 2.0)
    sim.wait_sim(10.0, keep_alive=lambda: sim.velocity_body(yaw_rate=0.2))
    b = sim.recv("ATTITUDE", 2.0)
    # Unwrap through the samples in between would need all of them; 10 s at 0.2 rad/s is
    # 2 rad, less than a turn, so the wrapped difference is unambiguous.
    turned = (b.yaw - a.yaw) % (2 * math.pi)
    rate = turned / ((b.time_boot_ms - a.time_boot_ms) / 1000)
    assert abs(rate - 0.2) < 0.01, rate
    assert abs(b.yawspeed - 0.2) < 0.03


def test_when_setpoints_stop_the_vehicle_comes_to_a_hover(sim):
    sim.takeoff(10.0)
    sim.wait_sim(10.0, keep_alive=lambda: sim.velocity_body(vx=3.0, yaw_rate=0.1))
    moving = sim.recv("LOCAL_POSITION_NED", 2.0)
    assert math.hypot(moving.vx, moving.vy) > 2.5
    # Still flying on the last set-point inside GUID_TIMEOUT (3 s)...
    sim.wait_sim(2.0)
    still = sim.recv("LOCAL_POSITION_NED", 2.0)
    assert math.hypot(still.vx, still.vy) > 2.5
    # ...then it brakes and hovers.
    sim.wait_sim(15.0)
    for _ in range(10):
        lp = sim.recv("LOCAL_POSITION_NED", 2.0)
        assert math.hypot(lp.vx, lp.vy) < 0.15, lp
    att = sim.recv("ATTITUDE", 2.0)
    assert abs(att.yawspeed) < 0.03
    assert abs(-lp.z - 10.0) < 0.5


def test_body_frd_frame_and_yaw_rate_alone_stop_the_vehicle(sim):
    sim.takeoff(10.0)
    sim.wait_sim(8.0, keep_alive=lambda: sim.velocity_body(vx=2.0))
    # BODY_FRD (12) is not one of ArduCopter's frames: the vehicle stops.
    sim.wait_sim(12.0, keep_alive=lambda: sim.velocity_body(vx=2.0, frame=12))
    lp = sim.recv("LOCAL_POSITION_NED", 2.0)
    assert math.hypot(lp.vx, lp.vy) < 0.2
    # A yaw rate alone (position and velocity ignored) is not a target either.
    only_rate = 0b0000_0101_1111_1111
    sim.wait_sim(5.0, keep_alive=lambda: sim.velocity_body(yaw_rate=0.5, mask=only_rate))
    att = sim.recv("ATTITUDE", 2.0)
    assert abs(att.yawspeed) < 0.05


def test_setpoints_are_ignored_outside_guided(sim):
    sim.takeoff(10.0)
    assert sim.set_mode("LOITER") == M.MAV_RESULT_ACCEPTED
    sim.wait_sim(8.0, keep_alive=lambda: sim.velocity_body(vx=3.0))
    lp = sim.recv("LOCAL_POSITION_NED", 2.0)
    assert math.hypot(lp.vx, lp.vy) < 0.2


MISSION = [
    # item 0: home placeholder (ArduPilot), then takeoff, two waypoints, land
    dict(frame=0, command=16, x=int(HOME_LAT * 1e7), y=int(HOME_LON * 1e7), z=584.0),
    dict(frame=6, command=22, x=0, y=0, z=10.0),
    dict(frame=6, command=16, p1=2.0, p2=0.5, x=int(-35.36300 * 1e7), y=int(149.16550 * 1e7), z=15.0),
    dict(frame=3, command=16, p4=90.0, x=int(-35.36280 * 1e7), y=int(149.16530 * 1e7), z=12.5),
    dict(frame=6, command=21, x=0, y=0, z=0.0),
]


def same_frame(a, b):
    """ArduPilot reports the plain frame numbers: 6 comes back as 3, 5 as 0."""
    plain = {5: 0, 6: 3, 11: 10}
    return plain.get(a, a) == plain.get(b, b)


def test_mission_round_trips(sim):
    assert sim.upload(MISSION) == M.MAV_MISSION_ACCEPTED
    got = sim.download()
    assert len(got) == len(MISSION)
    # Item 0 is the vehicle's home, whatever was uploaded there.
    assert got[0].command == 16 and abs(got[0].x / 1e7 - HOME_LAT) < 1e-6
    for want, have in zip(MISSION[1:], got[1:]):
        assert have.command == want["command"]
        assert same_frame(have.frame, want["frame"])
        assert (have.x, have.y) == (want["x"], want["y"])
        assert abs(have.z - want["z"]) < 1e-4
        for k, field in (("p1", "param1"), ("p2", "param2"), ("p4", "param4")):
            assert abs(getattr(have, field) - want.get(k, 0.0)) < 1e-5
    mc = sim.recv("MISSION_CURRENT", 3.0)
    assert mc.seq == 1 and mc.total == len(MISSION) - 1
    # Clear leaves only home.
    sim.m.mav.mission_clear_all_send(1, 1, 0)
    assert sim.recv("MISSION_ACK", 3.0).type == M.MAV_MISSION_ACCEPTED
    assert len(sim.download()) == 1


def test_vehicle_requests_items_like_ardupilot_and_accepts_float_items(sim):
    """ArduPilot asks with MISSION_REQUEST (40); answering with legacy MISSION_ITEM works."""
    kinds = set()

    def answer(m, req, it):
        kinds.add(req.get_type())
        lat = it["x"] / 1e7 if it["frame"] in (0, 3, 5, 6) else it["x"]
        lon = it["y"] / 1e7 if it["frame"] in (0, 3, 5, 6) else it["y"]
        frame = {5: 0, 6: 3}.get(it["frame"], it["frame"])
        m.mav.mission_item_send(1, 1, req.seq, frame, it["command"], 0, 1, it.get("p1", 0), it.get("p2", 0),
                                it.get("p3", 0), it.get("p4", 0), lat, lon, it["z"], 0)

    assert sim.upload(MISSION, answer=answer) == M.MAV_MISSION_ACCEPTED
    assert kinds == {"MISSION_REQUEST"}
    got = sim.download()
    # float32 degrees keep about 7 digits: 4e-6 deg (40 units of 1e-7 deg) at 35 deg.
    assert abs(got[2].x - MISSION[2]["x"]) <= 40


def bad_item_ack(sim, bad):
    items = [MISSION[0], MISSION[1], bad]
    return sim.upload(items)


@pytest.mark.parametrize("bad, expected", [
    (dict(frame=1, command=16, x=10, y=20, z=-5.0), M.MAV_MISSION_UNSUPPORTED_FRAME),  # LOCAL_NED
    (dict(frame=6, command=16, x=int(95 * 1e7), y=0, z=10.0), M.MAV_MISSION_INVALID_PARAM5_X),
    (dict(frame=6, command=16, x=0, y=int(-181 * 1e7), z=10.0), M.MAV_MISSION_INVALID_PARAM6_Y),
    (dict(frame=6, command=176, x=0, y=0, z=0.0), M.MAV_MISSION_UNSUPPORTED),  # DO_SET_MODE
    (dict(frame=6, command=16, p1=float("inf"), x=0, y=0, z=10.0), M.MAV_MISSION_INVALID_PARAM1),
])
def test_malformed_mission_items_are_refused_with_the_right_ack(sim, bad, expected):
    before = sim.download()
    assert bad_item_ack(sim, bad) == expected
    # The stored mission is unchanged (the new one only replaces it when complete).
    assert len(sim.download()) == len(before)


def test_wrong_sequence_is_answered_and_the_transfer_goes_on(sim):
    seen = []

    def answer(m, req, it):
        if req.seq == 1 and not seen:
            seen.append(1)
            send_item(m, 2, MISSION[2])  # out of order
            ack = sim.recv("MISSION_ACK", 3.0)
            assert ack.type == M.MAV_MISSION_INVALID_SEQUENCE
        send_item(m, req.seq, it)

    assert sim.upload(MISSION, answer=answer) == M.MAV_MISSION_ACCEPTED
    assert len(sim.download()) == len(MISSION)


def test_second_uploader_is_denied_and_a_silent_uploader_times_out(sim):
    other = sim.connect(source_system=254, source_component=190)
    sim.m.mav.mission_count_send(1, 1, 3, 0)
    req = sim.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 3.0)
    assert req.seq == 0
    other.mav.mission_count_send(1, 1, 2, 0)
    ack = sim.recv("MISSION_ACK", 3.0, m=other)
    assert ack.type == M.MAV_MISSION_DENIED
    # Items from the other system during our upload are refused too.
    send_item(other, 0, MISSION[0])
    assert sim.recv("MISSION_ACK", 3.0, m=other).type == M.MAV_MISSION_DENIED
    # We stay silent: the vehicle re-requests item 0, then gives up after 8 s.
    t0 = sim.now_ms()
    rerequests = 0
    while True:
        msg = sim.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 12.0)
        assert msg is not None
        if msg.get_type() == "MISSION_ACK":
            break
        assert msg.seq == 0
        rerequests += 1
    assert msg.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert rerequests >= 5
    elapsed = (sim.now_ms() - t0) / 1000
    assert 6.0 <= elapsed <= 11.0, elapsed
    other.close()


def test_arming_and_takeoff_refusals_carry_the_right_result(sim):
    # Take-off while disarmed.
    assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == M.MAV_RESULT_FAILED
    assert sim.statustext("not armed") is not None
    # Arming with the motor interlock enabled.
    assert sim.interlock(True) == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_FAILED
    assert sim.statustext("Motor Interlock Enabled") is not None
    assert sim.interlock(False) == M.MAV_RESULT_ACCEPTED
    # Arming in a mode that cannot be armed.
    assert sim.set_mode("LAND") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_FAILED
    assert sim.statustext("Mode not armable") is not None
    # Armed but the rotor is not running: take-off refused until the run-up completes.
    assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == M.MAV_RESULT_FAILED
    assert sim.statustext("run-up") is not None
    assert sim.interlock(True) == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == M.MAV_RESULT_FAILED
    assert sim.statustext("run-up complete", 30.0) is not None
    # Take-off by COMMAND_INT needs the relative-altitude frame.
    sim.m.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 10)
    assert sim.ack(M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_DENIED
    # Take-off in a mode without take-off.
    assert sim.set_mode("STABILIZE") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == M.MAV_RESULT_FAILED
    # A command the vehicle does not implement.
    assert sim.command(M.MAV_CMD_SET_CAMERA_ZOOM, 1, 50) == M.MAV_RESULT_UNSUPPORTED
    # An unknown mode number.
    assert sim.command(M.MAV_CMD_DO_SET_MODE, 1, 99) == M.MAV_RESULT_FAILED
    # Now fly, and refuse a disarm in flight without force.
    assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == M.MAV_RESULT_ACCEPTED
    assert sim.recv("GLOBAL_POSITION_INT", 20.0, cond=lambda g: g.relative_alt > 3000) is not None
    assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_FAILED
    assert sim.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == M.MAV_RESULT_FAILED


def test_rc_override_interlock_times_out_and_auto_disarm(sim):
    """RC channel 8 drives the interlock; an override that is not refreshed expires after
    RC_OVERRIDE_TIME and the rotor stops; armed and idle on the ground disarms itself."""
    assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    assert sim.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 65, 200_000) == M.MAV_RESULT_ACCEPTED
    sim.m.mav.rc_channels_override_send(1, 1, 0, 0, 0, 0, 0, 0, 0, 1000)
    assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    sim.m.mav.rc_channels_override_send(1, 1, 0, 0, 0, 0, 0, 0, 0, 2000)
    rc = sim.recv("RC_CHANNELS", 5.0, cond=lambda r: r.chan8_raw == 2000)
    assert rc is not None
    # Not refreshed: after RC_OVERRIDE_TIME (3 s) channel 8 falls back low.
    rc = sim.recv("RC_CHANNELS", 10.0, cond=lambda r: r.chan8_raw == 1000)
    assert rc is not None
    t0 = rc.time_boot_ms
    # Rotor not running, landed, armed: auto-disarm after DISARM_DELAY (10 s).
    assert sim.statustext("Auto disarm", 20.0) is not None
    t1 = sim.now_ms()
    assert 8.0 <= (t1 - t0) / 1000 <= 12.0
    hb = sim.recv("HEARTBEAT", 3.0)
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED


def test_stream_rates_follow_requests(sim):
    # Stop everything, then ask for ATTITUDE at 20 Hz.
    sim.m.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 0, 0)
    time.sleep(0.5)
    while sim.m.recv_match(blocking=False) is not None:
        pass
    assert sim.recv("ATTITUDE", 2.0) is None
    assert sim.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == M.MAV_RESULT_ACCEPTED
    stamps = []
    while len(stamps) < 21:
        a = sim.recv("ATTITUDE", 2.0)
        assert a is not None
        stamps.append(a.time_boot_ms)
    rate = 20 / ((stamps[-1] - stamps[0]) / 1000)
    assert abs(rate - 20) < 2, rate
    assert sim.recv("GLOBAL_POSITION_INT", 1.0) is None  # still off
    # One-shot request.
    assert sim.command(M.MAV_CMD_REQUEST_MESSAGE, 242) == M.MAV_RESULT_ACCEPTED
    home = sim.recv("HOME_POSITION", 2.0)
    assert abs(home.latitude / 1e7 - HOME_LAT) < 1e-6


def test_battery_status_streams_on_set_message_interval(sim):
    """MAVSDK's telemetry.set_rate_battery: SET_MESSAGE_INTERVAL for BATTERY_STATUS (147)."""
    assert sim.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 147, 200_000) == M.MAV_RESULT_ACCEPTED
    b = sim.recv("BATTERY_STATUS", 2.0)
    assert b is not None and b.type == M.MAV_BATTERY_TYPE_LIPO and b.battery_remaining > 0
    assert 3000 < b.voltages[0] < 4300 and b.voltages[6] == 65535, b
    assert sim.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 200_000) == M.MAV_RESULT_FAILED


def test_params_list_read_set(sim):
    sim.m.mav.param_request_list_send(1, 1)
    seen = {}
    while True:
        p = sim.recv("PARAM_VALUE", 3.0)
        if p is None:
            break
        seen[p.param_id] = p
        if len(seen) == p.param_count:
            break
    assert {"GUID_TIMEOUT", "MAV_SYSID", "H_RSC_RUNUP_TIME", "DISARM_DELAY"} <= set(seen)
    assert seen["GUID_TIMEOUT"].param_value == pytest.approx(3.0)
    sim.m.mav.param_set_send(1, 1, b"GUID_TIMEOUT", 1.5, M.MAV_PARAM_TYPE_REAL32)
    p = sim.recv("PARAM_VALUE", 3.0, cond=lambda p: p.param_id == "GUID_TIMEOUT")
    assert p.param_value == pytest.approx(1.5)


def test_two_clients_at_once_and_acks_go_to_the_sender(sim):
    other = sim.connect(source_system=1, source_component=191)  # an onboard agent
    assert sim.recv("HEARTBEAT", 3.0, m=other) is not None
    other.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
    a = sim.recv("COMMAND_ACK", 3.0, m=other)
    assert a.result == M.MAV_RESULT_ACCEPTED and a.target_component == 191
    # The ground station sees the mode change but not the other client's ACK.
    assert sim.recv("HEARTBEAT", 3.0, cond=lambda h: h.custom_mode == 4) is not None
    assert sim.recv("COMMAND_ACK", 1.0) is None
    other.close()


def test_garbage_bytes_do_not_break_the_link(sim):
    s = socket.create_connection(("127.0.0.1", sim.port))
    rng = random.Random(7)
    s.sendall(bytes(rng.randrange(256) for _ in range(20_000)) + b"\xfd\xff\x00" * 100)
    time.sleep(0.3)
    s.close()
    # The simulator is alive and the original link still works.
    assert sim.proc.poll() is None
    assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED


def test_udp_out_like_sitl(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                     dialect="ardupilotmega")
    proc = subprocess.Popen([str(binary("xcell-sim")), "--udp", f"127.0.0.1:{port}", "--speedup", "5"],
                            stdout=subprocess.PIPE, text=True)
    try:
        hb = gcs.wait_heartbeat(timeout=10)
        assert hb is not None and hb.type == M.MAV_TYPE_HELICOPTER
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 5, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        gcs.close()


def test_tlog_is_read_back_by_pymavlink(tmp_path):
    tlog = tmp_path / "flight.tlog"
    proc = subprocess.run([str(binary("xcell-sim")), "--tcp", "127.0.0.1:0", "--speedup", "20",
                           "--duration", "20", "--tlog", str(tlog), "--udp", "127.0.0.1:9", "--lenient"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    counts = {}
    last_t = 0
    while True:
        msg = log.recv_match()
        if msg is None:
            break
        counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
        assert msg._timestamp >= last_t
        last_t = msg._timestamp
    assert counts.get("HEARTBEAT", 0) >= 19
    assert counts.get("ATTITUDE", 0) >= 70
    assert "BAD_DATA" not in counts


def test_airborne_start_flies_forward_then_stops(tmp_path):
    s = Sim(binary("xcell-sim"), "--airborne", "0,0,20,90,3", speedup=10.0)
    try:
        lp = s.recv("LOCAL_POSITION_NED", 2.0)
        assert abs(lp.vy - 3.0) < 0.2 and abs(lp.vx) < 0.2  # flying east at 3 m/s
        assert abs(-lp.z - 20.0) < 0.5
        hb = s.recv("HEARTBEAT", 3.0)
        assert hb.custom_mode == 4 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        s.wait_sim(15.0)  # GUID_TIMEOUT, then braking
        lp = s.recv("LOCAL_POSITION_NED", 2.0)
        assert math.hypot(lp.vx, lp.vy) < 0.2
    finally:
        s.close()


def test_bad_command_line_input_is_refused_clearly():
    exe = str(binary("xcell-sim"))
    for args, needle in [
        (["--airborne", "0,0,20"], "--airborne"),
        (["--airborne", "0,0,-5,0,3"], "altitude"),
        (["--home", "95,0,10"], "latitude"),
        (["--wind", "x,3"], "--wind"),
        (["--param", "NO_SUCH=1"], "unknown parameter"),
        (["--speedup", "0"], "--speedup"),
    ]:
        p = subprocess.run([exe, "--tcp", "127.0.0.1:0", *args], capture_output=True, text=True, timeout=10)
        assert p.returncode != 0 and needle in p.stderr, (args, p.stderr)
        assert "panicked" not in p.stderr


def test_strict_like_ardupilot_streams_rc_and_runup():
    """Issue 16, --strict (the default) against --lenient: a new link gets HEARTBEAT only
    until it asks for streams; RC_CHANNELS_OVERRIDE counts only from MAV_GCS_SYSID (255);
    a mode without manual throttle is refused while the rotor runs up."""
    sim = Sim(binary("xcell-sim"), "--strict", "--seed", "4", "--param", "H_RSC_RUNUP_TIME=4", speedup=4.0)
    lenient = Sim(binary("xcell-sim"), "--seed", "4", "--lenient", speedup=4.0)
    try:
        quiet = sim.connect(streams_hz=0)
        seen = set()
        deadline = time.time() + 1.5
        while time.time() < deadline:
            msg = quiet.recv_match(blocking=True, timeout=0.2)
            if msg is not None:
                seen.add(msg.get_type())
        assert seen <= {"HEARTBEAT", "STATUSTEXT"} and "HEARTBEAT" in seen, seen
        chatty = lenient.connect(streams_hz=0)
        assert lenient.recv("ATTITUDE", 2.0, m=chatty) is not None, "--lenient streams unasked"
        quiet.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 4, 1)
        assert sim.recv("ATTITUDE", 2.0, m=quiet) is not None, "streams once asked"
        # RC 8 high (interlock on) from system 42 is ignored; from 255 it counts.
        other = sim.connect(source_system=42)
        other.mav.rc_channels_override_send(1, 1, *([65535] * 7), 2000)
        assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED, \
            "an interlock raised by a non-GCS system must not block arming"
        assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
        # GUIDED refused while the rotor spools up, accepted once it has.
        assert sim.set_mode("STABILIZE") == M.MAV_RESULT_ACCEPTED
        assert sim.interlock(False) == M.MAV_RESULT_ACCEPTED
        assert sim.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert sim.interlock(True) == M.MAV_RESULT_ACCEPTED
        assert sim.set_mode("GUIDED") == M.MAV_RESULT_FAILED
        assert sim.statustext("runup not complete", 2.0) is not None
        assert sim.statustext("run-up complete", 10.0) is not None
        assert sim.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    finally:
        sim.close()
        lenient.close()


def test_endpoints_in_mavutil_syntax():
    """Issue 13: the vehicle's endpoints in the syntax pymavlink and `ma-agent --connect` use
    (`tcpin:` listens, `udpout:` streams); a bad one is a one-line error."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        udp_port = probe.getsockname()[1]
    proc = subprocess.Popen([str(binary("xcell-sim")), "--endpoint", "tcpin:127.0.0.1:0", "--endpoint",
                             f"udpout:127.0.0.1:{udp_port}", "--speedup", "10"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("xcell-sim: listening on tcp:"), line
        port = int(line.rsplit(":", 1)[1])
        m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, autoreconnect=False)
        assert m.wait_heartbeat(timeout=10) is not None
        u = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp_port}", source_system=255)
        assert u.wait_heartbeat(timeout=10) is not None
        m.close()
        u.close()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    bad = subprocess.run([str(binary("xcell-sim")), "--endpoint", "serial:/dev/ttyS0"], capture_output=True,
                         text=True, timeout=10)
    assert bad.returncode != 0 and "not a vehicle endpoint" in bad.stderr and "panicked" not in bad.stderr
