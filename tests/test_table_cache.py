"""The table cache shared by several agents (issue 26): two `ma-agent fly` processes started
at once on a cold cache both fly; one builds each table, the other waits for it, and the
cache ends with one copy of each and no temporary file. `ma-agent cache list|clear`."""
import json
import os
import pathlib
import subprocess

from conftest import ROOT, binary

MISSION = ROOT / "missions" / "paper-example.waypoints"


def fly(cache: pathlib.Path) -> subprocess.Popen:
    # The paper's 3 m/s library and nominal table: the cheapest cold build (a few seconds),
    # long enough for the second process to find the first one building.
    return subprocess.Popen(
        [str(binary("ma-agent")), "fly", str(MISSION), "--library", "paper", "--policy", "nominal",
         "--no-pass-tables", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MA_TABLE_CACHE": str(cache)})


def test_two_agents_on_a_cold_cache_both_fly_and_build_each_table_once(tmp_path):
    cache = tmp_path / "tables"
    procs = [fly(cache), fly(cache)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert json.loads(out)["reached"], err
    errs = [err for _, err in outs]
    builders = [e for e in errs if "building the nominal table" in e]
    waiters = [e for e in errs if "is being built by another process" in e]
    assert len(builders) == 1, errs
    assert len(waiters) == 1, errs
    files = sorted(p.name for p in cache.iterdir())
    tables = [f for f in files if f.endswith(".mat")]
    assert len(tables) == 1, files
    assert not [f for f in files if f.endswith(".tmp")], files
    listed = json.loads(subprocess.run(
        [str(binary("ma-agent")), "cache", "list", "--json"], capture_output=True, text=True,
        check=True, env={**os.environ, "MA_TABLE_CACHE": str(cache)}).stdout)
    assert [pathlib.Path(t["path"]).name for t in listed["tables"]] == tables
    assert listed["tables"][0]["library"] == "xcell"
    assert listed["tables"][0]["kind"] == "nominal"
    assert listed["total_bytes"] == (cache / tables[0]).stat().st_size


def test_cache_clear_removes_the_tables_and_a_corrupt_one_is_listed_as_unreadable(tmp_path):
    cache = tmp_path / "tables"
    cache.mkdir()
    (cache / "broken-robust-0000.mat").write_bytes(b"not a table")
    env = {**os.environ, "MA_TABLE_CACHE": str(cache)}
    listed = subprocess.run([str(binary("ma-agent")), "cache", "list"], capture_output=True,
                            text=True, check=True, env=env).stdout
    assert "unreadable" in listed and "broken-robust-0000.mat" in listed, listed
    cleared = subprocess.run([str(binary("ma-agent")), "cache", "clear"], capture_output=True,
                             text=True, check=True, env=env).stdout
    assert "removed 1 files" in cleared, cleared
    assert list(cache.iterdir()) == []


def test_cache_fill_builds_every_table_fly_uses_so_a_first_flight_builds_none(tmp_path):
    """`ma-agent cache fill` (issue 26): the hover table and the 48 family members of a
    library and policy, with the keys `fly` computes, so a first flight of a mission none
    of whose tables were cached builds nothing; a second fill finds them all."""
    cache = tmp_path / "tables"
    env = {**os.environ, "MA_TABLE_CACHE": str(cache)}
    fill = [str(binary("ma-agent")), "cache", "fill", "--library", "paper", "--policy", "nominal"]
    first = subprocess.run(fill, capture_output=True, text=True, env=env, timeout=900)
    assert first.returncode == 0, first.stderr
    assert "48 pass-through members ready" in first.stdout and "(48 built, 0 from the cache)" in first.stdout, first.stdout
    assert len(list(cache.glob("*.mat"))) == 49
    flown = subprocess.run(
        [str(binary("ma-agent")), "fly", str(ROOT / "missions" / "zigzag.waypoints"), "--library", "paper",
         "--policy", "nominal", "--json"], capture_output=True, text=True, env=env, timeout=600)
    assert flown.returncode == 0, flown.stderr
    assert json.loads(flown.stdout)["reached"], flown.stderr
    assert "building" not in flown.stderr, flown.stderr
    assert len(list(cache.glob("*.mat"))) == 49
    again = subprocess.run(fill, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0 and "(0 built, 48 from the cache)" in again.stdout, again.stdout + again.stderr
    refused = subprocess.run([str(binary("ma-agent")), "cache", "fill", "--policy", "wpnav"], capture_output=True,
                             text=True, env=env)
    assert refused.returncode == 1 and "--policy wpnav has no tables" in refused.stderr, refused.stderr
    for bad in (["--radius", "0"], ["--goal-radius=-1"]):
        refused = subprocess.run([str(binary("ma-agent")), "cache", "fill", "--library", "paper", *bad],
                                 capture_output=True, text=True, env=env)
        assert refused.returncode == 1 and "must be a positive number of metres" in refused.stderr, refused.stderr
        assert "panicked" not in refused.stderr


def test_a_first_flight_on_a_cold_cache_holds_until_each_waypoint_has_its_member(tmp_path):
    """Issues 24 and 26: a mission flown for the first time (nothing cached) on a vehicle the
    agent connects to flies every intermediate waypoint through with its pass-through table,
    as a cached one does: after the take-off the vehicle holds its position (saying so) until
    each waypoint's own family member is built, instead of flying the first legs with the
    hover table's look-ahead."""
    from groundstation import Sim
    sim = Sim(binary("xcell-sim"), speedup=10.0)
    try:
        proc = subprocess.run(
            [str(binary("ma-agent")), "fly", str(ROOT / "missions" / "rectangle.waypoints"),
             "--connect", f"tcp:127.0.0.1:{sim.port}", "--json"],
            capture_output=True, text=True, timeout=900,
            env={**os.environ, "MA_TABLE_CACHE": str(tmp_path / "tables")})
    finally:
        sim.close()
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"], out["message"]
    assert "building pass-through family member" in proc.stderr, proc.stderr
    intermediate = out["waypoints"][:-1]
    assert intermediate and all(w["pass_table"] for w in intermediate), out["waypoints"]
    waited = out["timings"]["pass_wait_s"]
    assert waited is not None and 0.0 <= waited < 20.0, out["timings"]
    if waited > 1.5:
        assert "holding position for the pass-through tables" in proc.stderr, proc.stderr
