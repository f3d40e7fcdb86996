"""ArduPilot's own trad-heli SITL (`../shared/peers/ardupilot-heli/`) as a real vehicle for
the tests, behind the same ground-station interface as `groundstation.Sim`.

The SITL is ArduCopter's flight code (EKF3, attitude and position controllers, GUIDED, AUTO,
the heli rotor speed controller) on its built-in heli physics. Its README gives the ports
(TCP 5760 + 10 * instance), start-up times and the trad-heli arming sequence; this module
follows it:
- every vehicle gets an instance number of its own (several tests may run at once) and a
  fresh working directory with `--wipe` (default parameters);
- SERIAL0 waits for its first client before the vehicle starts, so the constructor
  connects at once;
- arming is refused for the first ~20 s of vehicle time ("Arm: Gyros inconsistent"):
  `arm()` retries as a ground station does.
"""
import contextlib
import os
import pathlib
import shutil
import socket
import subprocess
import tempfile
import time

from groundstation import M, Sim

ROOT = pathlib.Path(__file__).resolve().parent.parent
PEER = ROOT.parent / "shared" / "peers" / "ardupilot-heli"
RUN_SITL = PEER / "run-sitl"

# Speed-up measured to hold on 2 cores with one vehicle (README beside the SITL).
SPEEDUP = float(os.environ.get("MA_SITL_SPEEDUP", "4"))


def available():
    return RUN_SITL.exists()


