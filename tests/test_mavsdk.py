"""Acceptance with a real third-party client: MAVSDK-Python (PyPI `mavsdk` >= 4, the native
binding of the MAVSDK C++ core: no mavsdk_server process, nothing downloaded at run time).

MAVSDK listens on its own UDP port (the autopilot gets an extra `--mavlink udpout:`), a
pymavlink GroundStation listens on another and reads the truth estimate (LOCAL_POSITION_NED
and ATTITUDE come from the ground-truth estimator) and the vehicle clock: every wait below
is in vehicle seconds. MAVSDK streams offboard setpoints at 20 Hz wall time; at --speed 4
that is 5 Hz of sim time, well inside the autopilot's 1 s offboard-loss timeout (COM_OF_LOSS_T).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import Any

import mavsdk  # a dev dependency: CI must fail, not skip, when it is missing
import pytest
from airframe_sets import HOVER_AIRFRAMES
from mavsdk.plugins import geofence as gf
from mavsdk.plugins import mission_raw
from mavsdk.plugins.action import Action, ActionError
from mavsdk.plugins.log_files import LogFiles, LogFilesError
from mavsdk.plugins.manual_control import ManualControl, ManualControlError
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.offboard import Offboard, PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FixType, Telemetry

from autopilot.geo import local_to_global
from gcs_tools.client import GroundStation, SetpointStream
from gcs_tools.sil_session import SilSession, free_udp_port
from mavlink_dialect import mavlink as ml

HOME = (47.397742, 8.545594, 0.0)  # the autopilot's default home
SPEED = "4"
OFFBOARD_POINTS = [(1.0, 0.0, -2.5), (1.0, 1.5, -3.0), (0.0, 1.5, -2.5)]
MISSION_POINTS = [(2.0, 0.0, -3.0), (2.0, 2.0, -3.0), (0.0, 2.0, -3.5), (-1.0, 1.0, -3.0), (0.0, 0.0, -3.0)]
FROM_THE_GROUND = [(3.0, 0.0, -3.0), (3.0, 5.0, -3.0)]  # waypoints only: no take-off item


def mission_item(ned: tuple[float, float, float]) -> MissionItem:
    lat, lon, alt = local_to_global(HOME, ned)
    return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt - HOME[2],
                       is_fly_through=False, acceptance_radius_m=0.3, yaw_deg=math.nan)


def near(gs: GroundStation, target: tuple[float, float, float], tol: float = 0.15) -> bool:
    return math.dist(gs.position(), target) < tol


def assert_telemetry_matches_truth(gs: GroundStation, tel: Telemetry) -> None:
    """While holding still: MAVSDK's view agrees with the truth estimate."""
    gs.wait_sim_time(1.0)
    pv = tel.position_velocity_ned()
    p = (pv.position.north_m, pv.position.east_m, pv.position.down_m)
    assert math.dist(p, gs.position()) < 0.05, (p, gs.position())
    pos = tel.position()
    lat, lon, alt = local_to_global(HOME, gs.position())
    assert abs(pos.latitude_deg - lat) < 1e-6 and abs(pos.longitude_deg - lon) < 1e-6
    assert abs(pos.relative_altitude_m + gs.position()[2]) < 0.05
    e = tel.attitude_euler()
    truth = [math.degrees(a) for a in gs.attitude()]
    assert abs(e.roll_deg - truth[0]) < 1.0 and abs(e.pitch_deg - truth[1]) < 1.0
    assert abs((e.yaw_deg - truth[2] + 180) % 360 - 180) < 1.0
    assert tel.in_air() == (gs.landed_state != ml.MAV_LANDED_STATE_ON_GROUND)


