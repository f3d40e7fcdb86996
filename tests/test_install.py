"""Issue 13: an installed ma-agent needs no checkout: `cargo install --path agent --root DIR`
(sharing the workspace's release build), then a flight from an empty directory, with the
built-in library and the simulator built into ma-agent (no xcell-sim beside it)."""
import json
import os
import shutil
import subprocess

from conftest import ROOT


def test_installed_agent_flies_from_an_empty_directory(tmp_path):
    root = tmp_path / "inst"
    subprocess.run(["cargo", "install", "--quiet", "--locked", "--offline", "--path", str(ROOT / "agent"),
                    "--root", str(root), "--target-dir", str(ROOT / "target")], check=True, timeout=1800)
    exe = root / "bin" / "ma-agent"
    assert exe.exists() and not (root / "bin" / "xcell-sim").exists()
    work = tmp_path / "empty"
    work.mkdir()
    mission = work / "example.waypoints"
    shutil.copy(ROOT / "missions" / "paper-example.waypoints", mission)
    shutil.copy(ROOT / "missions" / "paper-example.sim.toml", work / "example.sim.toml")
    env = {k: v for k, v in os.environ.items() if k != "CARGO_MANIFEST_DIR"}
    env["MA_TABLE_CACHE"] = os.environ.get("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))
    proc = subprocess.run([str(exe), "fly", "example.waypoints", "--json"], cwd=work, capture_output=True,
                          text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and out["final_error_m"] <= 0.5, out
    assert os.listdir(work) == sorted(os.listdir(work)) and set(os.listdir(work)) == {
        "example.waypoints", "example.sim.toml"}, "nothing written into the working directory"
    # `ma-agent eval` runs the ma-eval beside it; installed alone, it says how to get it.
    env_no_eval = dict(env, PATH="/usr/bin:/bin")
    proc = subprocess.run([str(exe), "eval", "--seeds", "1"], cwd=work, capture_output=True, text=True,
                          timeout=60, env=env_no_eval)
    assert proc.returncode == 1 and "ma-eval" in proc.stderr and "cargo install --path eval" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def _features(args):
    """{package version: its enabled features} as `cargo tree` resolves them for `args`."""
    out = subprocess.run(["cargo", "tree", "--offline", "--locked", "--prefix", "none", "-f", "{p}|{f}", *args],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    rows = (line.split("|", 1) for line in out.splitlines() if "|" in line)
    return {p.split(" (")[0]: f.replace("(*)", "").strip() for p, f in rows}


def test_installing_the_agent_reuses_the_workspace_build():
    """`cargo install --path agent` resolves the agent's dependencies' features alone. Where
    they differ from the workspace's test build (dev-dependencies turn more on), the install
    compiles those crates and every crate above them again (162 s on a fresh clone, serde and
    mavlink among them, against about 65 s for the workspace's own crates alone).
    agent/Cargo.toml names those features; this keeps it so."""
    workspace = _features(["--workspace", "-e", "normal,build,dev"])
    agent = _features(["-p", "agent", "-e", "normal,build"])
    differ = {p: (agent[p], workspace[p]) for p in agent if p in workspace and agent[p] != workspace[p]}
    assert not differ, f"features of the agent alone against the workspace: {differ}"
