"""Issue 25: a mission's DO commands reach the autopilot at their place in the sequence, as
ArduPilot's AUTO runs them, and DO_JUMP repeats the circuit.

`missions/circuit.waypoints` (Mission Planner's layout): take-off, a 20 m square whose
second leg sets servo 9 to 1900 us and third takes a picture, servo 9 back to 1100 us
before a DO_JUMP that flies the square once more, then home and relay 0 on. A pymavlink
ground station on another link watches the vehicle's own SERVO_OUTPUT_RAW and position:
servo 9 must change between the right waypoints, on both laps, on the bundled simulator
and on ArduPilot's SITL alike, and every command must be acknowledged."""
import json
import math
import pathlib
import socket
import subprocess
import sys
import time

import pytest

import ardupilot
from conftest import ROOT, binary
from groundstation import M, Sim, free_port
from pymavlink import mavutil
from vehicles import VEHICLES, require_sitl

CIRCUIT = ROOT / "missions" / "circuit.waypoints"
HOME = (-35.363262, 149.165237)
# The legs flown, in order (north, east from home, m): the square twice (DO_JUMP), home.
FLOWN = [(20, 0), (20, 20), (0, 20)] * 2 + [(0, 0)]
# Servo 9 as it must read on the leg to each waypoint (the leg after the one reached).
SERVO9_ON_LEG = {1: 1900, 3: 1100, 4: 1900, 6: 1100}


def arrivals(track, points, within_m=1.0):
    """The vehicle time at which the track first comes within `within_m` of each point in
    turn (each after the previous one): where the agent reaches the waypoint. (Not the
    closest approach: at a corner the vehicle stops, turns on the spot and creeps on for a
    second or two before it leaves.)"""
    times, i = [], 0
    for (n, e) in points:
        while i < len(track) and math.hypot(track[i][1] - n, track[i][2] - e) > within_m:
            i += 1
        if i == len(track):
            break
        times.append(track[i][0])
    return times


def vehicle(kind):
    if kind == "xcell-sim":
        return Sim(binary("xcell-sim"), "--airborne", "0,0,10,0,0", speedup=10.0), 0
    require_sitl()
    return ardupilot.Sitl(), 2


