"""Issue 14's measurement (not part of the test suite: about 10 minutes): a vehicle tuned
otherwise than the default (xcell-sim --gains with the slower stop-19 velocity loop) is
characterized over MAVLink with `ma-agent characterize`, then flies the paper example and
the zigzag mission with the default library (characterized in-process on the default
vehicle) and with its own, over the same seeds. Prints flight time and prediction error
per library.

    tests/.venv/bin/python tests/characterize_other_vehicle.py [--runs 3] [--seeds 5]
"""
import argparse
import json
import os
import pathlib
import socket
import statistics
import subprocess
import sys
import tempfile
import time

from groundstation import free_port

ROOT = pathlib.Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release"
SLOW = '{"ref_accel_m_s2":2.0,"ref_jerk_m_s3":6.0,"k_col2yaw":0.0}'


def sim(*args):
    port = free_port()
    p = subprocess.Popen([str(BIN / "xcell-sim"), "--tcp", f"127.0.0.1:{port}", "--gains", SLOW, *args],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return p, f"tcp:127.0.0.1:{port}"
        except OSError:
            time.sleep(0.05)
    p.kill()
    raise RuntimeError("xcell-sim did not start")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="ma-other-vehicle-"))
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    own = out / "slow-vehicle.toml"
    env = {**os.environ, "MA_TABLE_CACHE": os.environ.get("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))}
    if not own.exists():
        p, url = sim("--speedup", "40", "--seed", "7")
        t0 = time.time()
        r = subprocess.run([str(BIN / "ma-agent"), "characterize", "--connect", url, "--out", str(own),
                            "--runs", str(a.runs), "--json"], capture_output=True, text=True, env=env)
        p.kill()
        if r.returncode != 0:
            sys.exit(f"characterize failed:\n{r.stderr}")
        print(f"characterized the paper catalogue over the link, {a.runs} runs, speed-up 40: "
              f"{time.time() - t0:.0f} s wall; {json.loads(r.stdout)['message']}")
    rows = {}
    for mission in ["paper-example", "zigzag"]:
        for lib in ["paper", str(own)]:
            times, errs = [], []
            for seed in range(1, a.seeds + 1):
                p, url = sim("--speedup", "20", "--seed", str(seed), "--airborne", "0,0,10,0,3")
                r = subprocess.run([str(BIN / "ma-agent"), "fly", str(ROOT / "missions" / f"{mission}.waypoints"),
                                    "--connect", url, "--library", lib, "--json"],
                                   capture_output=True, text=True, env=env, timeout=600)
                p.kill()
                s = json.loads(r.stdout)
                times.append(s["flight_time_s"])
                pred = sum(w["predicted_time_s"] for w in s["waypoints"])
                errs.append(abs(pred - s["flight_time_s"]))
                if not s["reached"]:
                    print(f"  {mission} {lib} seed {seed}: NOT REACHED ({s['message']})")
            name = "default (in-process, default vehicle)" if lib == "paper" else "own (over the link)"
            rows[(mission, name)] = (statistics.mean(times), statistics.mean(errs))
            print(f"{mission:14s} {name:40s} flight {statistics.mean(times):6.2f} s  "
                  f"abs(predicted - flown) {statistics.mean(errs):5.2f} s  ({a.seeds} seeds)")


if __name__ == "__main__":
    main()
