"""The vehicles a ground-station test runs on: the bundled simulator and ArduPilot's own
trad-heli SITL. A test parametrized over `VEHICLES` must see the same outcome on both."""
import os

import pytest

import ardupilot
from conftest import binary
from groundstation import Sim

# The SITL is part of the suite (CI has it beside the clone). MA_NO_SITL=1 skips its cases
# explicitly, for a machine without ../shared/peers/ardupilot-heli.
VEHICLES = ["xcell-sim", "ardupilot"]


def require_sitl():
    if os.environ.get("MA_NO_SITL") == "1":
        pytest.skip("MA_NO_SITL=1: the ArduPilot SITL cases are skipped")
    if not ardupilot.available():
        pytest.fail(f"{ardupilot.RUN_SITL} is missing (set MA_NO_SITL=1 to skip the ArduPilot cases)")


def flying_vehicle(kind, alt_m=10.0):
    """A vehicle armed and hovering in GUIDED, `alt_m` up."""
    if kind == "xcell-sim":
        return Sim(binary("xcell-sim"), "--airborne", f"0,0,{alt_m},0,0")
    require_sitl()
    v = ardupilot.Sitl()
    try:
        v.takeoff(alt_m)
    except BaseException:
        v.close()
        raise
    return v
