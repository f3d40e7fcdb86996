"""Benchmark (issue 24): the agent against ArduPilot's own AUTO on ArduPilot's trad-heli SITL,
same vehicle, same run, same start (hovering 10 m above home).

    tests/.venv/bin/python tests/bench_ardupilot.py [--missions rectangle zigzag] [--random 20]
        [--repeat 1] [--policy robust] [--no-pass-tables] [--wind SPEED] [--seed 1] [--json FILE] [--agent BIN]

For each mission: a fresh SITL (`run-sitl --speedup 4 --wipe`), take-off in GUIDED, AUTO flies
the mission (pymavlink, as MAVProxy's `wp load` + `mode auto` would), GUIDED brings the
vehicle back over home, then `ma-agent fly MISSION --connect` flies it (the library it
picks for this vehicle, `ardupilot-heli`, or `--library`, with its tables; the first use builds them). It
prints one row per mission: both mission times (vehicle seconds, from the first command to
the last waypoint reached in hover), the closest approach to each waypoint, the agent's
captures and its per-leg abs(predicted - flown), and for random missions the paired mean
difference with a bootstrap 95 % interval. Random missions: 3-6 waypoints, legs of 5-60 m,
1 m radii, seeded (`--seed`), written as QGC WPL 110 files. Each mission's flights are kept in
the work directory it names: the agent's `NAME.record/flight.csv`, AUTO's `NAME.auto.csv`."""
import argparse
import csv
import json
import math
import os
import pathlib
import random
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import ardupilot  # noqa: E402
from groundstation import M  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
AGENT = ROOT / "target" / "release" / "ma-agent"
HOME = (-35.363261, 149.165230, 584.0)  # run-sitl's default home


def geo(n, e):
    r = 6378137.0
    return (HOME[0] + math.degrees(n / r), HOME[1] + math.degrees(e / (r * math.cos(math.radians(HOME[0])))))


def write_wpl(path, points, alt=10.0, radius=1.0):
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME[0]:.8f}\t{HOME[1]:.8f}\t{HOME[2]:.6f}\t1"]
    for i, (n, e) in enumerate(points, 1):
        lat, lon = geo(n, e)
        lines.append(f"{i}\t0\t3\t16\t0\t{radius}\t0\t0\t{lat:.8f}\t{lon:.8f}\t{alt:.6f}\t1")
    path.write_text("\n".join(lines) + "\n")


def random_mission(rng):
    pts, (n, e) = [], (0.0, 0.0)
    heading = rng.uniform(0, 2 * math.pi)
    for _ in range(rng.randint(3, 6)):
        heading += rng.uniform(-2.2, 2.2)
        d = rng.uniform(5, 60)
        n, e = n + d * math.cos(heading), e + d * math.sin(heading)
        pts.append((round(n, 2), round(e, 2)))
    return pts


def back_over_home(v, alt=10.0):
    """GUIDED position target over home (local frame: home's own x, y), until settled."""
    assert v.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    home = v.recv("HOME_POSITION", 5.0)
    hx, hy = (home.x, home.y) if home is not None else (0.0, 0.0)
    deadline = time.time() + v.wall_timeout(120)
    while time.time() < deadline:
        v.m.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b0000_1011_1111_1000,
                                                   hx, hy, -alt, 0, 0, 0, 0, 0, 0, 0, 0)
        lp = v.recv("LOCAL_POSITION_NED", 1.0)
        if lp is not None and math.hypot(lp.x - hx, lp.y - hy) < 0.3 and math.hypot(lp.vx, lp.vy) < 0.1:
            v.wait_sim(2.0)
            return
    raise AssertionError("did not get back over home")


