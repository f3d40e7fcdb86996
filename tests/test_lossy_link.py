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


def test_take_off_whose_acceptance_is_lost_goes_on(tmp_path):
    """The first NAV_TAKEOFF's ACCEPTED is lost: the retry is refused ("Takeoff: already
    flying", as ArduCopter does), and the agent must see the vehicle climbing and go on."""
    sim = Sim(binary("xcell-sim"), "--seed", "3", "--param", "H_RSC_RUNUP_TIME=3", speedup=4.0)

    def takeoff_ack(direction, m):
        return (direction == "to_client" and m.get_type() == "COMMAND_ACK"
                and m.command == 22 and m.result == 0)  # MAV_CMD_NAV_TAKEOFF, ACCEPTED

    mission = tmp_path / "hop.waypoints"
    mission.write_text("QGC WPL 110\n"
                       "0\t1\t0\t16\t0\t0\t0\t0\t-35.36326200\t149.16523700\t584.0\t1\n"
                       "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5.0\t1\n"
                       "2\t0\t3\t16\t0\t1.0\t0\t0\t-35.36317200\t149.16523700\t5.0\t1\n")
    proxy = LossyProxy(sim.port, loss=0.0, jitter_s=0.0, dup=0.0, drop_first=[takeoff_ack])
    try:
        proc = subprocess.run([str(binary("ma-agent")), "fly", str(mission), "--connect", f"tcp:127.0.0.1:{proxy.port}", "--json"],
                              capture_output=True, text=True, timeout=300)
        assert proxy.dropped_first == ["COMMAND_ACK"], proxy.dropped_first
        assert proc.returncode == 0, proc.stderr
        assert "take-off under way" in proc.stderr, proc.stderr
        assert json.loads(proc.stdout)["reached"]
    finally:
        proxy.close()
        sim.close()
