"""ArduPilot's GUIDED habits through real processes, flown as a DroneKit script flies (pymavlink).

DroneKit's arm_and_takeoff then simple_goto: SET_MODE GUIDED (custom mode 4), arm, NAV_TAKEOFF,
wait for the altitude, then a SET_POSITION_TARGET_GLOBAL_INT and a guided waypoint (MISSION_ITEM,
current = 2). The vehicle stays in GUIDED throughout; CONDITION_YAW turns it; DO_CHANGE_SPEED sets
the goto speed; RTL and BRAKE by ArduPilot's numbers; refusals with their reasons.
"""

from __future__ import annotations

import math

import pytest
from airframe_sets import HOVER_AIRFRAMES
from pymavlink import mavutil

from autopilot.geo import local_to_global
from gcs_tools.client import GroundStation
from gcs_tools.params_client import param_set
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

# arrived and held, on the EKF's estimate: paper 001's loop follows the estimate's GPS-driven wander
# to about 6 cm (paper 000's to 1-3 cm; a 5 cm bound on the truth is tests/test_sil_flight.py's)
HELD_M = 0.1

HOME = (47.397742, 8.545594, 0.0)
POS_ONLY = 0b0000_1111_1111_1000  # type_mask: position only (3576)


def set_mode_arducopter(gs: GroundStation, number: int) -> None:
    """DroneKit's vehicle.mode = VehicleMode(...): a SET_MODE message with ArduCopter's number."""
    gs.conn.mav.set_mode_send(1, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)


def mode_name(gs: GroundStation) -> str:
    """The mode's name as DroneKit (vehicle.mode.name) and MAVProxy read it from the HEARTBEAT: for a
    client that speaks ArduPilot's numbers the vehicle sends ArduCopter's."""
    hb = gs.latest.get("HEARTBEAT")
    return "" if hb is None else mavutil.mode_string_v10(hb)


def goto_global_int(gs: GroundStation, ned: tuple[float, float, float], frame: int = 6) -> None:
    lat, lon, alt = local_to_global(HOME, ned)
    gs.conn.mav.set_position_target_global_int_send(gs.time_boot_ms, 1, 1, frame, POS_ONLY, round(lat * 1e7),
                                                    round(lon * 1e7), alt - HOME[2], 0, 0, 0, 0, 0, 0, 0, 0)


def guided_waypoint(gs: GroundStation, ned: tuple[float, float, float]) -> int:
    """DroneKit's simple_goto: MISSION_ITEM, current = 2, GLOBAL_RELATIVE_ALT; returns the MISSION_ACK type."""
    lat, lon, alt = local_to_global(HOME, ned)
    acks: list[int] = []

    def on(m) -> None:
        if m.get_type() == "MISSION_ACK" and m.get_srcSystem() == 1:
            acks.append(int(m.type))

    gs.listeners.append(on)
    try:
        gs.conn.mav.mission_item_send(1, 1, 0, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_CMD_NAV_WAYPOINT, 2, 0,
                                      0, 0, 0, 0, lat, lon, alt - HOME[2])
        gs.wait_until(lambda: bool(acks), 3.0, "MISSION_ACK")
    finally:
        gs.listeners.remove(on)
    return acks[0]


