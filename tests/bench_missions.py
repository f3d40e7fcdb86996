"""Benchmark (issue 25): the shipped missions' times, the table policy beside the
ArduPilot-like `--policy wpnav` on the bundled simulator and, with `--sitl`, beside
ArduPilot's own AUTO on its trad-heli SITL in the same run.

    tests/.venv/bin/python tests/bench_missions.py [--missions circuit spline-loiter survey-camera]
        [--sitl] [--no-pass-tables] [--json FILE]

Bundled simulator: `ma-agent fly FILE --json`, robust policy then `--policy wpnav`, each from
the mission's sidecar start (`FILE.sim.toml`). Time: the summary's `flight_time_s`, from the
first set-point to the last waypoint reached in hover (for a mission that ends in RTL, over
home before the landing).

SITL (`--sitl`, a fresh SITL per mission, RTL_ALT 0 so that RTL returns at the mission's
altitude as the agent does): take-off to 10 m in GUIDED, AUTO flies the mission (uploaded
as MAVProxy's `wp load` would; a `.plan`'s complex items as the simple items QGroundControl
stores in them), timed from AUTO engaged to the vehicle over the last navigation item's
position (home for RTL) within 1 m and under 0.3 m/s with that item current; GUIDED back
over home; then `ma-agent fly FILE --connect` with the library it picks for the vehicle.
Columns: each time, reached, the worst waypoint error and the DO commands acknowledged."""
import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import ardupilot  # noqa: E402
from bench_ardupilot import back_over_home  # noqa: E402
from groundstation import M  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
AGENT = ROOT / "target" / "release" / "ma-agent"
NAV_MAX = 95  # MAV_CMD_NAV_LAST: commands below it are navigation commands


def mission_path(name):
    for ext in (".waypoints", ".plan"):
        p = ROOT / "missions" / f"{name}{ext}"
        if p.exists():
            return p
    raise SystemExit(f"bench_missions: no missions/{name}.waypoints or .plan")


def plan_items(path):
    """A QGroundControl `.plan` as MISSION_ITEM_INT fields, item 0 home: simple items (7
    params, or `coordinate` and 4 params; null as 0) and the simple items of complex ones."""
    d = json.loads(path.read_text())["mission"]
    lat, lon, alt = d["plannedHomePosition"]
    items = [dict(frame=0, command=16, p1=0, p2=0, p3=0, p4=0, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)),
                  z=alt)]

    def simple(it):
        p = [0.0 if v is None else float(v) for v in it["params"]]
        if "coordinate" in it:
            p = p[:4] + [float(c) for c in it["coordinate"]]
        items.append(dict(frame=it["frame"], command=it["command"], p1=p[0], p2=p[1], p3=p[2], p4=p[3],
                          x=int(round(p[4] * 1e7)), y=int(round(p[5] * 1e7)), z=p[6]))

    for it in d["items"]:
        if it["type"] == "SimpleItem":
            simple(it)
        else:
            for s in it["TransectStyleComplexItem"]["Items"]:
                simple(s)
    return items


def fly_auto(v, items, sim_timeout=600.0):
    """AUTO over the whole mission; returns vehicle seconds (see the module's doc)."""
    assert v.upload(items) == M.MAV_MISSION_ACCEPTED, "AUTO mission upload refused"
    v.m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
    home = v.recv("HOME_POSITION", 5.0)
    assert home is not None, "no HOME_POSITION"
    last = max(i for i, it in enumerate(items) if i > 0 and it["command"] < NAV_MAX)
    it = items[last]
    if it["command"] == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        end = (home.x, home.y)
    else:
        n, e = ardupilot.ned_from_geo(home.latitude / 1e7, home.longitude / 1e7, it["x"] / 1e7, it["y"] / 1e7)
        end = (n + home.x, e + home.y)
    with ardupilot.positions_at_20_hz(v):
        assert v.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
        t0, current = v.now_ms(), 0
        deadline = time.time() + v.wall_timeout(sim_timeout)
        while time.time() < deadline:
            msg = v.m.recv_match(type=["LOCAL_POSITION_NED", "MISSION_CURRENT"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "MISSION_CURRENT":
                current = msg.seq
            elif (current == last and math.hypot(msg.x - end[0], msg.y - end[1]) <= 1.0
                  and math.hypot(msg.vx, msg.vy) <= 0.3):
                return (msg.time_boot_ms - t0) / 1000.0
    raise AssertionError(f"AUTO did not finish within {sim_timeout} s of vehicle time (current item {current})")


def fly_agent(path, extra):
    cmd = [str(AGENT), "fly", str(path), "--json", "--restart", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if not proc.stdout.strip():
        raise AssertionError(f"{' '.join(cmd)} gave no summary:\n{proc.stderr[-3000:]}")
    s = json.loads(proc.stdout)
    worst = max((w["error_m"] if w["error_m"] is not None else math.inf) for w in s["waypoints"])
    acked = sum(a["result"] in ("MAV_RESULT_ACCEPTED", "done") for a in s.get("actions", []))
    return dict(time_s=s["flight_time_s"], reached=s["reached"], worst_m=worst, actions=f"{acked}/{len(s.get('actions', []))}",
                laps=s.get("laps"))


def row(mission, who, r):
    print(f"{mission:<16} {who:<22} {r['time_s']:>8.2f} {str(r.get('reached', '')):>8} "
          f"{r.get('worst_m', math.nan):>8.2f} {r.get('actions', ''):>8}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--missions", nargs="*", default=["circuit", "spline-loiter", "survey-camera"])
    ap.add_argument("--sitl", action="store_true", help="also AUTO and the agent on ArduPilot's SITL")
    ap.add_argument("--no-pass-tables", action="store_true")
    ap.add_argument("--json", type=pathlib.Path)
    args = ap.parse_args()
    os.environ.setdefault("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))
    os.environ.setdefault("MA_JOURNAL_DIR", tempfile.mkdtemp(prefix="bench-missions-"))
    extra = ["--no-pass-tables"] if args.no_pass_tables else []
    out = []
    print(f"{'mission':<16} {'who':<22} {'time s':>8} {'reached':>8} {'worst m':>8} {'DOs ok':>8}")
    for name in args.missions:
        path = mission_path(name)
        for who, flags in (("robust (bundled sim)", []), ("wpnav (bundled sim)", ["--policy", "wpnav"])):
            r = fly_agent(path, flags + extra)
            row(name, who, r)
            out.append(dict(mission=name, who=who, **r))
        if not args.sitl:
            continue
        items = ardupilot.wpl_items(path) if path.suffix == ".waypoints" else plan_items(path)
        v = ardupilot.Sitl(params={"RTL_ALT": 0})
        try:
            v.takeoff(10.0)
            auto = dict(time_s=fly_auto(v, items))
            row(name, "AUTO (SITL)", auto)
            out.append(dict(mission=name, who="AUTO (SITL)", **auto))
            back_over_home(v)
            v.quiet()
            r = fly_agent(path, ["--connect", f"tcp:127.0.0.1:{v.port + 2}"] + extra)
            row(name, "robust (SITL)", r)
            out.append(dict(mission=name, who="robust (SITL)", **r))
        finally:
            v.close()
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
