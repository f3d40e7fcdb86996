"""Missions as ground stations write them (issue 25): every item the agent does not fly is
listed by line before take-off; `--skip-unsupported` flies the rest with a warning per item
left out; a spline waypoint is flown as a waypoint; QGroundControl's survey is flown from
the simple items it stores."""
import json
import os
import subprocess

from conftest import binary

HOME = "0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584\t1\n"
MISSION = ("QGC WPL 110\n" + HOME +
           "1\t0\t3\t113\t1\t5\t-1\t0\t0\t0\t0\t1\n"                       # CONDITION_CHANGE_ALT
           "2\t0\t3\t82\t0\t0\t0\t0\t-35.36308\t149.165237\t10\t1\n"       # NAV_SPLINE_WAYPOINT, 20 m north
           "3\t0\t3\t92\t1\t0\t0\t0\t0\t0\t0\t1\n"                         # NAV_GUIDED_ENABLE
           "4\t0\t3\t16\t0\t1.0\t0\t0\t-35.36308\t149.16546\t10\t1\n")     # NAV_WAYPOINT, 20 m east of it


def run(path, *args):
    return subprocess.run([str(binary("ma-agent")), "fly", str(path), "--json", "--no-pass-tables", *args],
                          capture_output=True, text=True, timeout=600, env={**os.environ, "RUST_BACKTRACE": "1"})


def test_every_unsupported_item_is_listed_by_line_before_take_off(tmp_path):
    path = tmp_path / "camera.waypoints"
    path.write_text(MISSION)
    proc = run(path)
    assert proc.returncode == 1, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "panicked" not in err, err
    assert "line 3: command 113 is not supported (CONDITION_CHANGE_ALT)" in err, err
    assert "line 5: command 92 is not supported (NAV_GUIDED_ENABLE)" in err, err
    assert "--skip-unsupported" in err and "started the bundled simulator" not in err, err
    # A DO_CHANGE_SPEED slower than any trim that moves: refused before take-off, with its line.
    path.write_text(MISSION.replace("\t113\t1\t5\t", "\t178\t1\t0.05\t").replace("\t92\t", "\t206\t"))
    proc = run(path)
    assert proc.returncode == 1, proc.stderr
    err = proc.stderr.strip()
    assert "line 3: DO_CHANGE_SPEED to 0.05 m/s" in err and "no trim that moves" in err, err
    assert "panicked" not in err and "started the bundled simulator" not in err, err


def test_skip_unsupported_flies_the_rest_and_warns_per_item(tmp_path):
    path = tmp_path / "camera.waypoints"
    path.write_text(MISSION.replace("\t", " "))  # Mission Planner's spaces
    proc = run(path, "--skip-unsupported")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["reached"] and len(s["waypoints"]) == 2, (s, proc.stderr[-3000:])
    assert all(w["error_m"] <= 1.0 for w in s["waypoints"]), s
    warnings = [line for line in proc.stderr.splitlines() if "is not flown (--skip-unsupported)" in line]
    assert len(warnings) == 2, proc.stderr
    assert "line 3: command 113 (CONDITION_CHANGE_ALT)" in warnings[0], warnings
    assert "line 5: command 92 (NAV_GUIDED_ENABLE)" in warnings[1], warnings


def test_the_bundled_simulator_starts_at_the_plans_home(tmp_path):
    """A plan made in Zurich flies on the bundled simulator (it used to be refused as
    16,000 km from the simulator's default home at CMAC)."""
    lat, lon = 47.397742, 8.545594
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 3, "vehicleType": 4, "cruiseSpeed": 15, "hoverSpeed": 5,
                        "plannedHomePosition": [lat, lon, 488.0],
                        "items": [
                            {"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": True, "doJumpId": 1,
                             "params": [0, 0, 0, None, lat, lon, 10]},
                            {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "doJumpId": 2,
                             "params": [0, 0, 0, None, lat + 0.00018, lon, 10]}]},
            "geoFence": {"version": 2, "circles": [], "polygons": []},
            "rallyPoints": {"version": 2, "points": []}}
    path = tmp_path / "zurich.plan"
    path.write_text(json.dumps(plan))
    proc = run(path)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["reached"] and s["waypoints"][0]["error_m"] <= 0.5, (s, proc.stderr[-3000:])
