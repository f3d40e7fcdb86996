"""Benchmark, not a test: N flights of the paper example through the lossy proxy, one
proxy seed each; prints how many reached and the flight times.

    tests/.venv/bin/python tests/lossy_bench.py [N] [LOSS] [JITTER_S] [SPEEDUP]
"""
import json
import pathlib
import statistics
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from conftest import ROOT, binary  # noqa: E402
from groundstation import Sim  # noqa: E402
from lossy_proxy import LossyProxy  # noqa: E402

n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
loss = float(sys.argv[2]) if len(sys.argv) > 2 else 0.3
jitter = float(sys.argv[3]) if len(sys.argv) > 3 else 0.1
speedup = float(sys.argv[4]) if len(sys.argv) > 4 else 2.0
times, failed = [], []
for seed in range(1, n + 1):
    sim = Sim(binary("xcell-sim"), "--airborne", "0,0,10,0,3", "--seed", str(seed), speedup=speedup)
    proxy = LossyProxy(sim.port, loss=loss, jitter_s=jitter, dup=0.02, seed=seed)
    try:
        p = subprocess.run([str(binary("ma-agent")), "fly", str(ROOT / "missions" / "paper-example.waypoints"),
                            "--connect", f"tcp:127.0.0.1:{proxy.port}", "--json"],
                           capture_output=True, text=True, timeout=600)
        out = json.loads(p.stdout) if p.stdout.strip() else {"reached": False, "message": p.stderr[-200:]}
        if out["reached"]:
            times.append(out["flight_time_s"])
        else:
            failed.append((seed, out.get("message")))
    finally:
        proxy.close()
        sim.close()
print(f"{len(times)}/{n} reached at {loss:.0%} loss, {jitter * 1000:.0f} ms jitter, speed-up {speedup}; "
      f"flight time mean {statistics.mean(times):.2f} s, max {max(times):.2f} s" if times else "none reached")
for f in failed:
    print("failed:", f)
