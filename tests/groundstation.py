"""A small pymavlink ground station around a real xcell-sim process, for the tests.

Everything goes over real sockets to the release binary. Simulated time runs faster than
the wall clock (`--speedup`), so waits are expressed in simulated seconds and measured on
the vehicle's own time_boot_ms."""
import math
import os
import socket
import subprocess
import time

os.environ["MAVLINK20"] = "1"  # before pymavlink loads its dialect

from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink


def free_port(kind=socket.SOCK_STREAM):
    """A loopback port free for a TCP (or, with SOCK_DGRAM, UDP) socket at this moment."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

# SET_POSITION_TARGET_LOCAL_NED: velocity + yaw rate (ignore position, accel, yaw).
MASK_VEL_YAWRATE = 0b0000_0101_1100_0111  # 1479
FRAME_BODY_OFFSET_NED = 9


class Sim:
    """xcell-sim on an ephemeral TCP port, plus a pymavlink connection to it."""

    def __init__(self, exe, *args, speedup=10.0, source_component=190):
        cmd = [str(exe), "--tcp", "127.0.0.1:0", "--speedup", str(speedup), *args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().strip()
        if not line.startswith("xcell-sim: listening on tcp:"):
            err = self.proc.stderr.read() if self.proc.poll() is not None else ""
            self.close()
            raise RuntimeError(f"xcell-sim did not start: {line!r} {err}")
        self.port = int(line.rsplit(":", 1)[1])
        self.speedup = speedup
        self.m = self.connect(source_component=source_component)

    def connect(self, source_system=255, source_component=190, streams_hz=4, port=None, heartbeat_s=10):
        """A pymavlink link (to `port`, default the vehicle's first); like MAVProxy, it asks
        for every stream at `streams_hz` (the vehicle, as ArduPilot, sends only HEARTBEAT to
        a link until it asks; 0: ask for nothing)."""
        m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port or self.port}", source_system=source_system,
                                       source_component=source_component, dialect="ardupilotmega",
                                       autoreconnect=False)
        hb = m.wait_heartbeat(timeout=heartbeat_s)
        assert hb is not None, f"no HEARTBEAT from the vehicle on tcp:{port or self.port}"
        if streams_hz:
            m.mav.request_data_stream_send(hb.get_srcSystem(), 1, M.MAV_DATA_STREAM_ALL, streams_hz, 1)
        return m

    def hostile_link(self, source_system=99):
        """Another peer on the vehicle's radio: its own TCP client, another system id,
        no streams asked for."""
        return self.connect(source_system=source_system, streams_hz=0)

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    # ---- receiving -------------------------------------------------------------------
    def wall_timeout(self, sim_seconds):
        return sim_seconds / self.speedup + 3.0

    def recv(self, types, timeout_sim=5.0, cond=None, m=None):
        """First message of `types` (str or list) satisfying `cond`, within `timeout_sim`
        simulated seconds (with a margin for the wall clock)."""
        m = m or self.m
        deadline = time.time() + self.wall_timeout(timeout_sim)
        while time.time() < deadline:
            msg = m.recv_match(type=types, blocking=True, timeout=0.2)
            if msg is None:
                continue
            if cond is None or cond(msg):
                return msg
        return None

    def now_ms(self):
        """The vehicle's current time_boot_ms (from a fresh SYSTEM_TIME / ATTITUDE)."""
        msg = self.recv(["ATTITUDE", "GLOBAL_POSITION_INT", "SYSTEM_TIME", "LOCAL_POSITION_NED"], 2.0)
        assert msg is not None
        return msg.time_boot_ms

    def wait_sim(self, seconds, keep_alive=None, period_sim=0.5):
        """Let `seconds` of simulated time pass, calling keep_alive() every period."""
        start = self.now_ms()
        next_call = start
        while True:
            msg = self.recv(["ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"], 2.0)
            assert msg is not None, "telemetry stopped"
            if keep_alive and msg.time_boot_ms >= next_call:
                keep_alive()
                next_call = msg.time_boot_ms + period_sim * 1000
            if msg.time_boot_ms - start >= seconds * 1000:
                return msg.time_boot_ms

    def ack(self, command, timeout_sim=5.0):
        msg = self.recv("COMMAND_ACK", timeout_sim, cond=lambda a: a.command == command)
        assert msg is not None, f"no COMMAND_ACK for {command}"
        return msg.result

    def statustext(self, contains, timeout_sim=5.0):
        return self.recv("STATUSTEXT", timeout_sim, cond=lambda s: contains in s.text)

    # ---- commanding ------------------------------------------------------------------
    def command(self, cmd, *params):
        p = list(params) + [0] * (7 - len(params))
        self.m.mav.command_long_send(1, 1, cmd, 0, *p)
        return self.ack(cmd)

    def set_mode(self, name):
        number = self.m.mode_mapping()[name]
        result = self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        if result == M.MAV_RESULT_ACCEPTED:
            hb = self.recv("HEARTBEAT", 3.0, cond=lambda h: h.custom_mode == number)
            assert hb is not None, f"HEARTBEAT never showed mode {name}"
        return result

    def interlock(self, on):
        """Motor interlock through DO_AUX_FUNCTION (aux function 32), which does not time
        out like an RC override."""
        return self.command(M.MAV_CMD_DO_AUX_FUNCTION, 32, 2 if on else 0)

    def takeoff(self, alt_m=10.0):
        """The trad-heli sequence: GUIDED, interlock low, arm, interlock high, wait for the
        rotor run-up, take off, wait until at altitude."""
        assert self.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
        assert self.interlock(False) == M.MAV_RESULT_ACCEPTED
        assert self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert self.interlock(True) == M.MAV_RESULT_ACCEPTED
        assert self.statustext("run-up complete", 30.0) is not None
        assert self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt_m) == M.MAV_RESULT_ACCEPTED
        g = self.recv("GLOBAL_POSITION_INT", 30.0, cond=lambda g: g.relative_alt > (alt_m - 0.3) * 1000)
        assert g is not None, "did not reach the take-off altitude"
        # Settle into the hover.
        self.wait_sim(5.0)

    def velocity_body(self, vx=0.0, vy=0.0, vz=0.0, yaw_rate=0.0, frame=FRAME_BODY_OFFSET_NED,
                      mask=MASK_VEL_YAWRATE):
        self.m.mav.set_position_target_local_ned_send(0, 1, 1, frame, mask, 0, 0, 0, vx, vy, vz,
                                                      0, 0, 0, 0, yaw_rate)

    # ---- missions --------------------------------------------------------------------
    def upload(self, items, mission_type=0, m=None, answer=None):
        """Upload `items` (MISSION_ITEM_INT tuples as dicts) answering the vehicle's
        requests; returns the final MISSION_ACK type."""
        m = m or self.m
        m.mav.mission_count_send(1, 1, len(items), mission_type)
        while True:
            msg = self.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 12.0, m=m)
            assert msg is not None, "upload stalled"
            if msg.get_type() == "MISSION_ACK":
                return msg.type
            it = items[msg.seq]
            if answer:
                answer(m, msg, it)
            else:
                send_item(m, msg.seq, it, mission_type)

    def download(self, mission_type=0):
        self.m.mav.mission_request_list_send(1, 1, mission_type)
        count = self.recv("MISSION_COUNT", 5.0)
        assert count is not None
        items = []
        for seq in range(count.count):
            self.m.mav.mission_request_int_send(1, 1, seq, mission_type)
            it = self.recv("MISSION_ITEM_INT", 5.0, cond=lambda i, s=seq: i.seq == s)
            assert it is not None, f"item {seq} never came"
            items.append(it)
        self.m.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, mission_type)
        return items


def send_item(m, seq, it, mission_type=0):
    m.mav.mission_item_int_send(1, 1, seq, it["frame"], it["command"], 0, 1, it.get("p1", 0),
                                it.get("p2", 0), it.get("p3", 0), it.get("p4", 0), it["x"], it["y"],
                                it["z"], mission_type)


def heading_frame_velocity(lpos, yaw):
    """(forward, right) components of LOCAL_POSITION_NED's velocity for heading `yaw`."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * lpos.vx + s * lpos.vy, -s * lpos.vx + c * lpos.vy
