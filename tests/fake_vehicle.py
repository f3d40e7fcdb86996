"""A scripted MAVLink vehicle in Python (pymavlink, TCP server on loopback) that records
what a client sends it. It hovers still at 10 m in GUIDED, answers commands with ACCEPTED,
and can be told to change mode, stop streaming state, or go silent."""
import os
import threading
import time

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from groundstation import free_port  # noqa: E402

M = mavutil.mavlink


class FakeVehicle:
    def __init__(self, rate_hz=20.0):
        self.port = free_port()
        self.rate_hz = rate_hz
        self.mode = 4  # GUIDED
        self.stream_state = True
        self.heartbeats = True
        self.setpoints = []  # (wall time, message)
        self.commands = []
        self.named = []  # NAMED_VALUE_FLOAT
        self.nan_z = False  # hostile: LOCAL_POSITION_NED with z = NaN
        self.jump_once_ms = 0  # hostile: one LOCAL_POSITION_NED stamped this far ahead
        # A lossy link's effect: the first N SET_MESSAGE_INTERVAL requests for
        # LOCAL_POSITION_NED are lost; until one arrives, state streams at `default_hz`.
        self.lose_interval_requests = 0
        self.default_hz = None
        self.texts = []  # STATUSTEXT
        # ArduCopter's defaults for the parameters the agent reads (agent::identity).
        self.params = {"FRAME_CLASS": 6.0, "ANGLE_MAX": 3000.0, "ATC_RATE_Y_MAX": 0.0, "WPNAV_ACCEL": 250.0}
        self.t0 = time.time()
        self._stop = False
        self._drop = False
        self.m = mavutil.mavlink_connection(f"tcpin:127.0.0.1:{self.port}", source_system=1, source_component=1,
                                            dialect="ardupilotmega")
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def boot_ms(self):
        return int((time.time() - self.t0) * 1000)

    def _run(self):
        next_state = next_hb = next_ext = 0.0
        while not self._stop:
            now = time.time()
            if self._drop:
                self._drop = False
                if self.m.port is not None:  # close the accepted connection; keep listening
                    self.m.port.close()
                    self.m.port = None
                    self.m.fd = self.m.listen.fileno()
            try:
                if self.heartbeats and now >= next_hb:
                    next_hb = now + 1.0
                    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED
                    self.m.mav.heartbeat_send(M.MAV_TYPE_HELICOPTER, M.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                              self.mode, M.MAV_STATE_ACTIVE)
                if self.stream_state and now >= next_state:
                    next_state = now + 1.0 / (self.default_hz or self.rate_hz)
                    t = self.boot_ms()
                    t_local, self.jump_once_ms = t + self.jump_once_ms, 0
                    z = float("nan") if self.nan_z else -10.0
                    self.m.mav.local_position_ned_send(t_local, 0.0, 0.0, z, 0.0, 0.0, 0.0)
                    self.m.mav.attitude_send(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                if self.heartbeats and now >= next_ext:
                    next_ext = now + 0.5
                    self.m.mav.extended_sys_state_send(0, M.MAV_LANDED_STATE_IN_AIR)
                    self.m.mav.global_position_int_send(self.boot_ms(), int(-35.363262e7), int(149.165237e7),
                                                        594000, 10000, 0, 0, 0, 0)
            except (OSError, AttributeError):
                pass  # no client yet, or it went away
            msg = self.m.recv_match(blocking=True, timeout=0.005)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoints.append((time.time(), msg))
            elif kind == "NAMED_VALUE_FLOAT":
                self.named.append(msg)
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)
            elif kind == "PARAM_REQUEST_READ" and msg.param_id in self.params:
                self.m.mav.param_value_send(msg.param_id.encode(), self.params[msg.param_id],
                                            M.MAV_PARAM_TYPE_REAL32, len(self.params), 65535)
            elif kind == "COMMAND_LONG":
                if msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL and int(msg.param1) == 32:
                    if self.lose_interval_requests > 0:
                        self.lose_interval_requests -= 1
                        continue
                    self.default_hz = None
                self.commands.append(msg)
                self.m.mav.command_ack_send(msg.command, M.MAV_RESULT_ACCEPTED, 0, 0, msg.get_srcSystem(),
                                            msg.get_srcComponent())
                if msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                    # As ArduPilot: AUTOPILOT_VERSION on request (the agent reads the identity).
                    self.m.mav.autopilot_version_send(0, (4 << 24) | (6 << 16) | 255, 0, 0, 0,
                                                      [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)
                if msg.command == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 242:
                    self.m.mav.home_position_send(int(-35.363262e7), int(149.165237e7), 584000, 0, 0, 0,
                                                  [1, 0, 0, 0], 0, 0, 0)

    def drop_client(self):
        """Close the client's TCP connection (the listening socket stays open)."""
        self._drop = True

    def setpoints_between(self, a, b):
        """Setpoints received between wall times t0 + a and t0 + b."""
        return [m for (t, m) in self.setpoints if self.t0 + a <= t < self.t0 + b]

    def close(self):
        self._stop = True
        self.thread.join(timeout=2)
        self.m.close()