def _port_free(port):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instance():
    """An instance number whose three TCP ports (5760, 5762, 5763 + 10 I) are all free.
    Each pytest-xdist worker searches its own block of instances (gw0: 1-19, gw1: 20-38,
    ...), so that two workers never pick the same one between the probe and the bind;
    inside a block the search starts from the process id."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    block = int(worker[2:]) % 3 if worker[2:].isdigit() else 0
    first, size = 1 + 19 * block, 19
    start = os.getpid() % size
    for k in range(size):
        i = first + (start + k) % size
        base = 5760 + 10 * i
        if all(_port_free(base + d) for d in (0, 2, 3)):
            return i
    raise RuntimeError(f"no free SITL instance in {first}-{first + size - 1} (their TCP ports are busy)")


class Sitl(Sim):
    """arducopter-heli on its own instance, with a pymavlink link on SERIAL0.

    Keeps `Sim`'s interface (`m`, `recv`, `command`, `set_mode`, `takeoff`, ...), so a
    ground-station test can run on either vehicle."""

    def __init__(self, speedup=SPEEDUP, params=None, source_system=255):
        self.instance = free_instance()
        self.port = 5760 + 10 * self.instance
        self.dir = tempfile.mkdtemp(prefix=f"ardupilot-heli-{self.instance}-")
        self.speedup = speedup
        self.log = open(os.path.join(self.dir, "sitl.out"), "w")
        self.proc = subprocess.Popen(
            [str(RUN_SITL), "--speedup", str(speedup), "--instance", str(self.instance),
             "--dir", self.dir, "--wipe"],
            stdout=self.log, stderr=subprocess.STDOUT)
        self.m = self._connect_when_listening(self.port, source_system)
        if params:
            for name, value in params.items():
                self.set_param(name, value)

    def _connect_when_listening(self, port, source_system, wall_s=30.0):
        deadline = time.time() + wall_s
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the SITL exited ({self.proc.returncode}); see {self.dir}/sitl.out")
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    pass
                break
            except OSError:
                time.sleep(0.2)
        else:
            self.close()
            raise RuntimeError(f"the SITL never listened on tcp:{port}")
        # The probe connection above was SERIAL0's first client; the SITL takes the next.
        return self.connect(source_system=source_system)

    def connect(self, source_system=255, source_component=190, streams_hz=4, port=None, heartbeat_s=30):
        return super().connect(source_system, source_component, streams_hz, port, heartbeat_s)

    def hostile_link(self, source_system=99):
        """Another peer on another radio: SERIAL1 (TCP 5762 + 10 I), another system id,
        no streams asked for. (SERIAL0 is ArduPilot's channel 0, which takes unsigned
        frames even with signing on.)"""
        return self.connect(source_system=source_system, streams_hz=0, port=self.port + 2)

    def close(self):
        try:
            self.m.close()
        except Exception:
            pass
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        if os.environ.get("MA_KEEP_SITL_DIR") is None:
            shutil.rmtree(self.dir, ignore_errors=True)

    def quiet(self):
        """Stop this link's streams while another program flies (the SITL blocks when a
        client does not read what it streams: its TCP buffer fills); HEARTBEAT and
        STATUSTEXT still come, a few bytes a second."""
        self.m.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 0, 0)

    def stream(self, hz=4):
        self.m.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, hz, 1)

    # ---- ArduPilot specifics -----------------------------------------------------------
    def set_param(self, name, value, m=None):
        m = m or self.m
        m.mav.param_set_send(1, 1, name.encode(), float(value), M.MAV_PARAM_TYPE_REAL32)
        got = self.recv("PARAM_VALUE", 5.0, cond=lambda p: p.param_id == name, m=m)
        assert got is not None, f"no PARAM_VALUE for {name}"
        return got.param_value

    def wait_ekf(self, sim_timeout=120.0):
        """Until the EKF gives a local position (about 40 s of vehicle time after boot)."""
        lp = self.recv("LOCAL_POSITION_NED", sim_timeout)
        assert lp is not None, "the SITL's EKF never gave a local position"
        return lp

    def arm(self, sim_timeout=90.0):
        """Arm with the motor interlock low, retrying while the IMUs settle."""
        assert self.interlock(False) == M.MAV_RESULT_ACCEPTED
        deadline = time.time() + self.wall_timeout(sim_timeout)
        while time.time() < deadline:
            if self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED:
                return
            self.wait_sim(2.0)
        raise AssertionError("the SITL refused to arm")

    def takeoff(self, alt_m=10.0):
        """ArduPilot's trad-heli sequence (its README): EKF, GUIDED, interlock low, arm,
        interlock high, run-up, take-off."""
        self.wait_ekf()
        assert self.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
        self.arm()
        assert self.interlock(True) == M.MAV_RESULT_ACCEPTED
        deadline = time.time() + self.wall_timeout(60.0)
        while time.time() < deadline:
            if self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt_m) == M.MAV_RESULT_ACCEPTED:
                break
            self.wait_sim(1.0)
        else:
            raise AssertionError("take-off refused (rotor run-up never completed)")
        g = self.recv("GLOBAL_POSITION_INT", 60.0, cond=lambda g: g.relative_alt > (alt_m - 0.5) * 1000)
        assert g is not None, "did not reach the take-off altitude"
        self.wait_sim(3.0)


# ---- ArduPilot's own AUTO: the baseline a user compares against -------------------------
def wpl_items(path):
    """The items of a QGC WPL 110 file (pymavlink's own loader, as MAVProxy reads it), as
    MISSION_ITEM_INT fields; item 0 is home."""
    from pymavlink import mavwp
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    items = []
    for i in range(loader.count()):
        w = loader.wp(i)
        items.append(dict(frame=w.frame, command=w.command, p1=w.param1, p2=w.param2, p3=w.param3,
                          p4=w.param4, x=int(round(w.x * 1e7)), y=int(round(w.y * 1e7)), z=w.z))
    return items


def ned_from_geo(home_lat, home_lon, lat, lon):
    """Flat-earth NED offset, m (as `automaton::frame::ned_from_geo`)."""
    import math
    r = 6378137.0
    return (math.radians(lat - home_lat) * r,
            math.radians(lon - home_lon) * r * math.cos(math.radians(home_lat)))


@contextlib.contextmanager
def positions_at_20_hz(v):
    """LOCAL_POSITION_NED at 20 Hz on `v`'s link meanwhile (MAV_CMD_SET_MESSAGE_INTERVAL), as
    the agent's own estimate comes; then the stream rates again (interval 0: ArduPilot's
    default rate). AUTO timed from the link's 4 Hz came 0.25 s apart, up to 0.25 s late,
    its closest approaches 1.25 m apart at 5 m/s."""
    local = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    assert v.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, local, 50_000) == M.MAV_RESULT_ACCEPTED
    try:
        yield
    finally:
        v.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, local, 0)


def fly_auto(v, path, sim_timeout=300.0, track=None, closest_at=None):
    """ArduPilot's AUTO flies the mission file `path` from a hover (call `takeoff` first),
    as a user would with MAVProxy (`wp load`, `mode auto`). Returns the mission time in
    vehicle seconds (AUTO engaged to the last waypoint reached with the vehicle in hover,
    0.3 m/s or less, as the agent's own stop is timed) and, per waypoint, its closest approach, m.
    With a list `track`, appends each position sample to it: (t_s from AUTO engaged, north_m,
    east_m, vn_m_s, ve_m_s, the last MISSION_ITEM_REACHED seq or 0). With a list `closest_at`,
    fills it with the time of each waypoint's closest approach while AUTO flies to it (once
    the waypoint before is reached), s from AUTO engaged: AUTO's legs, to set beside the
    agent's."""
    import math
    items = wpl_items(path)
    assert v.upload(items) == M.MAV_MISSION_ACCEPTED, "AUTO mission upload refused"
    home = v.recv("HOME_POSITION", 5.0)
    if home is None:
        v.m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION,
                                  0, 0, 0, 0, 0, 0)
        home = v.recv("HOME_POSITION", 5.0)
    assert home is not None, "no HOME_POSITION"
    wps = [(i, ned_from_geo(home.latitude / 1e7, home.longitude / 1e7, it["x"] / 1e7, it["y"] / 1e7))
           for i, it in enumerate(items) if i > 0 and it["command"] == M.MAV_CMD_NAV_WAYPOINT]
    wps = [(i, (n + home.x, e + home.y)) for i, (n, e) in wps]  # local frame (EKF origin)
    closest = {i: math.inf for i, _ in wps}
    # Per waypoint, its closest approach while AUTO flies to it (after the one before is
    # reached), and when.
    near = {i: (math.inf, None) for i, _ in wps}
    before = {i: (wps[k - 1][0] if k else 0) for k, (i, _) in enumerate(wps)}
    last = wps[-1][0]
    with positions_at_20_hz(v):
        assert v.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
        t0 = v.now_ms()
        reached_last_at = None
        reached_seq = 0
        deadline = time.time() + v.wall_timeout(sim_timeout)
        while time.time() < deadline:
            msg = v.m.recv_match(type=["LOCAL_POSITION_NED", "MISSION_ITEM_REACHED"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "MISSION_ITEM_REACHED":
                reached_seq = msg.seq
                if msg.seq == last:
                    reached_last_at = True
                continue
            t = (msg.time_boot_ms - t0) / 1000.0
            for i, (n, e) in wps:
                dist = math.hypot(msg.x - n, msg.y - e)
                closest[i] = min(closest[i], dist)
                if reached_seq >= before[i] and dist < near[i][0]:
                    near[i] = (dist, t)
            if track is not None:
                track.append((t, msg.x, msg.y, msg.vx, msg.vy, reached_seq))
            if reached_last_at and math.hypot(msg.vx, msg.vy) <= 0.3:
                if closest_at is not None:
                    closest_at.extend(near[i][1] for i, _ in wps)
                return t, [closest[i] for i, _ in wps]
    raise AssertionError(f"AUTO did not finish within {sim_timeout} s of vehicle time")
