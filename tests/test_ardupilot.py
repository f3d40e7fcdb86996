"""Issue 24: the agent flies ArduPilot's own trad-heli SITL (`../shared/peers/ardupilot-heli/`)
as it flies the bundled simulator: take-off from the ground through the trad-heli sequence,
a mission file and a mission uploaded by a ground station, the safety rules. The same
pymavlink ground station watches. ArduPilot's own AUTO flies the same mission in the same
run, as the baseline a user compares against (times are printed, not asserted: they are
benchmarks, `tests/bench_ardupilot.py`).

The ArduPilot library (`cost-tables/library/ardupilot-heli.toml`) was characterized on
this SITL with `ma-agent characterize --connect`; the agent picks it for this vehicle (the
tests check that it says so)."""
import json
import math
import subprocess
import time

import pytest

import ardupilot
from conftest import ROOT, binary
from groundstation import M
from vehicles import require_sitl

MISSIONS = ROOT / "missions"


@pytest.fixture
def sitl():
    require_sitl()
    v = ardupilot.Sitl()
    yield v
    v.close()


def agent(v, *args):
    """`ma-agent fly` against the SITL on its SERIAL1 (TCP 5762 + 10 I), as a companion
    computer on a second radio would connect. Its stderr goes to a file in the SITL's
    directory (`proc.err_path`)."""
    cmd = [str(binary("ma-agent")), "fly", *args, "--connect", f"tcp:127.0.0.1:{v.port + 2}", "--json", "--restart",
           # The hover table only (built once for the suite, conftest): the pass-through
           # family members of every mission would take minutes each on 2 cores. The
           # family's figures against AUTO are the benchmark's (tests/bench_ardupilot.py).
           "--no-pass-tables"]
    err_path = f"{v.dir}/agent.err"
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=open(err_path, "w"), text=True)
    proc.err_path = err_path
    return proc


def finish(proc, timeout=900):
    out, _ = proc.communicate(timeout=timeout)
    err = open(proc.err_path).read()
    assert out.strip(), f"no summary (exit {proc.returncode}):\n{err[-4000:]}"
    return json.loads(out), err


def assert_flown(summary, err, n_waypoints):
    assert summary["reached"], (summary, err[-4000:])
    wps = summary["waypoints"]
    assert len(wps) == n_waypoints
    for w in wps:
        assert w["reached"] and w["error_m"] is not None, (w, err[-3000:])
        assert w["error_m"] <= 1.0 + 1e-6, (w, summary)


def test_the_agent_takes_off_from_the_ground_and_flies_a_mission_file_on_ardupilot(sitl):
    """From the ground, as a user would start it: EKF, GUIDED, interlock low, arm,
    interlock high, run-up, take-off, the mission through 1 m radii, hover at the end."""
    sitl.quiet()
    proc = agent(sitl, str(MISSIONS / "rectangle.waypoints"))
    summary, err = finish(proc)
    sitl.stream()
    assert_flown(summary, err, 4)
    assert "taking off" in err, err[-3000:]
    assert "flying the built-in library `ardupilot-heli`" in err, err[-3000:]
    # The course-frame start fly::align chose is in the summary: an offset within half the
    # library's 22.5 deg course step of the yaw, and the mission's plan from there.
    start = summary["start_plan"]
    assert start is not None and abs(start["course_offset_deg"]) <= 11.25 + 1e-6, start
    assert 0.0 < start["planned_mission_s"] < 120.0, start
    # It ends in hover at the last waypoint, still in GUIDED.
    lp = sitl.recv("LOCAL_POSITION_NED", 5.0)
    assert lp is not None and math.hypot(lp.vx, lp.vy) < 0.5, lp
    print(f"\nArduPilot SITL, rectangle: agent {summary['flight_time_s']:.2f} s, "
          f"captures {summary['captures']}, misses {[round(w['error_m'], 2) for w in summary['waypoints']]}")
    # AUTO on the same mission, same vehicle, same run: the baseline.
    auto_s, auto_miss = ardupilot.fly_auto(sitl, MISSIONS / "rectangle.waypoints")
    print(f"ArduPilot SITL, rectangle: AUTO {auto_s:.2f} s, closest approaches {[round(d, 2) for d in auto_miss]}")


def test_a_mission_uploaded_by_a_ground_station_is_flown_from_the_vehicle_on_ardupilot(sitl):
    """A pymavlink ground station uploads the mission on SERIAL0; the agent downloads it
    (`--from-vehicle`) on SERIAL1 and flies it; the ground station sees the progress in
    MISSION_CURRENT, and each waypoint's MISSION_ITEM_REACHED (as AUTO sends them), which
    ArduPilot forwards from the agent's link."""
    sitl.wait_ekf()
    items = ardupilot.wpl_items(MISSIONS / "survey.waypoints")
    assert sitl.upload(items) == M.MAV_MISSION_ACCEPTED
    proc = agent(sitl, "--from-vehicle")
    seqs, reached = set(), []
    deadline = time.time() + 600
    while proc.poll() is None and time.time() < deadline:
        msg = sitl.m.recv_match(type=["MISSION_CURRENT", "MISSION_ITEM_REACHED"], blocking=True, timeout=0.5)
        if msg is not None and msg.get_type() == "MISSION_CURRENT":
            seqs.add(msg.seq)
        elif msg is not None:
            reached.append(msg.seq)
    summary, err = finish(proc)
    wps = [k for k, it in enumerate(items) if k > 0 and it["command"] == M.MAV_CMD_NAV_WAYPOINT]
    assert_flown(summary, err, len(wps))
    assert len(seqs) >= 2, f"MISSION_CURRENT never moved: {seqs}"
    assert reached == wps, f"MISSION_ITEM_REACHED {reached}, waypoints at {wps}"


def test_leaving_guided_pauses_the_agent_and_guided_resumes_it_on_ardupilot(sitl):
    """The pilot (a ground station) takes over in LOITER mid-mission: the agent stops
    streaming and waits; back in GUIDED it finishes the mission."""
    sitl.takeoff(10.0)
    proc = agent(sitl, str(MISSIONS / "paper-example.waypoints"))
    # Wait for the agent to start flying, then take over.
    deadline = time.time() + 600
    started = False
    while time.time() < deadline and not started:
        g = sitl.m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.5)
        started = g is not None and math.hypot(g.vx, g.vy) > 1.0
        assert proc.poll() is None, open(proc.err_path).read()[-3000:]
    assert started, "the agent never flew"
    assert sitl.set_mode("LOITER") == M.MAV_RESULT_ACCEPTED
    sitl.wait_sim(4.0)
    assert sitl.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    summary, err = finish(proc)
    assert summary["reached"], (summary, err[-3000:])
    assert "left GUIDED" in err and "back in GUIDED" in err, err[-3000:]
