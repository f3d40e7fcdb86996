"""ma-agent flying the shipped missions on the bundled simulator, as a user runs it."""
import json
import math
import os
import re
import socket
import time
import subprocess

import pytest

from conftest import ROOT, binary


def fly(mission, *args, timeout=600):
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(ROOT / "missions" / mission), "--json", *args],
                          capture_output=True, text=True, timeout=timeout)
    return proc


@pytest.mark.parametrize("policy", ["robust", "nominal", "pursuit"])
def test_paper_example_ends_in_hover_within_half_a_metre(policy, tmp_path):
    proc = fly("paper-example.waypoints", "--policy", policy, "--record", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] is True and out["policy"] == policy
    assert out["final_error_m"] <= 0.5
    if policy == "pursuit":
        assert out["goal_radius_m"] is None  # a baseline flies without a table
    else:
        assert abs(out["goal_radius_m"] - 0.5) < 1e-6, out["goal_radius_m"]
    (wp,) = out["waypoints"]
    assert wp["reached"] and wp["error_m"] <= 0.5
    assert 5.0 < wp["flown_time_s"] < 120.0
    assert wp["predicted_time_s"] > 5.0
    assert abs(out["flight_time_s"] - wp["flown_time_s"]) < 1.0
    # The record: one CSV row per control step, and the flown path drawn over the plan.
    rows = (tmp_path / "flight.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,north_m,east_m,alt_m,heading_deg")
    assert len(rows) > 5 * 20  # at least 5 s at 20 Hz
    last = rows[-1].split(",")
    assert abs(float(last[1]) - 5.1) < 1.0 and abs(float(last[2]) - 24.9) < 1.0
    svg = (tmp_path / "flight.svg").read_text()
    assert svg.startswith("<svg") and "flown" in svg


def test_survey_takes_off_from_the_ground_and_lands():
    proc = fly("survey.waypoints", "--speedup", "20")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and len(out["waypoints"]) == 4
    assert all(w["reached"] and w["error_m"] <= 1.0 for w in out["waypoints"])
    assert abs(out["goal_radius_m"] - 0.8) < 1e-6, out["goal_radius_m"]  # of 1 m radii
    assert "on the ground" in proc.stderr and "interlock" in proc.stderr
    assert "landing (MAV_RESULT_ACCEPTED)" in proc.stderr


def test_take_off_in_real_time_runs_the_arming_sequence_once(tmp_path):
    """At speed-up 1 the vehicle's HEARTBEAT comes once a second, slower than the take-off
    retries: a stale disarmed HEARTBEAT must not make the agent take the interlock low
    again (which restarts the rotor run-up). A take-off and one waypoint 3 m away."""
    mission = tmp_path / "hop.waypoints"
    mission.write_text("QGC WPL 110\n"
                       "0\t1\t0\t16\t0\t0\t0\t0\t-35.36326200\t149.16523700\t584.000000\t1\n"
                       "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t6.000000\t1\n"
                       "2\t0\t3\t16\t0\t1.0\t0\t0\t-35.36323500\t149.16523700\t6.000000\t1\n")
    (tmp_path / "hop.sim.toml").write_text("speedup = 1\n")
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(mission), "--json"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["reached"]
    assert proc.stderr.count("waiting for the rotor run-up") == 1, proc.stderr
    assert "disarmed before take-off" not in proc.stderr, proc.stderr


