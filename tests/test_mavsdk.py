"""Acceptance with a real third-party client: MAVSDK-Python (PyPI `mavsdk` >= 4, the native
binding of the MAVSDK C++ core: no mavsdk_server process, nothing downloaded at run time).

MAVSDK listens on its own UDP port (the autopilot gets an extra `--mavlink udpout:`), a
pymavlink GroundStation listens on another and reads the truth estimate (LOCAL_POSITION_NED
and ATTITUDE come from the ground-truth estimator) and the vehicle clock: every wait below
is in vehicle seconds. MAVSDK streams offboard setpoints at 20 Hz wall time; at --speed 4
that is 5 Hz of sim time, well inside the autopilot's 1 s offboard-loss timeout (COM_OF_LOSS_T).
"""

from __future__ import annotations

import math

import mavsdk  # a dev dependency: CI must fail, not skip, when it is missing
import pytest
from airframe_sets import HOVER_AIRFRAMES
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.telemetry import Telemetry

from autopilot.geo import local_to_global
from gcs_tools.client import GroundStation
from gcs_tools.sil_session import SilSession, free_udp_port
from mavlink_dialect import mavlink as ml

HOME = (47.397742, 8.545594, 0.0)  # the autopilot's default home
SPEED = "4"
OFFBOARD_POINTS = [(1.0, 0.0, -2.5), (1.0, 1.5, -3.0), (0.0, 1.5, -2.5)]
MISSION_POINTS = [(2.0, 0.0, -3.0), (2.0, 2.0, -3.0), (0.0, 2.0, -3.5), (-1.0, 1.0, -3.0), (0.0, 0.0, -3.0)]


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


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mavsdk_takeoff_offboard_mission_land(airframe):
    port = free_udp_port()
    extra = ["--mavlink", f"udpout:127.0.0.1:{port}"]
    with SilSession(speed=SPEED, seed=21, airframe=airframe, extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        plugins: list = []
        try:
            assert sdk.add_any_connection(f"udpin://0.0.0.0:{port}") == mavsdk.ConnectionResult.SUCCESS
            system = sdk.first_autopilot(20.0)
            assert system is not None, "MAVSDK found no autopilot"
            tel, action, offboard, mission = Telemetry(system), Action(system), Offboard(system), Mission(system)
            plugins += [tel, action, offboard, mission]

            gs.wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok, 20.0,
                          "MAVSDK health: global position and home ok")
            assert tel.health().is_armable
            assert not tel.in_air()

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
        finally:
            for plugin in plugins:
                plugin.destroy()
            sdk.destroy()
