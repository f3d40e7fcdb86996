"""Issue 16: MAVSDK-Python (pinned, its C++ core bundled in the wheel) flies the bundled
simulator as it flies ArduPilot: connection, telemetry rates asked for (nothing streams
before), telemetry (position, battery, health and the pre-arm bit), parameters, mission_raw upload and download, arming and take-off from
the ground (without the heli motor interlock, for which MAVSDK has no call), goto
(DO_REPOSITION), offboard body velocity (GUIDED), land and the automatic disarm."""
import asyncio
import math

from conftest import binary
from groundstation import Sim

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.offboard.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync
from mavsdk.plugins.mission_raw import MissionItem
from mavsdk.plugins.offboard import VelocityBodyYawspeed


async def first(gen, ok, timeout_s):
    """The first value of a MAVSDK subscription satisfying `ok`, within `timeout_s` (wall)."""
    async def find():
        async for x in gen:
            if ok(x):
                return x
    return await asyncio.wait_for(find(), timeout_s)


async def session(port, on_ground):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(f"tcpout://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=10.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, act = TelemetryAsync(system), ActionAsync(system)
        # As on ArduPilot, nothing streams until asked: MAVSDK asks with SET_MESSAGE_INTERVAL.
        for set_rate in (tel.set_rate_position, tel.set_rate_battery, tel.set_rate_velocity_ned,
                         tel.set_rate_in_air, tel.set_rate_gps_info, tel.set_rate_health):
            await set_rate(4.0)
        pos = await first(tel.subscribe_position(), lambda p: not math.isnan(p.latitude_deg), 15)
        battery = await first(tel.subscribe_battery(), lambda b: not math.isnan(b.voltage_v), 15)
        assert 20.0 < battery.voltage_v < 26.0 and battery.remaining_percent > 50, battery
        health = await first(tel.subscribe_health(), lambda h: h.is_armable, 15)
        assert health.is_global_position_ok and health.is_home_position_ok, health
        assert await ParamAsync(system).get_param_float("WPNAV_SPEED") == 1000.0
        mission = MissionRawAsync(system)
        items = [MissionItem(seq=i, frame=6, command=16, current=int(i == 0), autocontinue=1, param1=0.0,
                             param2=1.0, param3=0.0, param4=0.0, x=int(round((pos.latitude_deg + 1e-4 * i) * 1e7)),
                             y=int(round(pos.longitude_deg * 1e7)), z=10.0, mission_type=0) for i in range(3)]
        await mission.upload_mission(items)
        got = await mission.download_mission()
        # As ArduPilot: item 0 is home (the uploaded one is replaced), the rest as sent.
        assert len(got) == 3 and got[0].command == 16 and abs(got[0].x - items[0].x) <= 2, got[0]
        assert [(g.seq, g.command, g.x, g.y, g.z) for g in got[1:]] == [(i.seq, i.command, i.x, i.y, i.z)
                                                                       for i in items[1:]]
        if on_ground:
            await act.arm()
            assert await first(tel.subscribe_armed(), lambda a: a, 10)
            # Without the motor interlock (`--no-interlock`) the rotor runs up on arming;
            # MAVSDK's takeoff switches to GUIDED and sends NAV_TAKEOFF, retried here until
            # the run-up is complete (ArduPilot refuses take-off before).
            await act.set_takeoff_altitude(5.0)
            for _ in range(20):
                try:
                    await act.takeoff()
                    break
                except Exception:  # noqa: BLE001 - "rotor run-up not complete": try again
                    await asyncio.sleep(0.5)
            else:
                raise AssertionError("MAVSDK take-off refused for 10 s")
            up = await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 4.0, 30)
            assert up.relative_altitude_m < 7.0, up
            await act.land()
            await first(tel.subscribe_in_air(), lambda air: not air, 60)
            assert not await first(tel.subscribe_armed(), lambda a: not a, 30)
            return
        # goto: DO_REPOSITION, 11 m north.
        await act.goto_location(pos.latitude_deg + 1e-4, pos.longitude_deg, pos.absolute_altitude_m, 0.0)
        north = lambda p: (p.latitude_deg - pos.latitude_deg) * 111_320.0  # noqa: E731
        moved = await first(tel.subscribe_position(), lambda p: north(p) > 9.0, 30)
        assert abs(moved.relative_altitude_m - pos.relative_altitude_m) < 2.0, moved
        # Offboard: body velocity 2 m/s forward (ArduPilot: GUIDED, SET_POSITION_TARGET_LOCAL_NED).
        off = OffboardAsync(system)
        await off.set_velocity_body(VelocityBodyYawspeed(2.0, 0.0, 0.0, 0.0))
        await off.start()

        async def stream():
            while True:
                await off.set_velocity_body(VelocityBodyYawspeed(2.0, 0.0, 0.0, 0.0))
                await asyncio.sleep(0.1)
        feeder = asyncio.ensure_future(stream())
        try:
            vel = await first(tel.subscribe_velocity_ned(), lambda v: v.north_m_s > 1.5, 20)
            assert abs(vel.east_m_s) < 0.5, vel
        finally:
            feeder.cancel()
        await off.stop()
        await act.land()
        await first(tel.subscribe_in_air(), lambda air: not air, 60)
        await first(tel.subscribe_armed(), lambda a: not a, 30)


def test_mavsdk_flies_the_simulator_in_the_air():
    sim = Sim(binary("xcell-sim"), "--airborne", "0,0,10,0,0", "--seed", "3", speedup=4.0)
    try:
        asyncio.run(session(sim.port, on_ground=False))
    finally:
        sim.close()


def test_mavsdk_takes_off_from_the_ground_and_lands():
    sim = Sim(binary("xcell-sim"), "--seed", "3", "--no-interlock", "--param", "H_RSC_RUNUP_TIME=2", speedup=4.0)
    try:
        asyncio.run(session(sim.port, on_ground=True))
    finally:
        sim.close()