@pytest.mark.parametrize("kind", VEHICLES)
def test_do_commands_reach_the_autopilot_between_the_right_waypoints(kind):
    v, port_offset = vehicle(kind)
    try:
        v.wait_sim(1.0) if kind == "xcell-sim" else v.wait_ekf()
        # The ground station watches the servo outputs and the position at 10 Hz.
        for msg_id in (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            v.m.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 100_000, 0, 0, 0, 0, 0)
        cmd = [str(binary("ma-agent")), "fly", str(CIRCUIT), "--connect", f"tcp:127.0.0.1:{v.port + port_offset}",
               "--json", "--restart", "--no-pass-tables"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        track, servo9 = [], []
        deadline = time.time() + 900
        while proc.poll() is None and time.time() < deadline:
            msg = v.m.recv_match(type=["GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "GLOBAL_POSITION_INT":
                n, e = ardupilot.ned_from_geo(*HOME, msg.lat / 1e7, msg.lon / 1e7)
                track.append((msg.time_boot_ms / 1000.0, n, e))
            elif not servo9 or servo9[-1][1] != msg.servo9_raw:
                servo9.append((msg.time_usec / 1e6, msg.servo9_raw))
        out, err = proc.communicate(timeout=60)
        assert out.strip(), f"no summary (exit {proc.returncode}):\n{err[-4000:]}"
        s = json.loads(out)
        assert s["reached"] and len(s["waypoints"]) == len(FLOWN), (s, err[-3000:])
        assert s["laps"] == 2 and "(lap 2)" in err, err[-3000:]
        # Every command acknowledged, each at its leg: servo, camera, servo on each lap,
        # the relay after the last waypoint.
        got = [(a["name"], a["leg"], a["lap"], a["result"]) for a in s["actions"]]
        ok = "MAV_RESULT_ACCEPTED"
        assert got == [("DO_SET_SERVO", 2, 1, ok), ("DO_DIGICAM_CONTROL", 3, 1, ok), ("DO_SET_SERVO", 4, 2, ok),
                       ("DO_SET_SERVO", 5, 2, ok), ("DO_DIGICAM_CONTROL", 6, 2, ok), ("DO_SET_SERVO", 7, 2, ok),
                       ("DO_SET_RELAY", 0, 2, ok)], got
        # What the ground station saw: servo 9 changed on the leg after the right waypoint.
        passed = arrivals(track, FLOWN)
        assert len(passed) == len(FLOWN), (passed, track[-5:])
        changes = [(t, pwm) for t, pwm in servo9 if pwm in (1100, 1900)]
        assert [pwm for _, pwm in changes] == [1900, 1100, 1900, 1100], servo9
        for (t, pwm), (leg, want) in zip(changes, sorted(SERVO9_ON_LEG.items())):
            assert pwm == want
            # After the vehicle came within 1 m of waypoint `leg` (the agent reaches it
            # at 0.5 m; both streams are sampled at 10 Hz), before the next one.
            assert passed[leg - 1] - 0.2 <= t <= passed[leg], (leg, t, passed)
        print(f"\n{kind}: circuit {s['flight_time_s']:.2f} s, servo 9 at "
              f"{[round(t - passed[0], 2) for t, _ in changes]} s after the first waypoint")
    finally:
        v.close()


def airborne_with_home(v, kind):
    """The vehicle in the air over home (the bundled one starts there; ArduPilot takes off),
    its HOME_POSITION, and `at(north_m, east_m)`: that offset from home in degE7."""
    if kind == "xcell-sim":
        v.wait_sim(1.0)
    else:
        v.takeoff(10.0)
    v.m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
    home = v.recv("HOME_POSITION", 5.0)
    assert home is not None
    lat0, lon0 = home.latitude / 1e7, home.longitude / 1e7
    r = 6378137.0

    def at(n, e):
        return (int(round((lat0 + math.degrees(n / r)) * 1e7)),
                int(round((lon0 + math.degrees(e / (r * math.cos(math.radians(lat0))))) * 1e7)))

    return home, at


@pytest.mark.parametrize("kind", VEHICLES)
def test_an_unlimited_loiter_holds_until_the_ground_station_sets_the_next_item(kind):
    """NAV_LOITER_UNLIM in a mission a ground station uploaded: the agent (`--from-vehicle`)
    hovers there until the ground station sets the next item current (MISSION_SET_CURRENT,
    as QGroundControl's "continue from here"), then flies the rest, as AUTO would."""
    v, port_offset = vehicle(kind)
    try:
        home, at = airborne_with_home(v, kind)
        loiter = (12.0, 12.0)
        items = [dict(frame=0, command=16, x=home.latitude, y=home.longitude, z=home.altitude / 1000.0)]
        for cmd, (n, e) in ((16, (12.0, 0.0)), (17, loiter), (16, (0.0, 12.0))):
            x, y = at(n, e)
            items.append(dict(frame=3, command=cmd, x=x, y=y, z=10.0))
        assert v.upload(items) == M.MAV_MISSION_ACCEPTED
        # The hold is the subject, not the corners: without pass-through tables the flight
        # does not build (and finish, after landing) their members, 75 s of a cold run.
        proc = subprocess.Popen([str(binary("ma-agent")), "fly", "--from-vehicle", "--connect",
                                 f"tcp:127.0.0.1:{v.port + port_offset}", "--json", "--restart",
                                 "--no-pass-tables"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        held_from, released_at = None, None
        deadline = time.time() + 900
        while proc.poll() is None and time.time() < deadline:
            msg = v.m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.5)
            if msg is None or released_at is not None:
                continue
            n, e = msg.x - home.x, msg.y - home.y
            off = math.hypot(n - loiter[0], e - loiter[1])
            if held_from is None and off < 1.0 and math.hypot(msg.vx, msg.vy) < 0.3:
                held_from = msg.time_boot_ms / 1000.0
            if held_from is not None and off > 2.0:
                raise AssertionError(f"left the loiter before being told, at ({n:.1f}, {e:.1f})")
            if held_from is not None and msg.time_boot_ms / 1000.0 - held_from > 8.0:
                # Held 8 s of vehicle time: the ground station says go on.
                v.m.mav.mission_set_current_send(1, 1, 3)
                released_at = msg.time_boot_ms / 1000.0
        out, err = proc.communicate(timeout=60)
        assert released_at is not None, f"never held at the loiter:\n{err[-3000:]}"
        s = json.loads(out)
        assert s["reached"] and len(s["waypoints"]) == 3, (s, err[-3000:])
        assert "the unlimited loiter at item 2 ends" in err, err[-3000:]
        assert s["waypoints"][2]["error_m"] <= 1.0
    finally:
        v.close()


def fly_setting_current(v, port_offset, home, points, set_seq, connect=None, gs=None):
    """Flies the vehicle's own mission (`--from-vehicle`, uploaded before; the agent on
    `connect`, default its own link to the vehicle) and, once the vehicle is 4 m north of
    home on its way to the first waypoint, sets item `set_seq` current as a ground station
    does (MISSION_SET_CURRENT, on `gs`, default the test's own link). Returns the summary,
    stderr, the closest approach to each of `points` (m from home) and the MISSION_CURRENT
    values seen on the test's link, in order."""
    connect = connect or f"tcp:127.0.0.1:{v.port + port_offset}"
    proc = subprocess.Popen([str(binary("ma-agent")), "fly", "--from-vehicle", "--connect", connect,
                             "--json", "--restart", "--no-pass-tables"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    jumped, closest, currents = False, [math.inf] * len(points), []
    deadline = time.time() + 600
    while proc.poll() is None and time.time() < deadline:
        msg = v.m.recv_match(type=["LOCAL_POSITION_NED", "MISSION_CURRENT"], blocking=True, timeout=0.5)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_CURRENT":
            if not currents or currents[-1] != msg.seq:
                currents.append(msg.seq)
            continue
        n, e = msg.x - home.x, msg.y - home.y
        for k, (pn, pe) in enumerate(points):
            closest[k] = min(closest[k], math.hypot(n - pn, e - pe))
        if not jumped and n > 4.0:
            (gs or v.m).mav.mission_set_current_send(1, 1, set_seq)
            jumped = True
    out, err = proc.communicate(timeout=60)
    assert jumped, f"never left home:\n{err[-3000:]}"
    return json.loads(out), err, closest, currents


@pytest.mark.parametrize("kind", VEHICLES)
def test_a_ground_station_jump_in_flight_goes_on_from_the_item_set_current(kind):
    """Issue 25: while the agent flies a mission downloaded from the vehicle, the ground
    station sets a later item current (MISSION_SET_CURRENT, QGroundControl's "go to this
    item"): as AUTO would, the vehicle leaves the leg it is on and flies to that item; the
    waypoints in between are not flown and are reported skipped, and the vehicle's
    MISSION_CURRENT moves on with it."""
    v, port_offset = vehicle(kind)
    try:
        home, at = airborne_with_home(v, kind)
        points = [(60.0, 0.0), (60.0, 20.0), (0.0, 20.0)]
        items = [dict(frame=0, command=16, x=home.latitude, y=home.longitude, z=home.altitude / 1000.0)]
        for (n, e) in points:
            x, y = at(n, e)
            items.append(dict(frame=3, command=16, p2=1.0, x=x, y=y, z=10.0))
        assert v.upload(items) == M.MAV_MISSION_ACCEPTED
        # On its way to item 1, the ground station sends it to item 3.
        s, err, closest, currents = fly_setting_current(v, port_offset, home, points, 3)
        assert s["reached"], (s, err[-3000:])
        assert "the mission goes on at item 3" in err, err[-3000:]
        assert [w["skipped"] for w in s["waypoints"]] == [True, True, False], s["waypoints"]
        assert s["waypoints"][2]["reached"] and s["waypoints"][2]["error_m"] <= 1.0, s["waypoints"]
        # Items 1 and 2 were never flown to: the vehicle turned for item 3 well short of them.
        assert closest[0] > 10.0 and closest[1] > 10.0, (closest, err[-3000:])
        assert closest[2] <= 1.0, closest
        assert 3 in currents and 2 not in currents[currents.index(3):], currents
    finally:
        v.close()


def do_jump_mission(v, kind):
    """Airborne over home, with this mission uploaded: 1 and 2 waypoints, 3 a DO_JUMP to 1
    repeated once, 4 a waypoint (flown 1, 2, 1, 2, 4). Returns home and the waypoints (m
    north, east of home)."""
    home, at = airborne_with_home(v, kind)
    points = [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0)]
    items = [dict(frame=0, command=16, x=home.latitude, y=home.longitude, z=home.altitude / 1000.0)]
    for k, (n, e) in enumerate(points):
        if k == 2:
            items.append(dict(frame=2, command=177, p1=1.0, p2=1.0, x=0, y=0, z=0.0))
        x, y = at(n, e)
        items.append(dict(frame=3, command=16, p2=1.0, x=x, y=y, z=10.0))
    assert v.upload(items) == M.MAV_MISSION_ACCEPTED
    return home, points


@pytest.mark.parametrize("kind", VEHICLES)
def test_a_do_jump_set_current_in_flight_takes_the_jump(kind, tmp_path):
    """Issue 25: the ground station sets a DO_JUMP item current. ArduPilot starts the
    mission from it (`AP_Mission::set_current_cmd`, then `get_next_cmd` through the jump,
    counting one repeat), answers the requesting link with the DO_JUMP's own seq, then
    reports the jump's target as its current item on every link; the bundled vehicle does
    the same. Behind MAVProxy, which forwards the vehicle's answer to every output, the
    agent sees the DO_JUMP's seq and takes the jump as AUTO would: set on the way to the
    first lap's item 1, the flight goes on at the second lap's item 1 (the first lap's two
    legs skipped), then 2 and 4."""
    v, port_offset = vehicle(kind)
    mavproxy = None
    try:
        home, points = do_jump_mission(v, kind)
        agent_port, gs_port = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
        mavproxy = subprocess.Popen(
            [str(pathlib.Path(sys.executable).parent / "mavproxy.py"), "--master",
             f"tcp:127.0.0.1:{v.port + port_offset}", "--out", f"udp:127.0.0.1:{agent_port}",
             "--out", f"udp:127.0.0.1:{gs_port}", "--daemon", "--non-interactive", "--streamrate", "-1",
             "--state-basedir", str(tmp_path), "--default-modules", "link"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
        gs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gs_port}", source_system=255, source_component=190,
                                        dialect="ardupilotmega")
        assert gs.wait_heartbeat(timeout=20) is not None, "no HEARTBEAT through MAVProxy"
        s, err, closest, currents = fly_setting_current(
            v, port_offset, home, points, 3, connect=f"udpin:127.0.0.1:{agent_port}", gs=gs)
        said = [line for line in err.splitlines() if "ground station" in line]
        assert any("the mission goes on at item 1 (waypoint 3)" in line for line in said), (said, currents)
        assert s["reached"], (s, err[-3000:])
        assert [w["skipped"] for w in s["waypoints"]] == [True, True, False, False, False], s["waypoints"]
        assert all(w["reached"] for w in s["waypoints"][2:]), s["waypoints"]
        assert closest[1] <= 1.0 and closest[2] <= 1.0, closest
        # The test's own link, direct: only the item held (1), never the DO_JUMP's 3.
        assert 3 not in currents, currents
    finally:
        if mavproxy is not None:
            mavproxy.terminate()
            mavproxy.wait(timeout=10)
        v.close()


SPLINE_LOITER = ROOT / "missions" / "spline-loiter.waypoints"


def longest_stay(track, point, within_m=1.0):
    """The longest stretch of vehicle time the track stays within `within_m` of `point`,
    and the yaws seen in it (deg)."""
    best, start, yaws, best_yaws = 0.0, None, [], []
    for t, n, e, yaw in track:
        if math.hypot(n - point[0], e - point[1]) <= within_m:
            if start is None:
                start, yaws = t, []
            yaws.append(yaw)
            if t - start > best:
                best, best_yaws = t - start, list(yaws)
        else:
            start = None
    return best, best_yaws


@pytest.mark.parametrize("kind", VEHICLES)
def test_spline_loiter_holds_turns_and_circles_where_the_mission_says(kind):
    """`missions/spline-loiter.waypoints` as a ground station sees it: the loiter turn is
    flown around its centre (8 m, every octant), the LOITER_TIME hovers 3 s at its
    waypoint with the nose turned to CONDITION_YAW's 90 degrees, the NAV_DELAY hovers 2 s,
    and the RTL ends at home."""
    v, port_offset = vehicle(kind)
    try:
        v.wait_sim(1.0) if kind == "xcell-sim" else v.wait_ekf()
        for msg_id in (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,):
            v.m.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 100_000, 0, 0, 0, 0, 0)
        cmd = [str(binary("ma-agent")), "fly", str(SPLINE_LOITER), "--connect",
               f"tcp:127.0.0.1:{v.port + port_offset}", "--json", "--restart", "--no-pass-tables"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        track = []
        deadline = time.time() + 900
        while proc.poll() is None and time.time() < deadline:
            msg = v.m.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.5)
            if msg is not None and msg.relative_alt > 5000:
                n, e = ardupilot.ned_from_geo(*HOME, msg.lat / 1e7, msg.lon / 1e7)
                track.append((msg.time_boot_ms / 1000.0, n, e, (msg.hdg / 100.0) % 360.0))
        out, err = proc.communicate(timeout=60)
        s = json.loads(out)
        assert s["reached"], (s, err[-3000:])
        # The loiter turn: around (30 N, 40 E) at 8 m, every octant visited.
        octants = {int((math.degrees(math.atan2(e - 40, n - 30)) % 360) // 45)
                   for _, n, e, _ in track if 6.5 <= math.hypot(n - 30, e - 40) <= 9.5}
        assert len(octants) == 8, octants
        # LOITER_TIME 3 s at (10 N, 40 E), nose to 90 degrees.
        stay, yaws = longest_stay(track, (10.0, 40.0))
        assert stay >= 3.0 - 0.2, stay
        assert any(abs(y - 90.0) <= 5.0 for y in yaws), yaws[::5]
        # NAV_DELAY 2 s after the waypoint at (0 N, 10 E).
        stay, _ = longest_stay(track, (0.0, 10.0))
        assert stay >= 2.0 - 0.2, stay
        # RTL: back over the vehicle's home (ArduPilot's SITL boots 0.6 m west of the
        # mission's home, HOME), within the RTL leg's 0.5 m radius and 0.5 m of drift.
        v.m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
        home = v.recv("HOME_POSITION", 5.0)
        assert home is not None, "no HOME_POSITION"
        hn, he = ardupilot.ned_from_geo(*HOME, home.latitude / 1e7, home.longitude / 1e7)
        assert math.hypot(track[-1][1] - hn, track[-1][2] - he) <= 1.0, (track[-1], (hn, he))
        print(f"\n{kind}: spline-loiter {s['flight_time_s']:.2f} s")
    finally:
        v.close()
