"""Issue 28: a peer on the radio link cannot lock the operator out of a flying vehicle.

pymavlink plays the hostile peer (its own link, system id 99) and the operator's ground
station (system 255). Each case runs on the bundled simulator and on ArduPilot's own
trad-heli SITL, armed and hovering in GUIDED, and must come out the same on both. What
each message does while armed is ArduPilot's (source cited in the simulator's handlers,
and measured here on its SITL):
- SETUP_SIGNING: refused, "ERROR: Won't setup signing when armed" (GCS_Signing.cpp);
- MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: FAILED;
- MAV_CMD_PREFLIGHT_CALIBRATION: FAILED, "Disarm to allow calibration";
- PARAM_SET: taken (FRAME_CLASS acts at reboot), echoed with index 65535;
- MAV_CMD_DO_SET_HOME: taken, HOME_POSITION sent;
- MISSION_CLEAR_ALL in GUIDED: taken (ArduPilot refuses it only while AUTO runs the
  mission, `AP_Mission::clear`; the bundled simulator has no AUTO);
- MAV_SYSID: taken and used at once.
"""
import hashlib
import time

import pytest

from groundstation import M
from vehicles import VEHICLES, flying_vehicle

EVIL_KEY = hashlib.sha256(b"not the operator's").digest()


@pytest.fixture(scope="module", params=VEHICLES)
def flying(request):
    v = flying_vehicle(request.param)
    yield v
    v.close()


def signing_timestamp():
    """Now in MAVLink signing units (10 us since 2015-01-01)."""
    return int((time.time() - 1420070400) * 1e5)


def still_armed(v):
    hb = v.recv("HEARTBEAT", 3.0, cond=lambda h: h.get_srcSystem() == 1 and h.type != M.MAV_TYPE_GCS)
    assert hb is not None, "no HEARTBEAT from the vehicle"
    return bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def param_answered(v, name, target=1):
    v.m.mav.param_request_read_send(target, 1, name.encode(), -1)
    return v.recv("PARAM_VALUE", 3.0, cond=lambda p: p.param_id == name)


