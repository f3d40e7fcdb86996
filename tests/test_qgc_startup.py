"""Issue 16: QGroundControl's start-up sequence against the simulator, replayed from QGC's
source (`src/Vehicle/InitialConnectStateMachine.cc`, `APMFirmwarePlugin::initializeStreamRates`):
REQUEST_MESSAGE AUTOPILOT_VERSION (capabilities decide the rest), PROTOCOL_VERSION skipped
for ArduPilot, component information and standard modes asked and refused quickly (QGC
waits for each ACK), stream rates per group with REQUEST_DATA_STREAM, the full parameter
download, then mission, fence and rally downloads, each ending with a MISSION_ACK."""
import time

from conftest import binary
from groundstation import M, Sim

# QGC's ArduPilot stream rates (APMFirmwarePlugin::initializeStreamRates), Hz.
APM_STREAM_RATES = [(M.MAV_DATA_STREAM_RAW_SENSORS, 2), (M.MAV_DATA_STREAM_EXTENDED_STATUS, 2),
                    (M.MAV_DATA_STREAM_RC_CHANNELS, 2), (M.MAV_DATA_STREAM_POSITION, 3),
                    (M.MAV_DATA_STREAM_EXTRA1, 10), (M.MAV_DATA_STREAM_EXTRA2, 10),
                    (M.MAV_DATA_STREAM_EXTRA3, 3)]


def test_qgroundcontrol_start_up_sequence():
    sim = Sim(binary("xcell-sim"), "--seed", "6", speedup=1.0)
    try:
        qgc = sim.connect(source_system=255, source_component=190, streams_hz=0)
        qgc.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

        def request_message(msg_id):
            qgc.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, 0, 0, 0, 0, 0, 0)
            t0 = time.time()
            ack = sim.recv("COMMAND_ACK", 2.0, m=qgc, cond=lambda a: a.command == M.MAV_CMD_REQUEST_MESSAGE)
            assert ack is not None, f"no COMMAND_ACK for REQUEST_MESSAGE {msg_id}"
            assert time.time() - t0 < 1.0, "QGC waits for this ACK before going on"
            return ack.result

        # 1. AUTOPILOT_VERSION: mission/command INT, fence, rally, MAVLink 2; no FTP, so QGC
        # downloads parameters with PARAM_REQUEST_LIST.
        assert request_message(148) == M.MAV_RESULT_ACCEPTED
        v = sim.recv("AUTOPILOT_VERSION", 2.0, m=qgc)
        assert v is not None
        want = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        assert v.capabilities & want == want and not v.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
        # 2-3. Component information and standard modes: refused, quickly.
        for msg_id in (397, 395, 435):  # COMPONENT_METADATA, COMPONENT_INFORMATION, AVAILABLE_MODES
            assert request_message(msg_id) != M.MAV_RESULT_ACCEPTED
        # Stream rates per group, as QGC's ArduPilot plugin sets them.
        for stream, hz in APM_STREAM_RATES:
            qgc.mav.request_data_stream_send(1, 1, stream, hz, 1)
        assert sim.recv("ATTITUDE", 2.0, m=qgc) is not None
        assert sim.recv("GLOBAL_POSITION_INT", 2.0, m=qgc) is not None
        # 4. Every parameter, each index once.
        qgc.mav.param_request_list_send(1, 1)
        seen, count = set(), None
        deadline = time.time() + 20
        while time.time() < deadline and (count is None or len(seen) < count):
            p = qgc.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if p is not None:
                count = p.param_count
                seen.add(p.param_index)
        assert count and seen == set(range(count)), (count, len(seen))
        # 5. Mission (item 0 = home), fence and rally downloads.
        for mission_type in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY):
            qgc.mav.mission_request_list_send(1, 1, mission_type)
            mc = sim.recv("MISSION_COUNT", 3.0, m=qgc, cond=lambda c: c.mission_type == mission_type)
            assert mc is not None, f"no MISSION_COUNT for type {mission_type}"
            for seq in range(mc.count):
                qgc.mav.mission_request_int_send(1, 1, seq, mission_type)
                item = sim.recv("MISSION_ITEM_INT", 3.0, m=qgc, cond=lambda i: i.seq == seq)
                assert item is not None and item.mission_type == mission_type
            qgc.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, mission_type)
            if mission_type == M.MAV_MISSION_TYPE_MISSION:
                assert mc.count >= 1, "ArduPilot's mission holds home at 0"
        # After the sequence the vehicle takes QGC's commands: GUIDED on the ground.
        qgc.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 0, 0, 0, 0, 0)
        ack = sim.recv("COMMAND_ACK", 2.0, m=qgc, cond=lambda a: a.command == M.MAV_CMD_DO_SET_MODE)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        assert sim.recv("HEARTBEAT", 3.0, m=qgc, cond=lambda h: h.custom_mode == 4) is not None
    finally:
        sim.close()
