"""Benchmark (issue 26): how long after the vehicle reports ready does the first mission
set-point go out, when the mission's tables are not cached?

For each shipped mission and a new seeded 6-waypoint one, `ma-agent fly --connect` flies a
separately started `xcell-sim` (on the ground: the agent arms and takes off) twice, on a
fresh table cache each time:
- `cold`: nothing cached, the hover table included;
- `hover cached`: the library's hover table cached (as after any first flight), its
  pass-through family members not.
It prints the summary's wall-clock `timings` (s from the start of `fly`) and the figure:
first set-point minus vehicle ready. Run after tests/run built the release binaries:

    tests/.venv/bin/python tests/bench_first_setpoint.py [--missions rectangle,zigzag,...]
"""
import argparse
import json
import math
import os
import pathlib
import random
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from conftest import ROOT, RELEASE  # noqa: E402
from groundstation import Sim  # noqa: E402

HOME = (-35.363262, 149.165237)


def six_waypoints(path, seed=26):
    """A new mission no table was built for: 6 waypoints 5-60 m apart, 1 m radii."""
    rng = random.Random(seed)
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME[0]:.8f}\t{HOME[1]:.8f}\t584.0\t1"]
    n = e = 0.0
    for i in range(1, 7):
        leg, bearing = rng.uniform(5, 60), rng.uniform(0, 2 * math.pi)
        n, e = n + leg * math.cos(bearing), e + leg * math.sin(bearing)
        lat = HOME[0] + math.degrees(n / 6378137.0)
        lon = HOME[1] + math.degrees(e / (6378137.0 * math.cos(math.radians(HOME[0]))))
        lines.append(f"{i}\t0\t3\t16\t0\t1.0\t0\t0\t{lat:.8f}\t{lon:.8f}\t10.0\t1")
    path.write_text("\n".join(lines) + "\n")
    return path


def hover_table(shared_cache):
    """The envelope library's robust hover table in the shared cache (built if missing)."""
    env = {**os.environ, "MA_TABLE_CACHE": str(shared_cache)}
    subprocess.run([str(RELEASE / "cost-tables"), "plan", "--library", str(ROOT / "cost-tables/library/xcell-envelope.toml"),
                    "--policy", "robust", "--start", "0,0,0,1", "--goal", "5,5"], check=True, capture_output=True, env=env)
    names = [p for p in shared_cache.iterdir() if p.name.startswith("xcell-envelope-robust-") and "-pass-" not in p.name]
    return max(names, key=lambda p: p.stat().st_mtime)


def fly(mission, cache):
    sim = Sim(RELEASE / "xcell-sim", speedup=10.0)
    try:
        sim.m.close()
        proc = subprocess.run(
            [str(RELEASE / "ma-agent"), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{sim.port}", "--json", "--restart"],
            capture_output=True, text=True, timeout=1800, env={**os.environ, "MA_TABLE_CACHE": str(cache)})
    finally:
        sim.close()
    if not proc.stdout.strip():
        raise RuntimeError(f"{mission.name}: no summary:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--missions", default="paper-example,rectangle,zigzag,survey,new-6")
    a = ap.parse_args()
    shared = pathlib.Path(os.environ.get("MA_TABLE_CACHE", ROOT / "target" / "cost-tables"))
    hover = hover_table(shared)
    work = pathlib.Path(tempfile.mkdtemp(prefix="ma-bench-first-"))
    print("| mission | cache | vehicle ready | hover table | airborne | first set-point | pass tables | first set-point - ready | reached |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in a.missions.split(","):
        mission = six_waypoints(work / "new-6.waypoints") if name == "new-6" else ROOT / "missions" / f"{name}.waypoints"
        for case in ("cold", "hover cached"):
            cache = work / f"{name}-{case.replace(' ', '-')}"
            cache.mkdir()
            if case == "hover cached":
                shutil.copy(hover, cache / hover.name)
            s = fly(mission, cache)
            t = s["timings"]
            f = lambda k: "-" if t.get(k) is None else f"{t[k]:.1f}"
            gap = "-" if None in (t.get("first_setpoint_s"), t.get("vehicle_ready_s")) else f"{t['first_setpoint_s'] - t['vehicle_ready_s']:.1f}"
            print(f"| {name} | {case} | {f('vehicle_ready_s')} | {f('tables_ready_s')} | {f('airborne_s')} | {f('first_setpoint_s')} | {f('pass_tables_ready_s')} | {gap} | {s['reached']} |", flush=True)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