def command_answered(v, target=1):
    v.m.mav.command_long_send(target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                              M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    return v.recv("COMMAND_ACK", 3.0, cond=lambda a: a.command == M.MAV_CMD_REQUEST_MESSAGE)


def test_setup_signing_from_another_peer_in_flight_is_refused_and_the_operator_keeps_the_link(flying):
    hostile = flying.hostile_link()
    try:
        refusal = "ERROR: Won't setup signing when armed"
        hostile.mav.setup_signing_send(1, 1, EVIL_KEY, signing_timestamp())
        # The refusal goes to the sender's link (GCS_MAVLINK::send_text).
        text = flying.recv("STATUSTEXT", 5.0, cond=lambda t: "signing" in t.text, m=hostile)
        assert text is not None and text.text == refusal, text
        # The all-zero key cannot turn signing off in flight either.
        hostile.mav.setup_signing_send(1, 1, bytes(32), 0)
        text = flying.recv("STATUSTEXT", 5.0, cond=lambda t: "signing" in t.text, m=hostile)
        assert text is not None and text.text == refusal, text
        # The operator's unsigned frames are still answered.
        for _ in range(3):
            p = param_answered(flying, "ARMING_CHECK")
            assert p is not None, "PARAM_REQUEST_READ not answered after the SETUP_SIGNING"
        ack = command_answered(flying)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
        # And so are the hostile peer's: nobody's key was installed.
        hostile.mav.param_request_read_send(1, 1, b"ARMING_CHECK", -1)
        got = hostile.recv_match(type="PARAM_VALUE", blocking=True, timeout=flying.wall_timeout(3.0))
        assert got is not None
        assert still_armed(flying)
    finally:
        hostile.close()


def test_reboot_is_refused_in_flight(flying):
    hostile = flying.hostile_link()
    try:
        hostile.mav.command_long_send(1, 1, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = hostile.recv_match(type="COMMAND_ACK", blocking=True, timeout=flying.wall_timeout(3.0))
        assert ack is not None and ack.command == M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, ack
        assert ack.result == M.MAV_RESULT_FAILED, ack
        assert still_armed(flying)
        assert param_answered(flying, "ARMING_CHECK") is not None
    finally:
        hostile.close()


def test_calibration_is_refused_in_flight(flying):
    for p1, p3 in ((1, 0), (0, 1)):  # gyroscope, barometer
        flying.m.mav.command_long_send(1, 1, M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, p1, 0, p3, 0, 0, 0, 0)
        assert flying.ack(M.MAV_CMD_PREFLIGHT_CALIBRATION) == M.MAV_RESULT_FAILED
        assert flying.statustext("Disarm to allow calibration", 3.0) is not None
    assert still_armed(flying)


def test_parameter_writes_in_flight_are_taken_and_echoed_as_by_name(flying):
    for name, value, restore in (("ARMING_CHECK", 0, 1), ("H_RSC_RUNUP_TIME", 12, 10), ("FRAME_CLASS", 6, 6)):
        flying.m.mav.param_set_send(1, 1, name.encode(), float(value), M.MAV_PARAM_TYPE_REAL32)
        echo = flying.recv("PARAM_VALUE", 3.0, cond=lambda p, n=name: p.param_id == n)
        assert echo is not None and echo.param_value == value, (name, echo)
        assert echo.param_index == 65535, echo
        flying.m.mav.param_set_send(1, 1, name.encode(), float(restore), M.MAV_PARAM_TYPE_REAL32)
        assert flying.recv("PARAM_VALUE", 3.0, cond=lambda p, n=name, r=restore: p.param_id == n
                           and p.param_value == r) is not None
    assert still_armed(flying)


def test_do_set_home_in_flight_is_taken(flying):
    g = flying.recv("GLOBAL_POSITION_INT", 3.0)
    assert g is not None
    lat, lon = g.lat / 1e7 + 0.0002, g.lon / 1e7  # about 22 m north
    alt = g.alt / 1000.0 - g.relative_alt / 1000.0  # home's altitude AMSL
    flying.m.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, lat, lon, alt)
    assert flying.ack(M.MAV_CMD_DO_SET_HOME) == M.MAV_RESULT_ACCEPTED
    hp = flying.recv("HOME_POSITION", 5.0, cond=lambda h: abs(h.latitude / 1e7 - lat) < 1e-5)
    assert hp is not None, "HOME_POSITION not moved"
    assert 15.0 < hp.x < 30.0, hp  # the local frame's origin stays where it was
    assert still_armed(flying)


def test_mission_clear_all_in_guided_flight_is_taken(flying):
    flying.m.mav.mission_clear_all_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    ack = flying.recv("MISSION_ACK", 3.0)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED, ack
    assert still_armed(flying)


def test_the_system_id_changes_at_once_in_flight(flying):
    """Last in the module: the vehicle answers to system 7 until it is set back."""
    flying.m.mav.param_set_send(1, 1, b"MAV_SYSID", 7.0, M.MAV_PARAM_TYPE_REAL32)
    assert flying.recv("PARAM_VALUE", 3.0, cond=lambda p: p.param_id == "MAV_SYSID") is not None
    hb = flying.recv("HEARTBEAT", 3.0, cond=lambda h: h.get_srcSystem() == 7)
    assert hb is not None, "the HEARTBEAT did not come from the new system id"
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    p = param_answered(flying, "MAV_SYSID", target=7)
    assert p is not None and p.param_value == 7.0
    flying.m.mav.param_set_send(7, 1, b"MAV_SYSID", 1.0, M.MAV_PARAM_TYPE_REAL32)
    assert flying.recv("HEARTBEAT", 3.0, cond=lambda h: h.get_srcSystem() == 1) is not None