def fly_agent(v, mission, args, record):
    cmd = [str(args.agent), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{v.port + 2}", "--json", "--restart",
           "--policy", args.policy, "--record", str(record)]
    if args.no_pass_tables:
        cmd.append("--no-pass-tables")
    if args.library:
        cmd += ["--library", str(args.library)]
    cmd += args.agent_arg
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if not proc.stdout.strip():
        raise AssertionError(f"ma-agent gave no summary:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout), proc.stderr


def write_auto_track(path, track):
    """AUTO's flight as the agent's record has it (vehicle s from AUTO engaged, local NED m,
    m/s), beside the agent's `NAME.record/flight.csv`."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "north_m", "east_m", "vn_m_s", "ve_m_s", "reached_seq"])
        w.writerows(track)


def leg_fit(waypoints):
    """Sum over legs of abs(predicted - flown) over the sum flown; a leg's prediction is the
    table's (`predicted_time_s`, made at the leg's first decision: for a pass-through leg
    its table's open-loop plan to the waypoint's circle, since stop 40; before, its
    time-to-go at the leg's start less its value at the entry flown)."""
    legs = [w for w in waypoints if w["flown_time_s"]]
    err = sum(abs(w["predicted_time_s"] - w["flown_time_s"]) for w in legs)
    return err / max(1e-9, sum(w["flown_time_s"] for w in legs))


def near_final_s(record, legs, near_m=3.0):
    """Vehicle seconds spent within `near_m` of the last waypoint while flying to it (the
    record's rows of the last leg; the flight ends when it is reached in hover): what an
    orbit or a slow capture would show."""
    rows = list(csv.DictReader((record / "flight.csv").open()))
    t = [float(r["t_s"]) for r in rows if int(r["waypoint"]) == legs and float(r["distance_m"]) <= near_m]
    return (t[-1] - t[0]) if t else 0.0


def bootstrap(diffs, rng, n=10000):
    means = sorted(sum(rng.choice(diffs) for _ in diffs) / len(diffs) for _ in range(n))
    return means[int(0.025 * n)], means[int(0.975 * n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--missions", nargs="*", default=["rectangle", "zigzag"])
    ap.add_argument("--random", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1,
                    help="fly each named mission this many times (NAME, NAME-2, ...): the spread of one mission")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--policy", default="robust")
    ap.add_argument("--no-pass-tables", action="store_true")
    ap.add_argument("--library", help="ma-agent fly --library (default: the one it picks for the vehicle)")
    ap.add_argument("--wind", type=float, default=0.0, help="SIM_WIND_SPD, m/s (SIM_WIND_TURB 1 with it)")
    ap.add_argument("--json", type=pathlib.Path)
    ap.add_argument("--agent", type=pathlib.Path, default=AGENT,
                    help="the ma-agent binary (default: target/release/ma-agent; a copy lets the tree rebuild meanwhile)")
    ap.add_argument("--agent-arg", action="append", default=[], metavar="ARG",
                    help="one more argument for `ma-agent fly` (repeat it: --agent-arg=--table --agent-arg=T.mat)")
    args = ap.parse_args()
    os.environ.setdefault("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))
    work = pathlib.Path(tempfile.mkdtemp(prefix="bench-ardupilot-"))
    print(f"flights recorded in {work}", flush=True)
    missions = [(name if k == 0 else f"{name}-{k + 1}", ROOT / "missions" / f"{name}.waypoints")
                for name in args.missions for k in range(args.repeat)]
    rng = random.Random(args.seed)
    for k in range(args.random):
        p = work / f"random-{args.seed}-{k + 1}.waypoints"
        write_wpl(p, random_mission(rng))
        missions.append((p.stem, p))
    rows = []
    print(f"{'mission':<18} {'agent s':>8} {'AUTO s':>8} {'agent-AUTO':>10} {'captures':>8} "
          f"{'agent worst m':>13} {'AUTO worst m':>12} {'|pred-flown|/flown':>18} {'s within 3 m of last':>20} "
          f"{'table wait s':>12}", flush=True)
    for name, path in missions:
        params = {}
        if args.wind:
            params = {"SIM_WIND_SPD": args.wind, "SIM_WIND_DIR": rng.uniform(0, 360), "SIM_WIND_TURB": 1.0}
        v = ardupilot.Sitl(params=params)
        try:
            v.takeoff(10.0)
            track, auto_at = [], []
            auto_s, auto_miss = ardupilot.fly_auto(v, path, track=track, closest_at=auto_at)
            write_auto_track(work / f"{name}.auto.csv", track)
            back_over_home(v)
            v.quiet()
            summary, err = fly_agent(v, path, args, work / f"{name}.record")
        finally:
            v.close()
        (work / f"{name}.agent.err").write_text(err)
        if not summary["reached"]:
            print(f"{name}: {summary['message']} (stderr: {work / (name + '.agent.err')})", flush=True)
        fit = leg_fit(summary["waypoints"])
        worst = max((w["error_m"] or math.inf) for w in summary["waypoints"])
        near = near_final_s(work / f"{name}.record", len(summary["waypoints"]))
        wait = summary.get("timings", {}).get("pass_wait_s") or 0.0
        row = dict(mission=name, agent_s=summary["flight_time_s"], reached=summary["reached"], auto_s=auto_s, near_final_s=near,
                   table_wait_s=wait,
                   captures=summary["captures"], agent_worst_m=worst, auto_worst_m=max(auto_miss), fit=fit,
                   waypoints=summary["waypoints"], auto_closest_m=auto_miss,
                   auto_legs_s=[b - a for a, b in zip([0.0] + auto_at[:-1], auto_at)])
        rows.append(row)
        print(f"{name:<18} {row['agent_s']:>8.2f} {auto_s:>8.2f} {row['agent_s'] - auto_s:>+10.2f} "
              f"{row['captures']:>8} {worst:>13.2f} {max(auto_miss):>12.2f} {fit:>18.2f} {near:>20.2f} {wait:>12.1f}"
              f"{'' if summary['reached'] else '  NOT REACHED'}", flush=True)
    diffs = [r["agent_s"] - r["auto_s"] for r in rows]
    if len(diffs) > 1:
        lo, hi = bootstrap(diffs, random.Random(args.seed))
        print(f"agent - AUTO over {len(diffs)} missions: mean {sum(diffs) / len(diffs):+.2f} s [{lo:+.2f}, {hi:+.2f}] "
              f"(bootstrap 95 %); finished {sum(r['reached'] for r in rows)}/{len(rows)}; "
              f"captures {sum(r['captures'] for r in rows)}; most time within 3 m of a last waypoint "
              f"{max(r['near_final_s'] for r in rows):.2f} s; mean |pred-flown|/flown "
              f"{sum(r['fit'] for r in rows) / len(rows):.2f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
