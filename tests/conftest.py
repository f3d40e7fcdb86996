"""Shared fixtures: the release binaries that tests/run built."""
import os
import pathlib
import subprocess
import tempfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent

# Flight journals of this test session in a directory of their own, so that a flight a test
# interrupts on purpose is not resumed by another test (nor by the user's next flight).
os.environ.setdefault("MA_JOURNAL_DIR", tempfile.mkdtemp(prefix="ma-journal-"))
RELEASE = ROOT / "target" / "release"


def binary(name: str) -> pathlib.Path:
    path = RELEASE / name
    if not path.exists():
        pytest.fail(f"{path} is missing: run tests/run (it builds the release binaries first)")
    return path


@pytest.fixture(scope="session")
def cost_tables():
    exe = binary("cost-tables")

    def run(*args, check=True):
        proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600,
                              env={**os.environ, "MA_TABLE_CACHE": os.environ.get("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))})
        if check and proc.returncode != 0:
            raise AssertionError(f"cost-tables {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
        return proc

    return run


@pytest.fixture(scope="session", autouse=True)
def default_flight_tables():
    """Build (or find cached) the default flight library's tables once, before any test
    starts a flight: a first-use build takes tens of seconds, during which an agent sends
    nothing, which tests of its timing would misread."""
    exe = binary("cost-tables")
    env = {**os.environ, "MA_TABLE_CACHE": os.environ.get("MA_TABLE_CACHE", str(ROOT / "target" / "cost-tables"))}
    for library, policy in (("xcell-envelope", "robust"), ("xcell-envelope", "nominal"), ("ardupilot-heli", "robust")):
        subprocess.run([str(exe), "plan", "--library", str(ROOT / "cost-tables" / "library" / f"{library}.toml"),
                        "--policy", policy, "--start", "0,0,0,1", "--goal", "5,5"],
                       check=True, capture_output=True, timeout=900, env=env)