def test_rectangle_flies_through_its_corners_faster_than_stopping_at_them():
    """Issue 11: the pass-through tables (default: the precomputed family's) fly the 97 m
    rectangle through every 1 m corner radius, faster than the hover table's look-ahead,
    than stopping, and than the ArduPilot-like wpnav, which cuts the corners outside them."""
    # Each mode flown twice, the better kept: the flights run against the wall clock at
    # the sidecar's speed-up 20, and on a loaded 2-core machine the agent's loop now and
    # then loses steps and the capture takes the last corner (measured: 21.1-24.9 s).
    times = {}
    for mode, args in [("pass", []), ("look-ahead", ["--no-pass-tables"]), ("stop", ["--stop-at-waypoints"])]:
        for _ in range(2):
            proc = fly("rectangle.waypoints", *args)
            assert proc.returncode == 0, proc.stderr
            out = json.loads(proc.stdout)
            assert out["reached"] and all(w["reached"] and w["error_m"] <= 1.0 for w in out["waypoints"]), out
            times[mode] = min(times.get(mode, math.inf), out["flight_time_s"])
    assert times["pass"] < times["look-ahead"] and times["pass"] < times["stop"], times
    # The ArduPilot-like baseline cuts the corners outside the 1 m radii and is slower.
    proc = fly("rectangle.waypoints", "--policy", "wpnav")
    assert proc.returncode == 0, proc.stderr
    wp = json.loads(proc.stdout)
    assert all(w["error_m"] > 1.0 for w in wp["waypoints"][:3]), wp
    assert times["pass"] < wp["flight_time_s"], (times, wp)


def test_pass_through_tables_of_the_family_serve_other_missions_and_the_exact_ones_fly_too(tmp_path):
    """Issue 11: the default pass-through tables come from the precomputed family: another
    mission whose corners round to the same members (the rectangle 1 m wider) builds
    nothing and still flies through every 1 m corner radius. The mission's own exact tables
    (--exact-pass-tables) fly it through its corners too, faster than the look-ahead."""
    first = fly("rectangle.waypoints")
    assert first.returncode == 0, first.stderr
    wider = tmp_path / "wider.waypoints"
    wider.write_text((ROOT / "missions" / "rectangle.waypoints").read_text().replace("149.16544079", "149.16545180"))
    (tmp_path / "wider.sim.toml").write_text((ROOT / "missions" / "rectangle.sim.toml").read_text())
    again = subprocess.run([str(binary("ma-agent")), "fly", str(wider), "--json"],
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    out = json.loads(again.stdout)
    assert out["reached"] and all(w["reached"] and w["error_m"] <= 1.0 for w in out["waypoints"]), out
    assert "building pass-through family member" not in again.stderr, again.stderr
    exact = fly("rectangle.waypoints", "--exact-pass-tables")
    assert exact.returncode == 0, exact.stderr
    ex = json.loads(exact.stdout)
    assert ex["reached"] and all(w["reached"] and w["error_m"] <= 1.0 for w in ex["waypoints"]), ex
    look = json.loads(fly("rectangle.waypoints", "--no-pass-tables").stdout)
    assert ex["flight_time_s"] < look["flight_time_s"], (ex, look)


def test_max_speed_is_never_exceeded_and_costs_time(tmp_path):
    """Issue 11: --max-speed leaves the library's faster trims out: the flown ground speed
    stays at the limit (plus the loop's tracking error), every corner is still inside its
    radius, and the capped flight is slower than the full envelope's."""
    proc = fly("rectangle.waypoints", "--max-speed", "3", "--record", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and all(w["reached"] and w["error_m"] <= 1.0 for w in out["waypoints"]), out
    rows = (tmp_path / "flight.csv").read_text().splitlines()
    head = rows[0].split(",")
    u, v, cu, cv = (head.index(k) for k in ("u_m_s", "v_m_s", "cmd_u_m_s", "cmd_v_m_s"))
    cells = [r.split(",") for r in rows[1:]]
    flown = max(math.hypot(float(c[u]), float(c[v])) for c in cells)
    commanded = max(math.hypot(float(c[cu]), float(c[cv])) for c in cells)
    # The record prints 3 decimals: a set-point turned off the axes (the aim into a
    # circle keeps the speed) reads up to 1e-3 m/s over.
    assert commanded <= 3.0 + 1e-3 and flown <= 3.3, (commanded, flown)
    fast = json.loads(fly("rectangle.waypoints").stdout)
    assert fast["flight_time_s"] < out["flight_time_s"], (fast, out)
    bad = fly("rectangle.waypoints", "--max-speed", "0.1")
    assert bad.returncode == 1 and "--max-speed 0.1" in bad.stderr and "no trim that moves" in bad.stderr
    assert "panicked" not in bad.stderr


def test_bad_missions_are_refused_before_take_off(tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584\t1\n"
                   "1\t0\t3\t113\t0\t0\t0\t0\t0\t0\t0\t1\n")
    # RUST_BACKTRACE=1, as on many developers' machines: still one line, no stack trace.
    env = {**os.environ, "RUST_BACKTRACE": "1"}
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(bad)], capture_output=True, text=True, timeout=60,
                          env=env)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "backtrace" not in proc.stderr, proc.stderr
    assert lines[0].startswith("ma-agent: error: " + str(bad) + ": line 3: command 113 is not supported"), lines
    far = tmp_path / "far.waypoints"
    far.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\t-35.0\t149.165237\t10\t1\n")
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(far)], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "beyond --max-range" in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr


def test_from_vehicle_downloads_the_uploaded_mission_and_flies_it():
    from groundstation import Sim, M
    sim = Sim(binary("xcell-sim"), "--param", "H_RSC_RUNUP_TIME=3", speedup=20.0)
    try:
        lat, lon = -35.363262, 149.165237
        items = [
            dict(frame=0, command=16, x=int(lat * 1e7), y=int(lon * 1e7), z=584.0),
            dict(frame=3, command=22, x=0, y=0, z=8.0),
            dict(frame=3, command=16, p2=1.0, x=int((lat + 0.0001) * 1e7), y=int((lon + 0.0001) * 1e7), z=8.0),
        ]
        assert sim.upload(items) == M.MAV_MISSION_ACCEPTED
        proc = subprocess.run([str(binary("ma-agent")), "fly", "--from-vehicle", "--connect",
                               f"tcp:127.0.0.1:{sim.port}", "--json"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout)
        assert out["reached"] and len(out["waypoints"]) == 1, out
        assert "downloaded 2 mission items" in proc.stderr
        # The hover goal is the downloaded mission's: 0.8 of its 1 m radius.
        assert abs(out["goal_radius_m"] - 0.8) < 1e-6, out["goal_radius_m"]
        # The ground station saw the vehicle reach the waypoint: ~11 m north, ~9 m east.
        while sim.m.recv_match(blocking=False) is not None:
            pass  # drain what queued up during the flight
        g = sim.recv("GLOBAL_POSITION_INT", 5.0)
        assert abs(g.lat / 1e7 - (lat + 0.0001)) < 2e-5 and abs(g.lon / 1e7 - (lon + 0.0001)) < 2e-5
    finally:
        sim.close()


def test_from_vehicle_resumes_at_the_vehicles_current_item_and_resets_it_when_done():
    """Issue 15: with the mission on the vehicle, its MISSION_CURRENT is the record a ground
    station resumes from: the agent starts there (the earlier waypoints count as reached),
    moves it on as it reaches each waypoint, and sets it back to the first when done."""
    from groundstation import Sim, M
    sim = Sim(binary("xcell-sim"), "--airborne", "0,0,10,0,0", speedup=20.0)
    try:
        lat, lon = -35.363262, 149.165237
        wp = lambda dn, de: dict(frame=3, command=16, p2=1.0, x=int((lat + dn) * 1e7), y=int((lon + de) * 1e7), z=10.0)
        items = [dict(frame=0, command=16, x=int(lat * 1e7), y=int(lon * 1e7), z=584.0),
                 wp(0.0001, 0.0), wp(0.0001, 0.0001), wp(0.0, 0.0001)]
        assert sim.upload(items) == M.MAV_MISSION_ACCEPTED
        sim.m.mav.mission_set_current_send(1, 1, 2)
        deadline = time.time() + 5
        while time.time() < deadline:
            mc = sim.m.recv_match(type="MISSION_CURRENT", blocking=True, timeout=1)
            if mc is not None and mc.seq == 2:
                break
        else:
            raise AssertionError("MISSION_SET_CURRENT did not take")
        proc = subprocess.run([str(binary("ma-agent")), "fly", "--from-vehicle", "--connect",
                               f"tcp:127.0.0.1:{sim.port}", "--json"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert "current mission item is 2" in proc.stderr and "resuming at waypoint 2/3" in proc.stderr, proc.stderr
        out = json.loads(proc.stdout)
        assert out["reached"] and [w["earlier_run"] for w in out["waypoints"]] == [True, False, False], out
        while sim.m.recv_match(blocking=False) is not None:
            pass
        deadline = time.time() + 5
        seqs = set()
        while time.time() < deadline:
            mc = sim.m.recv_match(type="MISSION_CURRENT", blocking=True, timeout=1)
            if mc is not None:
                seqs.add(mc.seq)
                if mc.seq == 1:
                    break
        assert 1 in seqs, seqs
    finally:
        sim.close()


def test_waits_for_a_booting_vehicle_and_retries_arming_until_the_pre_arm_checks_pass():
    """Issue 13: a vehicle with no position estimate for its first 40 s (as ArduPilot's EKF)
    and a transient arming refusal until 75 s: the agent waits, says what for, retries
    arming with the vehicle's reason, then flies the mission a ground station uploaded."""
    from groundstation import Sim, M
    sim = Sim(binary("xcell-sim"), "--param", "H_RSC_RUNUP_TIME=3", "--ekf-delay", "40", "--prearm-fail", "75",
              speedup=5.0)
    try:
        lat, lon = -35.363262, 149.165237
        items = [
            dict(frame=0, command=16, x=int(lat * 1e7), y=int(lon * 1e7), z=584.0),
            dict(frame=3, command=22, x=0, y=0, z=8.0),
            dict(frame=3, command=16, p2=1.0, x=int((lat + 0.00005) * 1e7), y=int(lon * 1e7), z=8.0),
        ]
        assert sim.upload(items) == M.MAV_MISSION_ACCEPTED
        proc = subprocess.run([str(binary("ma-agent")), "fly", "--from-vehicle", "--connect",
                               f"tcp:127.0.0.1:{sim.port}", "--json"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout)
        assert out["reached"], out
        assert "waiting for the vehicle" in proc.stderr and "position estimate" in proc.stderr, proc.stderr
        assert "arming refused (MAV_RESULT_FAILED): Arm: Gyros inconsistent" in proc.stderr, proc.stderr
    finally:
        sim.close()


def test_not_ready_vehicle_is_given_up_at_the_ready_timeout():
    from groundstation import Sim
    sim = Sim(binary("xcell-sim"), "--ekf-delay", "1000", speedup=1.0)
    try:
        proc = subprocess.run([str(binary("ma-agent")), "fly", str(ROOT / "missions" / "survey.waypoints"),
                               "--connect", f"tcp:127.0.0.1:{sim.port}", "--ready-timeout", "6"],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1
        assert proc.stderr.strip().splitlines()[-1] == (
            "ma-agent: error: the vehicle was not ready within 6 s (--ready-timeout): no position estimate "
            "(LOCAL_POSITION_NED, ATTITUDE), no home position"), proc.stderr
    finally:
        sim.close()


def test_a_killed_flight_resumes_at_the_next_waypoint_and_restart_flies_it_all(tmp_path):
    """Issue 15: SIGKILL after waypoint 1 of 2; the restarted agent does not fly waypoint 1
    again (journal), and --restart does."""
    mission = tmp_path / "two.waypoints"
    mission.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584\t1\n"
                       "1\t0\t3\t16\t0\t1.0\t0\t0\t-35.363172\t149.165237\t10\t1\n"
                       "2\t0\t3\t16\t0\t1.0\t0\t0\t-35.363172\t149.165347\t10\t1\n")
    (tmp_path / "two.sim.toml").write_text('airborne = "0,0,10,0,0"\nseed = 5\nspeedup = 2\n')
    env = {**os.environ, "MA_JOURNAL_DIR": str(tmp_path / "journal")}
    agent = subprocess.Popen([str(binary("ma-agent")), "fly", str(mission), "--json"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    sim_port = None
    try:
        for line in agent.stderr:
            if "started the bundled simulator on tcp:" in line:
                sim_port = int(line.split("tcp:", 1)[1].split()[0].rsplit(":", 1)[1])
            if "waypoint 1/2 reached" in line:
                agent.kill()
                break
        agent.wait(timeout=30)
    finally:
        if agent.poll() is None:
            agent.kill()
    # The bundled simulator does not outlive its SIGKILLed parent (--exit-with-stdin).
    assert sim_port is not None
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", sim_port), timeout=0.5).close()
        except OSError:
            break
        time.sleep(0.2)
    else:
        raise AssertionError(f"the bundled simulator on port {sim_port} still runs after its parent died")
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(mission), "--json"], capture_output=True, text=True,
                          timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "resuming at waypoint 2/2" in proc.stderr, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and [w["earlier_run"] for w in out["waypoints"]] == [True, False], out
    assert "waypoint 1/2 reached" not in proc.stderr
    assert not list((tmp_path / "journal").glob("*.json")), "the journal of a finished mission is removed"
    proc = subprocess.run([str(binary("ma-agent")), "fly", str(mission), "--json", "--restart"], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0 and "waypoint 1/2 reached" in proc.stderr, proc.stderr


def test_eval_quick_mode_writes_a_well_formed_report(tmp_path):
    proc = subprocess.run([str(binary("ma-agent")), "eval", "--scenario", "all", "--seeds", "5", "--mavlink", "2",
                           "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for scenario in ["random", "wind", "small-target"]:
        rows = (tmp_path / f"{scenario}.csv").read_text().splitlines()
        assert len(rows) == 36 and all(r.startswith(scenario + ",") for r in rows[1:])
        # The paper's numbers belong to its example only: the "paper" column is "-" here.
        table = [l for l in (tmp_path / f"{scenario}.md").read_text().splitlines() if l.startswith("| planned time")]
        assert table and all(l.split("|")[2].strip() == "-" for l in table), table
    rows = (tmp_path / "paper.csv").read_text().splitlines()
    header = rows[0].split(",")
    for col in ["scenario", "seed", "policy", "mode", "reached", "arrival_time_s", "predicted_time_s",
                "final_error_m", "path_length_m", "reentries"]:
        assert col in header
    body = [dict(zip(header, r.split(","))) for r in rows[1:]]
    # 5 seeds x (nominal, robust) x (planned, open_loop, closed_loop) + 5 pursuit flights.
    assert len(body) == 35
    assert {r["mode"] for r in body} == {"planned", "open_loop", "closed_loop"}
    assert {r["policy"] for r in body} == {"nominal", "robust", "pursuit"}
    for r in body:
        assert r["reached"] in ("true", "false")
        assert float(r["final_error_m"]) >= 0 and float(r["path_length_m"]) > 0
    md = (tmp_path / "paper.md").read_text()
    assert "9.45" in md and "18.92" in md  # the paper's numbers beside ours
    for scenario in ["paper", "random", "wind", "small-target"]:
        md = (tmp_path / f"{scenario}.md").read_text()
        # The three findings, each with its test, p-value and a verdict.
        findings = [l for l in md.split("## The paper's findings")[1].splitlines() if l.startswith("| 1.") or
                    l.startswith("| 2a.") or l.startswith("| 2b.") or l.startswith("| 3.") or
                    l.startswith("| 3b.")]
        assert len(findings) == 5, md
        for l in findings:
            cells = [c.strip() for c in l.split("|")[1:-1]]
            assert float(cells[4]) <= 1.0 and cells[5].split(":")[0] in ("holds", "does not hold", "not shown (no significant difference)"), l
        assert "Wilcoxon signed-rank" in md
    # Two seeds flown again through the real MAVLink path (ma-agent fly + xcell-sim over TCP).
    mav = (tmp_path / "paper.md").read_text().split("## The real MAVLink path (2 seeds)")[1]
    per_flight = [l for l in mav.splitlines() if l.startswith("| 1 |") or l.startswith("| 2 |")]
    assert len(per_flight) == 4, mav
    for l in per_flight:
        inproc, mavlink = float(l.split("|")[3]), float(l.split("|")[4])
        # 25.4 m at the paper library's 3 m/s at most: no flight can take under 8.5 s.
        assert 8.0 < mavlink < 120.0 and 8.0 < inproc < 120.0, l
    small = [dict(zip(header, r.split(","))) for r in (tmp_path / "small-target.csv").read_text().splitlines()[1:]]
    assert small and all(r["reached"] in ("true", "false") for r in small)
    for fig in ["paper-fig1-planned.svg", "paper-fig2-open-loop.svg", "paper-fig3-closed-loop.svg"]:
        svg = (tmp_path / fig).read_text()
        assert svg.startswith("<svg") and "Fig." in svg


def test_missions_scenario_passes_through_every_waypoint(tmp_path):
    """Issue 11: random 3-6 waypoint missions in-process; the robust policy finishes every
    mission with no waypoint missed (true closest approach within its 1 m radius), and
    passing through is not slower than stopping at each waypoint."""
    proc = subprocess.run([str(binary("ma-agent")), "eval", "--scenario", "missions", "--seeds", "8",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    rows = (tmp_path / "missions.csv").read_text().splitlines()
    header = rows[0].split(",")
    body = [dict(zip(header, r.split(","))) for r in rows[1:]]
    assert {r["policy"] for r in body} == {"robust", "robust-stop", "nominal", "wpnav", "pursuit"} and len(body) == 40
    robust = [r for r in body if r["policy"] == "robust"]
    assert all(r["reached"] == "true" and float(r["worst_miss_m"]) <= 1.0 for r in robust), robust
    stop = {r["seed"]: float(r["mission_time_s"]) for r in body if r["policy"] == "robust-stop"}
    mean = lambda v: sum(v) / len(v)  # noqa: E731
    assert mean([float(r["mission_time_s"]) for r in robust]) < mean(list(stop.values()))
    assert "| robust faster than pursuit |" in (tmp_path / "missions.md").read_text()


def test_eval_refuses_a_course_frame_library_it_cannot_fly():
    """ma-eval's in-process X-Cell takes body-frame commands: the ArduPilot library (course
    frame, course steps) is refused with the reason, not flown as something it is not."""
    proc = subprocess.run([str(binary("ma-agent")), "eval", "--scenario", "missions", "--seeds", "1",
                           "--library", str(ROOT / "cost-tables" / "library" / "ardupilot-heli.toml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "course frame" in proc.stderr and "ardupilot-heli" in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr


def test_do_change_speed_limits_the_legs_it_runs_on(tmp_path):
    """Issue 25: `missions/speed-changes.waypoints` sets 2 m/s after its first waypoint
    (DO_CHANGE_SPEED, ground speed) and the default speed back (-2) before the last. The
    two legs between fly the reduced library (`--max-speed 2`'s): commanded at most 2 m/s,
    flown at most 2.3 m/s once the vehicle has slowed (3 s into the first of them); the
    legs before and after fly faster; every waypoint within its radius."""
    # The hover tables' look-ahead (no pass-through family to build on a cold cache: the
    # speeds are what is checked).
    proc = fly("speed-changes.waypoints", "--record", str(tmp_path), "--no-pass-tables")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and len(out["waypoints"]) == 4, out
    assert all(w["error_m"] <= 1.0 for w in out["waypoints"]), out
    assert [a["name"] for a in out["actions"]] == ["DO_CHANGE_SPEED", "DO_CHANGE_SPEED"], out["actions"]
    assert "waypoint 2 on flies at most 2 m/s" in proc.stderr, proc.stderr[-3000:]
    rows = [r.split(",") for r in (tmp_path / "flight.csv").read_text().splitlines()]
    head, cells = rows[0], rows[1:]
    t, wp, u, v, cu, cv = (head.index(k) for k in ("t_s", "waypoint", "u_m_s", "v_m_s", "cmd_u_m_s", "cmd_v_m_s"))
    legs = sorted({int(c[wp]) for c in cells})
    assert len(legs) == 4, legs
    slow = [c for c in cells if int(c[wp]) in legs[1:3]]
    fast = [c for c in cells if int(c[wp]) in (legs[0], legs[3])]
    slow_from = float(slow[0][t]) + 3.0
    commanded = max(math.hypot(float(c[cu]), float(c[cv])) for c in slow[1:])
    flown = max(math.hypot(float(c[u]), float(c[v])) for c in slow if float(c[t]) >= slow_from)
    # To the record's 3 decimals (see test_max_speed_is_never_exceeded_and_costs_time).
    assert commanded <= 2.0 + 1e-3 and flown <= 2.3, (commanded, flown)
    assert max(math.hypot(float(c[u]), float(c[v])) for c in fast) > 3.0


def test_do_change_speed_legs_pass_through_with_the_reduced_librarys_own_members(tmp_path):
    """Issue 25: the legs under a DO_CHANGE_SPEED limit are passed through with pass-through
    family members of the reduced library (built from its own hover table), as the legs at
    the library's own speeds are with its members: every intermediate waypoint of
    `missions/speed-changes.waypoints` is entered with a pass-through table, the slow legs
    still commanded at most 2 m/s, every waypoint within its radius."""
    proc = fly("speed-changes.waypoints", "--record", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and len(out["waypoints"]) == 4, out
    assert all(w["error_m"] <= 1.0 for w in out["waypoints"]), out
    assert [w["pass_table"] for w in out["waypoints"]] == [True, True, True, False], out["waypoints"]
    rows = [r.split(",") for r in (tmp_path / "flight.csv").read_text().splitlines()]
    head, cells = rows[0], rows[1:]
    wp, cu, cv = (head.index(k) for k in ("waypoint", "cmd_u_m_s", "cmd_v_m_s"))
    legs = sorted({int(c[wp]) for c in cells})
    slow = [c for c in cells if int(c[wp]) in legs[1:3]]
    assert max(math.hypot(float(c[cu]), float(c[cv])) for c in slow[1:]) <= 2.0 + 1e-6


def test_bench_measures_a_guidance_at_the_rate_asked_and_refuses_a_bad_rate():
    """`ma-agent bench --rate`: the guidance it times is built for that control period (as
    `fly --rate`), and the loopback stand-in's states are answered."""
    bench = [str(binary("ma-agent")), "bench", "--samples", "50"]
    proc = subprocess.run([*bench, "--rate", "50"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    answered = re.search(r"(\d+) answered, p50 (\d+) us", proc.stdout)
    assert "guidance core step: p50" in proc.stdout and answered and int(answered[1]) > 0, proc.stdout
    proc = subprocess.run([*bench, "--rate", "0"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "--rate must be within 1..100 Hz" in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr


def test_on_the_ground_it_takes_off_while_the_table_builds_and_refuses_a_bad_table_before_arming(tmp_path):
    """Issue 26: on a cold cache the vehicle on the ground arms and takes off while the
    hover table builds (airborne before the table is ready), holds its hover until it is,
    then flies the mission; a corrupt --table is refused before any arming."""
    from groundstation import Sim, M
    sim = Sim(binary("xcell-sim"), speedup=10.0)
    try:
        bad = tmp_path / "bad.mat"
        bad.write_bytes(b"not a cost table")
        env = {**os.environ, "MA_TABLE_CACHE": str(tmp_path / "tables")}
        agent = [str(binary("ma-agent")), "fly", str(ROOT / "missions" / "paper-example.waypoints"),
                 "--connect", f"tcp:127.0.0.1:{sim.port}", "--json"]
        refused = subprocess.run([*agent, "--table", str(bad)], capture_output=True, text=True, timeout=120, env=env)
        assert refused.returncode != 0 and str(bad) in refused.stderr, refused.stderr
        assert "arming" not in refused.stderr and "panicked" not in refused.stderr, refused.stderr
        while sim.m.recv_match(blocking=False) is not None:
            pass
        hb = sim.recv("HEARTBEAT", 5.0, cond=lambda h: h.get_srcSystem() == 1)
        assert hb is not None and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, hb
        proc = subprocess.run(agent, capture_output=True, text=True, timeout=600, env=env)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout)
        assert out["reached"] and out["final_error_m"] <= 0.5, out
        assert "building the robust table" in proc.stderr, proc.stderr
        t = out["timings"]
        assert t["airborne_s"] < t["tables_ready_s"] <= t["first_setpoint_s"], t
    finally:
        sim.close()
