"""Issue 15: flights through a link that loses 30 % of the frames each way, with jitter and
duplicates (tests/lossy_proxy.py, seeded): set-up (streams, home, mode, arming, take-off)
and the flight must survive."""
import json
import subprocess

import pytest

from conftest import ROOT, binary
from groundstation import Sim
from lossy_proxy import LossyProxy


@pytest.mark.parametrize("mission,sim_args,speedup", [
    ("paper-example.waypoints", ["--airborne", "0,0,10,0,3", "--seed", "1"], 1.0),
    ("survey.waypoints", ["--seed", "2", "--param", "H_RSC_RUNUP_TIME=3"], 2.0),
])
def test_flies_through_30_percent_loss_and_jitter(mission, sim_args, speedup):
    sim = Sim(binary("xcell-sim"), *sim_args, speedup=speedup)
    proxy = LossyProxy(sim.port, loss=0.3, jitter_s=0.1, dup=0.02, seed=7)
    try:
        proc = subprocess.run([str(binary("ma-agent")), "fly", str(ROOT / "missions" / mission), "--connect",
                               f"tcp:127.0.0.1:{proxy.port}", "--json"], capture_output=True, text=True, timeout=400)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout)
        assert out["reached"] and all(w["reached"] for w in out["waypoints"]), out
        seen, dropped = proxy.stats["to_client"]
        assert seen > 100 and 0.2 < dropped / seen < 0.4, proxy.stats  # the link really was lossy
    finally:
        proxy.close()
        sim.close()
