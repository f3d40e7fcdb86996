"""Issue 14: `ma-agent characterize` flies the primitives on a MAVLink vehicle (here the
bundled xcell-sim over TCP) and measures them from telemetry with the in-process campaign's
rules; interrupted, it resumes from its journal without flying finished runs again."""
import json
import signal
import subprocess
import time
import tomllib

from conftest import ROOT, binary

# Trims hover (1), forward at 1 m/s (3) and at 3 m/s (4) and the 6 maneuvers between them.
ONLY = "1,3,4"
RUNS = 2


def characterize(out, *args):
    return [str(binary("ma-agent")), "characterize", "--out", str(out), "--only", ONLY, "--runs", str(RUNS),
            "--speedup", "5", "--json", *args]


def test_over_the_link_agrees_with_the_in_process_library_and_resumes_after_sigint(tmp_path):
    out = tmp_path / "lib.toml"
    journal = tmp_path / "lib.toml.journal"
    # The chained test's settle and window (the defaults, 8 and 10 s, fly twice as long).
    short = ("--settle", "4", "--window", "5")
    proc = subprocess.Popen(characterize(out, *short), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if journal.exists() and len(journal.read_text().splitlines()) >= 4:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 2, stderr
    first = json.loads(stdout)
    assert not first["complete"] and "interrupted" in first["message"] and "--resume" in first["message"], first
    assert not out.exists()
    done_before = len(journal.read_text().splitlines())
    assert done_before >= 4

    proc = subprocess.run(characterize(out, "--resume", *short), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    second = json.loads(proc.stdout)
    assert second["complete"], second
    assert second["runs_resumed"] == done_before, second
    assert second["runs_resumed"] + second["runs_flown"] == (3 + 6) * RUNS, second
    assert len(journal.read_text().splitlines()) == (3 + 6) * RUNS

    ours = tomllib.loads(out.read_text())
    assert ours["meta"]["generator"] == "ma-agent characterize" and ours["meta"]["runs"] == RUNS
    assert ours["meta"]["link"].startswith("tcp:127.0.0.1:") and ours["meta"]["date"].startswith("20")
    agrees_with_the_in_process_library(ours)
    report = out.with_suffix(".md").read_text()
    assert "characterized over MAVLink" in report and "| 3 | hover to forward" in report


def agrees_with_the_in_process_library(ours):
    """The same vehicle characterized in-process (true state, 100 runs, cost-tables/library/
    xcell.toml): trims within 0.05 m/s; maneuvers within 0.35 s or 20 % of T, and 0.4 m or
    20 % of dx (telemetry at about 40 Hz with the vehicle's estimator lag, 2 runs of one
    simulator seed against 100 runs of spread parameters and winds; over the link at speed-up
    5, where a set-point 10 ms late on the wall clock is 0.05 s of vehicle time; at 20, on a
    loaded 2-core machine, hover-to-forward came out 0.68 s and 0.69 m off)."""
    ref = tomllib.loads((ROOT / "cost-tables" / "library" / "xcell.toml").read_text())
    rt = {t["id"]: t for t in ref["trim"]}
    rm = {m["id"]: m for m in ref["maneuver"]}
    assert sorted(t["id"] for t in ours["trim"]) == [1, 3, 4]
    assert sorted(m["id"] for m in ours["maneuver"]) == sorted(
        m["id"] for m in ref["maneuver"] if m["from"] in (1, 3, 4) and m["to"] in (1, 3, 4))
    for t in ours["trim"]:
        assert abs(t["u"] - rt[t["id"]]["u"]) < 0.05 and abs(t["v"] - rt[t["id"]]["v"]) < 0.05, t
    for m in ours["maneuver"]:
        r = rm[m["id"]]
        assert abs(m["duration"] - r["duration"]) <= max(0.35, 0.2 * r["duration"]), (m, r)
        assert abs(m["dx"] - r["dx"]) <= max(0.4, 0.2 * abs(r["dx"])), (m, r)


def test_chained_runs_agree_with_the_in_process_library_with_few_repositionings(tmp_path):
    """`--chain`: each maneuver steps from the trim the last one settled in; the library
    agrees with the in-process one as the repositioned protocol's does, and the vehicle
    repositions a few times instead of before every run."""
    out = tmp_path / "chained.toml"
    proc = subprocess.run(characterize(out, "--chain", "--settle", "4", "--window", "5"),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["complete"] and summary["runs_flown"] == (3 + 6) * RUNS, summary
    assert summary["repositions"] <= 3, summary
    # Where the flight went: the phases account for the campaign's vehicle time (all but
    # the take-off's last samples), and every maneuver run started one of three ways.
    phases = summary["vehicle_time_by_phase_s"]
    assert abs(sum(phases.values()) - summary["vehicle_time_s"]) < 0.05 * summary["vehicle_time_s"], summary
    assert phases["maneuver"] > 0 and phases["trim_window"] >= 3 * 5 * RUNS, summary
    starts = summary["maneuver_starts"]
    assert sum(starts.values()) == 6 * RUNS + summary["runs_cut_for_room"], summary
    ours = tomllib.loads(out.read_text())
    assert ours["meta"]["protocol"].startswith("chained"), ours["meta"]
    agrees_with_the_in_process_library(ours)


def test_a_box_too_small_is_refused_before_take_off(tmp_path):
    proc = subprocess.run([str(binary("ma-agent")), "characterize", "--out", str(tmp_path / "x.toml"),
                           "--catalog", "envelope", "--box", "40,40,5,30"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "do not fit the safety box" in proc.stderr and "forward at 10 m/s" in proc.stderr, proc.stderr
    assert "started the bundled simulator" not in proc.stderr and "panicked" not in proc.stderr
    assert not (tmp_path / "x.toml").exists()


def test_shaping_outside_the_course_frame_or_out_of_range_is_refused_before_take_off(tmp_path):
    out = tmp_path / "x.toml"
    for args, says in [(["--catalog", "paper", "--shaping", "4.5,4.5"], "course frame"),
                       (["--catalog", "course", "--shaping", "0,4.5"], "accel_m_s2"),
                       (["--catalog", "course", "--shaping", "4.5"], "ACCEL_M_S2,JERK_M_S3")]:
        proc = subprocess.run([str(binary("ma-agent")), "characterize", "--out", str(out), *args],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode != 0 and says in proc.stderr, (args, proc.stderr)
        assert "started the bundled simulator" not in proc.stderr and "panicked" not in proc.stderr
        assert not out.exists()