@contextlib.contextmanager
def mavsdk_flight(airframe: str, seed: int, *plugin_types: type) -> Iterator[tuple[Any, GroundStation, list[Any]]]:
    """tri-sil with a pymavlink GroundStation (the truth, the clock) and MAVSDK on its own port: the session,
    the station and one plugin of each type on MAVSDK's autopilot; the plugins and MAVSDK destroyed after."""
    port = free_udp_port()
    extra = ["--mavlink", f"udpout:127.0.0.1:{port}"]
    with SilSession(speed=SPEED, seed=seed, airframe=airframe, extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        plugins: list[Any] = []
        try:
            assert sdk.add_any_connection(f"udpin://0.0.0.0:{port}") == mavsdk.ConnectionResult.SUCCESS
            system = sdk.first_autopilot(20.0)
            assert system is not None, "MAVSDK found no autopilot"
            plugins += [kind(system) for kind in plugin_types]
            yield sil, gs, plugins
        finally:
            for plugin in plugins:
                plugin.destroy()
            sdk.destroy()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mavsdk_takeoff_offboard_mission_land(airframe):
    with mavsdk_flight(airframe, 21, Telemetry, Action, Offboard, Mission) as (sil, gs, plugins):
        tel, action, offboard, mission = plugins

        gs.wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok, 20.0,
                      "MAVSDK health: global position and home ok")
        assert tel.health().is_armable
        assert not tel.in_air()
        gps = tel.gps_info()  # from GPS_RAW_INT: none was sent (NO_GPS, 0 satellites)
        assert gps.fix_type == FixType.FIX_3D and gps.num_satellites >= 6, gps

        action.arm()
        action.takeoff()  # NAV_TAKEOFF, altitude from MAVSDK's takeoff-altitude setting
        gs.wait_until(lambda: tel.in_air() and gs.px4_mode == (4, 3) and abs(gs.position()[2] + 2.0) < 0.6, 30.0,
                      "MAVSDK take-off to finish")
        assert_telemetry_matches_truth(gs, tel)

        offboard.set_position_ned(PositionNedYaw(*OFFBOARD_POINTS[0], 0.0))  # a setpoint before start
        offboard.start()
        for point in OFFBOARD_POINTS:
            offboard.set_position_ned(PositionNedYaw(*point, 0.0))
            gs.wait_until(lambda p=point: near(gs, p), 30.0, f"offboard point {point}")
        gs.wait_until(lambda: gs.px4_mode == (6, 0), 3.0, "OFFBOARD in HEARTBEAT")
        assert_telemetry_matches_truth(gs, tel)
        offboard.stop()

        mission.upload_mission(MissionPlan([mission_item(p) for p in MISSION_POINTS]))
        progress: list[tuple[int, int]] = []
        handle = mission.subscribe_mission_progress(lambda mp, _ud=None: progress.append((mp.current, mp.total)))
        mission.start_mission()
        gs.wait_until(mission.is_mission_finished, 120.0, "MAVSDK mission to finish")
        gs.wait_sim_time(0.5)
        mission.unsubscribe_mission_progress(handle)
        assert near(gs, MISSION_POINTS[-1], 0.35)
        seen = [c for c, _ in progress]
        assert all(total == len(MISSION_POINTS) for _, total in progress)
        assert seen == sorted(seen) and set(range(len(MISSION_POINTS) + 1)) <= set(seen), progress
        gs.wait_until(lambda: gs.px4_mode == (4, 3), 3.0, "AUTO.LOITER after the last waypoint")
        assert_telemetry_matches_truth(gs, tel)

        action.land()
        gs.wait_until(lambda: not tel.in_air() and not tel.armed(), 60.0, "landing and disarm")
        assert gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND and not gs.armed
        assert sil.alive()


def horizontal_velocity(gs: GroundStation) -> tuple[float, float]:
    m = gs.latest["LOCAL_POSITION_NED"]
    return m.vx, m.vy


