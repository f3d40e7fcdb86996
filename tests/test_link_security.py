"""Issue 15, item 5: MAVLink 2 signing end to end and the MAV_GCS_SYSID allow-list, as
ArduPilot does them. A pymavlink ground station with and without the key (or with another
system id) against xcell-sim, and ma-agent flying a signed link."""
import hashlib
import json
import subprocess
import time

from conftest import ROOT, binary
from groundstation import M, Sim

PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()  # MAVProxy's `signing setup`


def ack_for(m, command, wall_s=3.0):
    deadline = time.time() + wall_s
    while time.time() < deadline:
        a = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if a is not None and a.command == command:
            return a
    return None


def request_version(m):
    m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)


def test_a_signed_vehicle_answers_only_signed_commands_and_refuses_replays():
    sim = Sim(binary("xcell-sim"), "--passphrase", PASSPHRASE)
    try:
        m = sim.m
        # What the vehicle sends is signed.
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert hb is not None and hb.get_header().incompat_flags & M.MAVLINK_IFLAG_SIGNED, hb
        # Unsigned: dropped, no answer.
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is None
        # A wrong key: dropped too.
        m.setup_signing(hashlib.sha256(b"wrong").digest(), sign_outgoing=True)
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is None
        # The right key: answered.
        m.setup_signing(KEY, sign_outgoing=True)
        msg = m.mav.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                        M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
        m.mav.send(msg)
        signed_bytes = msg.get_msgbuf()
        a = ack_for(m, M.MAV_CMD_REQUEST_MESSAGE)
        assert a is not None and a.result == M.MAV_RESULT_ACCEPTED, a
        # The same signed frame again (a replay): its timestamp is not newer, dropped.
        m.write(signed_bytes)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is None
        # A fresh signed one still works.
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is not None
    finally:
        sim.close()


def test_setup_signing_turns_signing_on_and_an_all_zero_key_off():
    sim = Sim(binary("xcell-sim"))
    try:
        m = sim.m
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is not None  # unsigned vehicle answers
        m.mav.setup_signing_send(1, 1, KEY, int(time.time() * 1e5))
        time.sleep(0.5)
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is None  # now unsigned is dropped
        m.setup_signing(KEY, sign_outgoing=True)
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is not None
        # Signed SETUP_SIGNING with an all-zero key: signing off again.
        m.mav.setup_signing_send(1, 1, bytes(32), 0)
        time.sleep(0.5)
        m.disable_signing()
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is not None
    finally:
        sim.close()


def test_the_agent_flies_a_signed_link_and_hears_nothing_from_an_unsigned_one(tmp_path):
    fly = [str(binary("ma-agent")), "fly", str(ROOT / "missions" / "paper-example.waypoints"), "--json"]
    proc = subprocess.run([*fly, "--passphrase", PASSPHRASE], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reached"] and out["final_error_m"] <= 0.5, out
    # A signing agent and a vehicle without the key: the vehicle's unsigned frames are not
    # heard, so no heartbeat: a clear error, not a flight.
    sim = Sim(binary("xcell-sim"))
    try:
        key = tmp_path / "link.key"
        key.write_bytes(KEY)
        proc = subprocess.run([*fly, "--connect", f"tcp:127.0.0.1:{sim.port}", "--signing-key", str(key),
                               "--ready-timeout", "3"], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1 and "no HEARTBEAT" in proc.stderr, proc.stderr
    finally:
        sim.close()


def test_gcs_sysid_enforced_ignores_other_systems_commands_and_uploads():
    """`--gcs-sysid 200` (MAV_GCS_SYSID with MAV_OPTIONS bit 0): commands and a mission
    upload from system 255 are ignored; system 200 and the vehicle's own id are heard."""
    sim = Sim(binary("xcell-sim"), "--gcs-sysid", "200")
    try:
        other = sim.m  # source system 255
        request_version(other)
        assert ack_for(other, M.MAV_CMD_REQUEST_MESSAGE) is None
        other.mav.mission_count_send(1, 1, 1, M.MAV_MISSION_TYPE_MISSION)
        assert other.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                                timeout=2) is None
        for sysid in (200, 1):
            m = sim.connect(source_system=sysid)
            request_version(m)
            a = ack_for(m, M.MAV_CMD_REQUEST_MESSAGE)
            assert a is not None and a.result == M.MAV_RESULT_ACCEPTED, sysid
            m.close()
        params = sim.connect(source_system=200)
        params.mav.param_request_read_send(1, 1, b"MAV_OPTIONS", -1)
        p = params.recv_match(type="PARAM_VALUE", blocking=True, timeout=3)
        assert p is not None and p.param_id == "MAV_OPTIONS" and p.param_value == 1.0, p
    finally:
        sim.close()


def test_a_key_set_by_setup_signing_survives_a_restart_with_state(tmp_path):
    """`--state DIR` keeps the key as ArduPilot keeps it in storage: after a restart the
    vehicle still drops unsigned frames and answers signed ones; an all-zero key stored
    the same way turns signing off for the next start too."""
    state = tmp_path / "state"
    sim = Sim(binary("xcell-sim"), "--state", str(state))
    try:
        sim.m.mav.setup_signing_send(1, 1, KEY, int((time.time() - 1420070400) * 1e5))
        time.sleep(0.5)
        assert (state / "signing.key").read_text().strip() == KEY.hex()
    finally:
        sim.close()
    sim = Sim(binary("xcell-sim"), "--state", str(state))
    try:
        m = sim.m
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is None  # still signed after the restart
        m.setup_signing(KEY, sign_outgoing=True)
        request_version(m)
        assert ack_for(m, M.MAV_CMD_REQUEST_MESSAGE) is not None
        m.mav.setup_signing_send(1, 1, bytes(32), 0)
        time.sleep(0.5)
    finally:
        sim.close()
    sim = Sim(binary("xcell-sim"), "--state", str(state))
    try:
        request_version(sim.m)
        assert ack_for(sim.m, M.MAV_CMD_REQUEST_MESSAGE) is not None  # off after the restart
    finally:
        sim.close()


def test_a_corrupt_state_key_is_refused_at_start_naming_the_file(tmp_path):
    (tmp_path / "signing.key").write_text("not a key\n")
    proc = subprocess.run([str(binary("xcell-sim")), "--tcp", "127.0.0.1:0", "--state", str(tmp_path),
                           "--duration", "1"], capture_output=True, text=True, timeout=30)
    assert proc.returncode != 0
    assert "signing.key" in proc.stderr and "64 hex digits" in proc.stderr, proc.stderr


def test_an_agent_without_the_key_says_the_vehicle_signs(tmp_path):
    """A vehicle that signs (its key set before we connected, or by SETUP_SIGNING while
    disarmed) drops everything an agent without the key sends: the agent says why instead
    of timing out on a silent vehicle."""
    sim = Sim(binary("xcell-sim"), "--passphrase", PASSPHRASE)
    try:
        fly = [str(binary("ma-agent")), "fly", str(ROOT / "missions" / "paper-example.waypoints"),
               "--connect", f"tcp:127.0.0.1:{sim.port}", "--ready-timeout", "5"]
        proc = subprocess.run(fly, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 1, proc.stderr
        assert "frames from the vehicle are signed and we have no key" in proc.stderr, proc.stderr
    finally:
        sim.close()
