"""MAVProxy (the ground station ArduPilot developers use) against xcell-sim: it connects,
loads a QGC WPL 110 file, uploads it and lists it back, without errors."""
import subprocess
import sys
import time
import pathlib

from conftest import binary
from groundstation import Sim

WAYPOINTS = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.0\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1
2\t0\t3\t16\t0\t0\t0\t0\t-35.3630\t149.1655\t20\t1
3\t0\t3\t16\t0\t0\t0\t0\t-35.3628\t149.1653\t15\t1
4\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""


def test_mavproxy_uploads_and_lists_a_mission(tmp_path):
    wp = tmp_path / "mission.waypoints"
    wp.write_text(WAYPOINTS)
    sim = Sim(binary("xcell-sim"), speedup=5.0)
    sim.m.close()  # MAVProxy is the only client
    mavproxy = pathlib.Path(sys.executable).parent / "mavproxy.py"
    mp = subprocess.Popen([str(mavproxy), "--master", f"tcp:127.0.0.1:{sim.port}", "--state-basedir",
                           str(tmp_path), "--default-modules", "wp,param,mode,cmdlong,misc,link,log,fence,rally,ftp"],
                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          cwd=tmp_path)
    try:
        def say(line, wait):
            mp.stdin.write(line + "\n")
            mp.stdin.flush()
            time.sleep(wait)

        time.sleep(4)
        say(f"wp load {wp}", 4)
        say("wp list", 4)
        say("exit", 0)
        out, _ = mp.communicate(timeout=20)
    finally:
        if mp.poll() is None:
            mp.kill()
        sim.close()
    transcript = tmp_path / "mavproxy-transcript.txt"
    transcript.write_text(out)
    assert "Detected vehicle 1:1" in out, out
    assert "Sent all 5 waypoints" in out, out
    assert "MISSION_ACK: TYPE_MISSION: ACCEPTED" in out, out
    assert "Saved 5 waypoints" in out, out
    listed = [l for l in out.splitlines() if l.startswith(("16 ", "22 ", "21 "))]
    assert len(listed) == 5, out
    assert "-35.3630000000 149.1655000000 20.000000" in out
    for bad in ("Traceback", "Exception", "timed out", "fence breach", "Request for bad", "CANCELLED"):
        assert bad not in out, f"{bad!r} in MAVProxy output:\n{out}"
