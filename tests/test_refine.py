"""`ma-agent refine`: a library refined by the flights that flew it (issue 24). Flown on
the bundled simulator with `fly --record`, refined from those records, and flown again
with the refined library."""
import json
import subprocess
import tomllib

from conftest import ROOT, binary


def agent(*args, timeout=600):
    return subprocess.run([str(binary("ma-agent")), *args], capture_output=True, text=True, timeout=timeout)


def test_a_library_refined_from_recorded_flights_flies(tmp_path):
    for mission in ("rectangle", "zigzag", "survey"):
        proc = agent("fly", str(ROOT / "missions" / f"{mission}.waypoints"), "--json", "--speedup", "20",
                     "--record", str(tmp_path / "records" / mission))
        assert proc.returncode == 0, proc.stderr
    out = tmp_path / "flown.toml"
    runs = tmp_path / "runs.csv"
    proc = agent("refine", "--library", "envelope", "--out", str(out), str(tmp_path / "records"), "--json",
                 "--runs-out", str(runs))
    assert proc.returncode == 0, proc.stderr
    what = json.loads(proc.stdout)
    assert what["records"] == 3 and what["runs"] > 20, what
    assert what["refined"] >= 1 and what["refined"] + what["kept"] == len(
        tomllib.loads(out.read_text())["maneuver"]), what
    lib = tomllib.loads(out.read_text())
    assert lib["meta"]["name"].endswith("-flown") and "3 files" in lib["meta"]["refined"], lib["meta"]
    # The bundled simulator flies its maneuvers from off-trim starts too: some spread.
    assert any(m["eps_dx"] != 0.0 or m["eps_dy"] != 0.0 for m in lib["maneuver"])
    assert (tmp_path / "flown.md").read_text().startswith("# xcell-envelope-flown")
    # The runs file is a record too: refined from it alone, the same maneuvers.
    assert len(runs.read_text().splitlines()) == what["runs"] + 1
    again = tmp_path / "again.toml"
    proc = agent("refine", "--library", "envelope", "--out", str(again), str(runs))
    assert proc.returncode == 0, proc.stderr
    assert tomllib.loads(again.read_text())["maneuver"] == lib["maneuver"]
    # The refined library is one `fly` takes: its tables build and it flies to the goal.
    proc = agent("fly", str(ROOT / "missions" / "paper-example.waypoints"), "--json", "--speedup", "20",
                 "--library", str(out))
    assert proc.returncode == 0, proc.stderr
    flight = json.loads(proc.stdout)
    assert flight["reached"] and flight["final_error_m"] <= 0.5, flight


def test_bad_records_are_refused_naming_the_file_and_line(tmp_path):
    bad = tmp_path / "flight.csv"
    bad.write_text("t_s,north_m,east_m,alt_m,heading_deg,u_m_s,v_m_s,r_rad_s,cmd_u_m_s,cmd_v_m_s,"
                   "cmd_alt_m,cmd_r_rad_s,waypoint,distance_m,time_to_go_s,activity\n"
                   "1.0,0.0,zz,10,0,0,0,0,0,0,10,0,1,5,3,\"Done\"\n")
    proc = agent("refine", "--library", "envelope", "--out", str(tmp_path / "x.toml"), str(bad))
    assert proc.returncode == 1 and f"{bad}" in proc.stderr and "line 2" in proc.stderr, proc.stderr
    assert "panicked" not in proc.stderr and not (tmp_path / "x.toml").exists()
    # A record with no maneuver that ran to its end: nothing to refine by, and nothing written.
    idle = tmp_path / "idle" / "flight.csv"
    idle.parent.mkdir()
    idle.write_text(bad.read_text().splitlines()[0] + "\n1.0,0.0,0.0,10,0,0,0,0,0,0,10,0,1,5,3,\"Done\"\n")
    proc = agent("refine", "--library", "envelope", "--out", str(tmp_path / "x.toml"), str(idle.parent))
    assert proc.returncode == 1 and "nothing to refine" in proc.stderr, proc.stderr
    assert not (tmp_path / "x.toml").exists()
    proc = agent("refine", "--library", "envelope", "--out", str(tmp_path / "x.toml"), str(tmp_path / "none"))
    assert proc.returncode == 1 and "no such file" in proc.stderr, proc.stderr
    # The library refined is never overwritten.
    lib = tmp_path / "mine.toml"
    lib.write_text((ROOT / "cost-tables" / "library" / "xcell.toml").read_text())
    proc = agent("refine", "--library", str(lib), "--out", str(lib), str(bad))
    assert proc.returncode == 1 and "is the library refined" in proc.stderr, proc.stderr
    assert lib.read_text() == (ROOT / "cost-tables" / "library" / "xcell.toml").read_text()