def horizontal_speed(gs: GroundStation) -> float:
    return math.hypot(*horizontal_velocity(gs))


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mavsdk_mission_from_the_ground_speed_goto_heading_and_return_altitude(airframe):
    """MAVSDK's own calls, as its examples use them on PX4: arm and start a mission of waypoints only (PX4
    climbs on the spot to the first one's altitude: it was refused), set_current_speed on a leg (it was
    refused outside GUIDED), goto_location with a heading (DO_REPOSITION's yaw is rad on the wire: it was
    read as degrees), RTL_RETURN_ALT through the param plugin (no such parameter), then RTL."""
    with mavsdk_flight(airframe, 22, Telemetry, Action, Mission, Param) as (sil, gs, plugins):
        tel, action, mission, param = plugins
        gs.wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok
                      and tel.health().is_armable, 20.0, "MAVSDK health")
        param.set_param_float("RTL_RETURN_ALT", 4.5)
        assert param.get_param_float("RTL_RETURN_ALT") == pytest.approx(4.5)

        mission.upload_mission(MissionPlan([mission_item(p) for p in FROM_THE_GROUND]))
        action.arm()
        x0, y0, _ = gs.position()
        mission.start_mission()
        drift: list[float] = []
        gs.wait_until(lambda: gs.position()[2] < FROM_THE_GROUND[0][2] + 0.15, 30.0, "the climb before the mission",
                      lambda: drift.append(math.hypot(gs.position()[0] - x0, gs.position()[1] - y0)))
        assert len(drift) > 20 and max(drift) < 0.15, max(drift)  # straight up, not towards the item
        gs.wait_until(lambda: mission.mission_progress().current == 1, 30.0, "the first waypoint")

        action.set_current_speed(0.5)
        gs.wait_sim_time(2.0)
        speeds: list[float] = []
        gs.wait_sim_time(2.0, lambda: speeds.append(horizontal_speed(gs)))
        mean = sum(speeds) / max(len(speeds), 1)  # (the reference's leg speed; the tracking swings it +-0.1)
        assert len(speeds) > 20 and abs(mean - 0.5) < 0.05 and max(speeds) < 0.65, (mean, max(speeds))
        gs.wait_until(mission.is_mission_finished, 60.0, "MAVSDK mission to finish")
        assert near(gs, FROM_THE_GROUND[-1], 0.35)

        lat, lon, alt = local_to_global(HOME, (0.0, 3.0, -3.0))
        action.goto_location(lat, lon, alt, 90.0)
        gs.wait_until(lambda: near(gs, (0.0, 3.0, -3.0)) and abs(gs.attitude()[2] - math.pi / 2) < 0.03, 40.0,
                      "goto_location to its point and heading")

        action.return_to_launch()
        heights: list[float] = []
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "RTL",
                      lambda: heights.append(-gs.position()[2]))
        assert max(heights) > 4.3  # it climbed to RTL_RETURN_ALT before coming home
        assert math.hypot(*gs.position()[:2]) < 0.4
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES[:1])  # MAVSDK's plugin on the wire; every airframe's stick
def test_mavsdk_manual_control_flies_position_mode(airframe):  # flight is in tests/test_manual_control.py
    """MAVSDK's manual_control example: inputs streamed before anything else, arm, take off,
    start_position_control (it was no mode with sticks: MANUAL_CONTROL was not read at all), a stick forward
    flies forward at its share of MPC_VEL_MANUAL, centred it stops and holds; start_altitude_control is
    refused (ALTCTL is not implemented). Also MAVSDK's disarm on the ground (it was refused)."""
    with mavsdk_flight(airframe, 23, Telemetry, Action, ManualControl, Param) as (sil, gs, plugins):
        tel, action, manual, param = plugins
        inputs = [0.0, 0.0, 0.5, 0.0]  # x, y, z (0..1, 0.5 the centre), r: as MAVSDK's example streams them
        stream = SetpointStream(gs, lambda _t: manual.set_manual_control_input(*inputs), 20.0)
        gs.wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok
                      and tel.health().is_armable, 20.0, "MAVSDK health", stream)
        v_manual = param.get_param_float("MPC_VEL_MANUAL")
        action.arm()
        action.disarm()  # on the ground: MAVSDK's param2 NaN was refused ("cannot convert float NaN to integer")
        gs.wait_until(lambda: not gs.armed, 3.0, "the disarm", stream)
        action.arm()
        action.takeoff()
        gs.wait_until(lambda: tel.in_air() and gs.px4_mode == (4, 3) and abs(gs.position()[2] + 2.0) < 0.3, 30.0,
                      "MAVSDK take-off to finish", stream)
        manual.start_position_control()
        gs.wait_until(lambda: gs.px4_mode == (3, 0), 3.0, "POSCTL in HEARTBEAT", stream)
        inputs[0] = 0.6
        gs.wait_sim_time(3.0, stream)
        vx, vy = horizontal_velocity(gs)
        assert vx == pytest.approx((0.6 - 0.1) / 0.9 * v_manual, abs=0.15) and abs(vy) < 0.1, (vx, vy)
        inputs[0] = 0.0
        gs.wait_sim_time(3.0, stream)
        stop = gs.position()
        gs.wait_sim_time(2.0, stream)
        assert math.dist(gs.position(), stop) < 0.15 and gs.px4_mode == (3, 0)
        with pytest.raises(ManualControlError):
            manual.start_altitude_control()
        action.land()
        gs.wait_until(lambda: not tel.armed(), 60.0, "landing and disarm", stream)
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES[:1])  # MAVSDK's plugin on the wire; every airframe's
def test_mavsdk_geofence_upload_download_breach_and_clear(airframe):  # breaches are in tests/test_geofence.py
    """MAVSDK's geofence plugin (it was refused: "mission type 1 unsupported"): a 6 m square inclusion and a
    circle exclusion uploaded, downloaded back; goto_location 8 m north refused; offboard north through it holds
    at the fence (PX4's default GF_ACTION, hold); clear_geofence takes the geofence out of SYS_STATUS and the
    goto is flown. Then log_files' empty list, action.terminate, and action.reboot, after which arming is refused
    for the vehicle lying on its side, no longer for the termination. Rally points by mission_raw, up and down."""
    with mavsdk_flight(airframe, 24, Telemetry, Action, gf.Geofence, LogFiles, Offboard, mission_raw.MissionRaw) \
            as (sil, gs, plugins):
        tel, action, fence, logs, offboard, raw = plugins
        gs.wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok
                      and tel.health().is_armable, 20.0, "MAVSDK health")

        def point(n: float, e: float) -> gf.Point:
            lat, lon, _ = local_to_global(HOME, (n, e, 0.0))
            return gf.Point(lat, lon)

        square = gf.Polygon([point(-3, -3), point(3, -3), point(3, 3), point(-3, 3)], gf.FenceType.INCLUSION)
        hole = gf.Circle(point(-2.0, -2.0), 0.5, gf.FenceType.EXCLUSION)
        fence.upload_geofence(gf.GeofenceData([square], [hole]))
        back = fence.download_geofence()
        assert len(back.polygons) == 1 and len(back.polygons[0].points) == 4 and len(back.circles) == 1
        assert back.circles[0].radius == pytest.approx(0.5) and back.circles[0].fence_type == gf.FenceType.EXCLUSION
        geofence_bit = ml.MAV_SYS_STATUS_GEOFENCE
        gs.wait_until(lambda: gs.latest["SYS_STATUS"].onboard_control_sensors_present & geofence_bit, 3.0,
                      "the geofence in SYS_STATUS")
        # rally points by mission_raw (they were refused): uploaded and downloaded back (tests/test_rally.py flies them)
        p1, p2 = point(2.0, 2.0), point(-2.5, 2.0)
        rally = [mission_raw.MissionItem(i, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_CMD_NAV_RALLY_POINT, 0, 1,
                                         0, 0, 0, 0, round(p.latitude_deg * 1e7), round(p.longitude_deg * 1e7), 5.0,
                                         ml.MAV_MISSION_TYPE_RALLY) for i, p in enumerate((p1, p2))]
        raw.upload_rally_points(rally)
        assert [(r.command, r.x, r.y) for r in raw.download_rallypoints()] == [(r.command, r.x, r.y) for r in rally]

        action.arm()
        action.takeoff()
        gs.wait_until(lambda: tel.in_air() and gs.px4_mode == (4, 3) and abs(gs.position()[2] + 2.0) < 0.3, 30.0,
                      "MAVSDK take-off to finish")
        lat, lon, alt = local_to_global(HOME, (8.0, 0.0, -2.0))
        with pytest.raises(ActionError):
            action.goto_location(lat, lon, alt, math.nan)  # a target outside: refused, as PX4's navigator
        velocity = VelocityNedYaw(1.0, 0.0, 0.0, 0.0)  # north in offboard, through the fence
        offboard.set_velocity_ned(velocity)
        offboard.start()
        stream = SetpointStream(gs, lambda _t: offboard.set_velocity_ned(velocity), 20.0)
        gs.wait_until(lambda: any("geofence breached" in t for t in gs.statustexts), 20.0, "the breach", stream)
        gs.wait_until(lambda: gs.px4_mode == (4, 3), 3.0, "Hold after the breach", stream)  # OFFBOARD gave way
        gs.wait_sim_time(3.0, stream)
        assert 2.0 < gs.position()[0] < 3.0 - 0.25, gs.position()  # held back inside the 3 m edge (fence.py)

        fence.clear_geofence()
        gs.wait_until(lambda: not gs.latest["SYS_STATUS"].onboard_control_sensors_present & geofence_bit, 3.0,
                      "no geofence in SYS_STATUS")
        action.goto_location(lat, lon, alt, math.nan)  # no fence any more: flown
        gs.wait_until(lambda: near(gs, (8.0, 0.0, -2.0), 0.3), 30.0, "the point beyond the old fence")
        with pytest.raises(LogFilesError, match="NO_LOGFILES"):  # none, said at once (it retried into a TIMEOUT)
            logs.get_entries()

        action.terminate()  # MAV_CMD_DO_FLIGHTTERMINATION (it was UNSUPPORTED): motors off where it is
        gs.wait_until(lambda: not gs.armed and gs.position()[2] > -0.3, 10.0, "the fall after the termination")
        with pytest.raises(ActionError):
            action.arm()  # latched until a reboot, as PX4's
        action.reboot()  # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (it was UNSUPPORTED): the latch goes with it
        gs.wait_until(lambda: any("autopilot rebooted" in s for s in gs.statustexts), 3.0, "the reboot")
        reasons: list[str] = []

        def arm_refused_for_the_tilt() -> bool:  # the estimator starts again first: "aligning", "settling"
            gs.statustexts.clear()
            with pytest.raises(ActionError):
                action.arm()
            gs.wait_until(lambda: any("arming refused" in s for s in gs.statustexts), 2.0, "the refusal's reason")
            reasons.extend(s for s in gs.statustexts if "arming refused" in s)
            if "tilted" in reasons[-1]:
                return True
            gs.wait_sim_time(0.5)
            return False

        # the vehicle fell on its side: refused for that now, never again for the termination
        gs.wait_until(arm_refused_for_the_tilt, 30.0, "arming refused for the tilt")
        assert not any("terminated" in s for s in reasons), reasons
        assert sil.alive()
