"""Issue 28: the simulator's parameters are ArduPilot's. Every parameter the simulator
lists (PARAM_REQUEST_LIST) exists on ArduPilot's trad-heli SITL under the same name, with
the same type and default, except where the X-Cell is set up otherwise (below, with why)."""
import time

from ardupilot import Sitl
from conftest import binary
from groundstation import M, Sim
from vehicles import require_sitl

# The X-Cell's own set-up, not ArduPilot's default.
XCELL_SETUP = {
    # The X-Cell's tail is set up for 90 deg/s (guided yaw rates are clamped to it);
    # ArduPilot's default 0 means "no limit".
    "ATC_RATE_Y_MAX": 90.0,
}


def listed(sim):
    sim.m.mav.param_request_list_send(1, 1)
    params, count = {}, None
    deadline = time.time() + 10
    while time.time() < deadline and (count is None or len(params) < count):
        p = sim.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if p is not None:
            params[p.param_id] = (p.param_value, p.param_type)
            count = p.param_count
    assert count is not None and len(params) == count, (count, sorted(params))
    return params


def test_every_simulator_parameter_is_arducopters_with_its_type_and_default():
    require_sitl()
    sim = Sim(binary("xcell-sim"))
    try:
        ours = listed(sim)
    finally:
        sim.close()
    assert "MAV_SYSID" in ours and "SYSID_THISMAV" not in ours  # this firmware's name
    sitl = Sitl()
    try:
        theirs = {}
        for name in ours:
            sitl.m.mav.param_request_read_send(1, 1, name.encode(), -1)
            p = sitl.recv("PARAM_VALUE", 5.0, cond=lambda p, n=name: p.param_id == n)
            theirs[name] = None if p is None else (p.param_value, p.param_type)
        # A name this firmware does not have gets no answer at all, as on the simulator.
        sitl.m.mav.param_request_read_send(1, 1, b"SYSID_THISMAV", -1)
        assert sitl.recv("PARAM_VALUE", 3.0, cond=lambda p: p.param_id == "SYSID_THISMAV") is None
    finally:
        sitl.close()
    missing = [n for n, v in theirs.items() if v is None]
    assert not missing, f"not on ArduPilot: {missing}"
    types = {n: (ours[n][1], theirs[n][1]) for n in ours if ours[n][1] != theirs[n][1]}
    assert not types, f"types (ours, ArduPilot's): {types}"
    defaults = {n: (ours[n][0], theirs[n][0]) for n in ours
                if n not in XCELL_SETUP and ours[n][0] != theirs[n][0]}
    assert not defaults, f"defaults (ours, ArduPilot's): {defaults}"
    for n, v in XCELL_SETUP.items():
        assert ours[n][0] == v, n
