"""ma-agent against a scripted pymavlink vehicle: what it sends, and what it does when the
vehicle leaves GUIDED, when state goes stale, when the heartbeat is lost, on SIGINT."""
import json
import math
import signal
import subprocess
import time

from conftest import binary
from fake_vehicle import FakeVehicle

MISSION = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584\t1\n"
           "1\t0\t3\t16\t0\t0\t0\t0\t-35.363082\t149.165237\t10\t1\n")  # 20 m north


def is_hover(m):
    return m.vx == 0 and m.vy == 0 and m.yaw_rate == 0


def test_setpoints_and_safety_behaviour(tmp_path):
    mission = tmp_path / "north.waypoints"
    mission.write_text(MISSION)
    v = FakeVehicle(rate_hz=20.0)
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port}",
                              "--json", "--timeout", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)
        sps = v.setpoints_between(1.5, 3.5)
        # One set-point per state update: frame BODY_OFFSET_NED (9), velocity + yaw rate only.
        assert 30 <= len(sps) <= 50, len(sps)
        for m in sps:
            assert m.coordinate_frame == 9 and m.type_mask == 1479
            assert m.target_system == 1 and m.target_component == 1
            assert all(math.isfinite(x) for x in (m.vx, m.vy, m.vz, m.yaw_rate))
            # inside the default (full-envelope) library's commands plus the agent's 20 % margin
            assert abs(m.vx) <= 12.1 and abs(m.vy) <= 1.3 and abs(m.yaw_rate) <= 1.55 and abs(m.vz) <= 1.5
        assert any(m.vx > 0.4 for m in sps), "it should head for the waypoint 20 m north"
        # Time-to-go and distance go to the ground station; events as STATUSTEXT.
        ttg = [n for n in v.named if n.name == "MA_TTG"]
        assert ttg and all(n.value > 0 for n in ttg)
        assert any(n.name == "MA_DIST" and abs(n.value - 20.0) < 1.0 for n in v.named)
        assert any("ma-agent: flying 1 waypoints" in t for t in v.texts)
        # The pilot takes over (LOITER): the agent stops sending, then resumes in GUIDED.
        v.mode = 5
        time.sleep(2.0)
        assert v.setpoints_between(4.0 + 1.2, 6.0) == []
        v.mode = 4
        time.sleep(1.5)
        assert len(v.setpoints_between(6.0 + 1.2, 7.5)) > 0
        # Stale state: hover commands while the heartbeat is there.
        v.stream_state = False
        time.sleep(2.5)
        stale = v.setpoints_between(7.5 + 1.1, 10.0)
        assert stale and all(is_hover(m) for m in stale), stale
        v.stream_state = True
        time.sleep(0.5)
        # Heartbeat lost: nothing is sent after HEARTBEAT_LOST (3 s), until it comes back.
        v.heartbeats = False
        v.stream_state = False
        time.sleep(5.0)
        assert v.setpoints_between(10.5 + 3.6, 15.5) == []
        v.heartbeats = True
        v.stream_state = True
        time.sleep(2.0)
        assert len(v.setpoints_between(15.5 + 1.2, 17.5)) > 0
        # The TCP connection drops: the agent reconnects and streams again.
        v.drop_client()
        time.sleep(3.0)
        assert len(v.setpoints_between(17.5 + 2.0, 20.5)) > 0, "no set-points after the reconnection"
        # SIGINT: a last hover command, a summary, a clean exit.
        agent.send_signal(signal.SIGINT)
        out, err = agent.communicate(timeout=10)
        assert agent.returncode == 2, err
        summary = json.loads(out)
        assert summary["reached"] is False and "interrupted" in summary["message"]
        assert "left GUIDED" in err and "resuming" in err and "no HEARTBEAT" in err
        assert "TCP link dropped" in err and "re-established" in err
        time.sleep(0.2)
        assert is_hover(v.setpoints[-1][1])
    finally:
        if agent.poll() is None:
            agent.kill()
        v.close()