def reach(gs: GroundStation, ned: tuple[float, float, float], timeout_s: float = 30.0) -> None:
    gs.wait_until(lambda: math.dist(gs.position(), ned) < HELD_M, timeout_s, f"the position {ned}")


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_dronekit_sequence_global_targets_guided_waypoint_yaw_speed_rtl(airframe):
    with SilSession(speed="max", seed=51, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        # outside GUIDED a guided waypoint is refused, with the reason
        gs.statustexts.clear()
        assert guided_waypoint(gs, (1.0, 0.0, -3.0)) == ml.MAV_MISSION_ERROR
        assert any("not in GUIDED" in s for s in gs.statustexts)

        # arm_and_takeoff: GUIDED, arm, take off; wait for 95 % of the altitude, as DroneKit's loop does
        set_mode_arducopter(gs, 4)
        gs.wait_until(lambda: mode_name(gs) == "GUIDED", 3.0, "GUIDED")  # DroneKit waits for exactly this
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: -gs.position()[2] >= 0.95 * 3.0, 20.0, "the take-off altitude")
        assert mode_name(gs) == "GUIDED"  # still GUIDED: no AUTO.TAKEOFF / AUTO.LOITER in between

        # a global target during the climb's last metres is flown at once, no stream, no mode change
        target = (2.0, 1.0, -3.5)
        goto_global_int(gs, target)
        reach(gs, target)
        gs.wait_sim_time(2.0)  # held without a stream
        assert math.dist(gs.position(), target) < HELD_M and mode_name(gs) == "GUIDED"

        # simple_goto: the guided waypoint
        target = (-1.0, 2.0, -3.0)
        assert guided_waypoint(gs, target) == ml.MAV_MISSION_ACCEPTED
        reach(gs, target)

        # DO_CHANGE_SPEED then a goto: the leg is flown at the new speed
        assert gs.command(ml.MAV_CMD_DO_CHANGE_SPEED, 1, 0.5, -1, 0) == ml.MAV_RESULT_ACCEPTED
        speeds: list[float] = []
        target = (1.5, 2.0, -3.0)
        goto_global_int(gs, target)

        def sample() -> None:
            v = gs.latest["LOCAL_POSITION_NED"]
            if -0.25 < v.x < 0.75:  # the middle of the leg from x = -1 to 1.5: cruising
                speeds.append(math.hypot(v.vx, v.vy))

        gs.wait_until(lambda: math.dist(gs.position(), target) < HELD_M, 30.0, "the slow leg", sample)
        cruise = sum(speeds) / len(speeds)
        # the estimate's velocity carries the GPS corrections (the EKF's output lag): a peak a few
        # cm/s over the set speed is the estimate's, not the leg's
        assert 0.45 < cruise < 0.55 and max(speeds) < 0.65, (cruise, max(speeds))

        # CONDITION_YAW: 90 deg absolute, clockwise
        assert gs.command(ml.MAV_CMD_CONDITION_YAW, 90.0, 30.0, 1, 0) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: abs(gs.attitude()[2] - math.pi / 2) < 0.02, 20.0, "yaw 90 deg")
        assert math.dist(gs.position(), target) < HELD_M  # turned in place

        # refusals: terrain frame, NaN latitude (both counted, with a reason)
        gs.statustexts.clear()
        rejected = gs.latest["SYS_STATUS"].errors_count1
        goto_global_int(gs, (0.0, 0.0, -3.0), frame=ml.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
        gs.wait_sim_time(1.2)
        gs.conn.mav.set_position_target_global_int_send(gs.time_boot_ms, 1, 1, 6, POS_ONLY, 2**31 - 1, 0, math.nan,
                                                        0, 0, 0, 0, 0, 0, 0, 0)
        gs.wait_sim_time(1.2)
        assert gs.latest["SYS_STATUS"].errors_count1 >= rejected + 2
        assert any("terrain" in s for s in gs.statustexts)
        assert math.dist(gs.position(), target) < HELD_M

        # BRAKE (17) holds; RTL (6, from a client speaking ArduPilot) goes home and lands
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 17, 0) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: mode_name(gs) == "LOITER", 3.0, "BRAKE (a hold, shown as LOITER)")
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 6, 0) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: mode_name(gs) == "RTL", 3.0, "RTL")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 60.0, "RTL's landing")
        assert math.hypot(*gs.position()[:2]) < 0.4
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_circle_mode_flies_round_a_centre_ahead_of_the_nose(airframe):
    """MAVProxy's `mode CIRCLE` on the airframes that hover (it was refused: circle motion is the skew
    vehicle's): as ArduCopter, round a centre CIRCLE_RADIUS (cm) ahead of the nose, nose on the centre, at
    the altitude it had, CIRCLE_RATE deg/s clockwise, until another mode; LOITER stops it where it is."""
    with SilSession(speed="max", seed=52, airframe=airframe, estimator="ground_truth") as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        assert param_set(gs, "CIRCLE_RADIUS", 200.0) == 200.0
        set_mode_arducopter(gs, 4)
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: -gs.position()[2] >= 0.95 * 3.0, 20.0, "the take-off altitude")
        gs.wait_sim_time(2.0)
        x0, y0, z0 = gs.position()
        yaw0 = gs.attitude()[2]
        centre = (x0 + 2.0 * math.cos(yaw0), y0 + 2.0 * math.sin(yaw0))
        set_mode_arducopter(gs, 7)
        gs.wait_until(lambda: mode_name(gs) == "CIRCLE", 3.0, "CIRCLE")
        radii: list[float] = []
        facing: list[float] = []
        turned = [0.0, math.atan2(y0 - centre[1], x0 - centre[0])]

        def watch() -> None:
            x, y, z = gs.position()
            radii.append(math.hypot(x - centre[0], y - centre[1]))
            bearing = math.atan2(y - centre[1], x - centre[0])
            turned[0] += (bearing - turned[1] + math.pi) % (2 * math.pi) - math.pi
            turned[1] = bearing
            to_centre = bearing + math.pi
            facing.append(abs((gs.attitude()[2] - to_centre + math.pi) % (2 * math.pi) - math.pi))
            assert abs(z - z0) < 0.15

        gs.wait_sim_time(15.0, watch)
        assert len(radii) > 300 and max(abs(r - 2.0) for r in radii) < 0.15
        assert sorted(facing)[len(facing) // 2] < 0.05  # the nose on the centre
        # 20 deg/s for ~15 s (less the ramp up at the orbit's tangential acceleration), clockwise
        assert math.radians(200) < turned[0] < math.radians(310), math.degrees(turned[0])
        set_mode_arducopter(gs, 5)  # LOITER: it stops and holds
        gs.wait_until(lambda: mode_name(gs) == "LOITER", 3.0, "LOITER")
        gs.wait_sim_time(4.0)
        here = gs.position()
        gs.wait_sim_time(2.0)
        assert math.dist(gs.position(), here) < 0.05