def test_hostile_state_samples_are_dropped_not_flown(tmp_path):
    """Issue 15: LOCAL_POSITION_NED with z = NaN must not make a NaN set-point (the agent
    sends hover while the state is stale), and one time_boot_ms jumped by 1e9 ms must not
    end the flight nor count as flight time."""
    mission = tmp_path / "north.waypoints"
    mission.write_text(MISSION)
    v = FakeVehicle(rate_hz=20.0)
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port}",
                              "--json", "--timeout", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)
        assert v.setpoints, "the agent should be flying"
        v.nan_z = True
        time.sleep(2.5)
        v.nan_z = False
        time.sleep(1.0)
        v.jump_once_ms = 1_000_000_000
        time.sleep(2.0)
        assert agent.poll() is None, "one wild timestamp ended the flight: " + agent.stderr.read()
        late = v.setpoints_between(8.0, 9.0)
        assert late and any(m.vx > 0.4 for m in late), "it should still fly toward the waypoint"
        agent.send_signal(signal.SIGINT)
        out, err = agent.communicate(timeout=10)
        summary = json.loads(out)
        for _, m in v.setpoints:
            assert all(math.isfinite(x) for x in (m.vx, m.vy, m.vz, m.yaw_rate)), m
        nan_window = v.setpoints_between(3.0 + 1.2, 5.5)
        assert nan_window and all(is_hover(m) for m in nan_window[-5:]), "stale state: hover"
        rejected = summary["rejected_samples"]
        assert rejected["not_finite"] >= 20 and rejected["clock_jump"] == 1, rejected
        assert summary["flight_time_s"] < 30.0, summary
    finally:
        if agent.poll() is None:
            agent.kill()
        v.close()


def test_sigkill_leaves_a_readable_record_and_sigterm_in_set_up_a_summary(tmp_path):
    """Issue 15: the record is streamed (flushed every second), so a killed agent leaves
    what it flew; SIGTERM while the agent still waits for the vehicle ends with a summary."""
    mission = tmp_path / "north.waypoints"
    mission.write_text(MISSION)
    v = FakeVehicle(rate_hz=20.0)
    rec = tmp_path / "rec"
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port}",
                              "--record", str(rec)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)
        agent.kill()
        agent.wait(timeout=10)
        lines = (rec / "flight.csv").read_text().splitlines()
        assert lines[0].startswith("t_s,north_m,east_m") and len(lines) > 30, len(lines)
        # every complete row parses (the last one may be cut by the kill)
        for row in lines[1:-1]:
            cells = row.split(",")
            assert len(cells) == 16 and float(cells[0]) >= 0.0, row
    finally:
        if agent.poll() is None:
            agent.kill()
        v.close()
    v = FakeVehicle(rate_hz=20.0)
    v.stream_state = False  # never ready: no position estimate
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port}",
                              "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)
        agent.send_signal(signal.SIGTERM)
        out, err = agent.communicate(timeout=10)
        assert agent.returncode == 2, err
        summary = json.loads(out)
        assert summary["reached"] is False and summary["message"] == "interrupted during set-up", summary
    finally:
        if agent.poll() is None:
            agent.kill()
        v.close()


def test_a_lost_stream_request_is_sent_again_until_state_comes_at_the_control_rate(tmp_path):
    """The vehicle streams its state at 4 Hz by default and the first two requests for
    20 Hz are lost: the agent notices the low rate in flight and asks again."""
    mission = tmp_path / "north.waypoints"
    mission.write_text(MISSION)
    v = FakeVehicle(rate_hz=20.0)
    v.default_hz = 4.0
    v.lose_interval_requests = 2
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port}",
                              "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(7.0)
        assert v.lose_interval_requests == 0 and v.default_hz is None, "the request was not sent again"
        late = v.setpoints_between(5.0, 7.0)
        assert len(late) >= 30, len(late)  # 20 Hz again (one set-point per state message)
    finally:
        agent.kill()
        v.close()
