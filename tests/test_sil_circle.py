"""Circle motion through MAVLink (paper 002's airframe, real processes, a pymavlink ground station).

Take-off from the ground climbs into the orbit; the acceptance of issue 8 is measured from the
telemetry (TRI_CIRCLE_STATUS, ATTITUDE, TRI_ACTUATOR_STATE) on vehicle time: after the 1st step's
5 s |h| < 1 cm; |e| < 0.05 rad from 60 s on; attitude bounded; torques within their limit. Hover
requests are refused with the airframe's reason while it keeps circling; DO_ORBIT changes the
radius and the centre in flight; landing descends on a shrinking circle to a soft touchdown.
"""

from __future__ import annotations

import math

import pytest
from airframe_sets import CIRCLE_AIRFRAMES

from airframes import load_airframe
from gcs_tools import mission_client
from gcs_tools.client import GcsError
from gcs_tools.mission_file import PlanItem
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

# Paper 002's acceptance (|h| < 1 cm after 5 s) is a claim of its output zeroing with full-state
# feedback: flown on the truth. On the EKF's 0.5 m GPS the same loop keeps |h| at about 5 cm RMS,
# 10 cm at worst (tests/test_sil_estimator.py flies the circle on the EKF).
TRUTH = "ground_truth"

ORBIT = (3, 1)  # PX4 POSCTL / ORBIT in HEARTBEAT
NAN = math.nan


def circling(gs) -> bool:
    c = gs.latest.get("TRI_CIRCLE_STATUS")
    return c is not None and c.step >= 1 and math.isfinite(c.radius)


class Samples:
    """Every TRI_CIRCLE_STATUS, ATTITUDE and TRI_ACTUATOR_STATE, with the vehicle time."""

    def __init__(self, gs) -> None:
        self.gs = gs
        self.circle: list[tuple[float, object]] = []
        self.att: list[tuple[float, object]] = []
        self.act: list[tuple[float, object]] = []
        gs.listeners.append(self.on)

    def on(self, msg) -> None:
        kind = msg.get_type()
        if msg.get_srcSystem() != 1 or kind not in ("TRI_CIRCLE_STATUS", "ATTITUDE", "TRI_ACTUATOR_STATE"):
            return
        t = msg.time_boot_ms * 1e-3 if kind == "ATTITUDE" else msg.time_usec * 1e-6
        if kind == "TRI_CIRCLE_STATUS":
            self.circle.append((t, msg))
        elif kind == "ATTITUDE":
            self.att.append((t, msg))
        elif kind == "TRI_ACTUATOR_STATE":
            self.act.append((t, msg))


@pytest.mark.parametrize("airframe", CIRCLE_AIRFRAMES)
def test_circle_motion_acceptance_refusals_orbit_changes_and_landing(airframe):
    af = load_airframe(airframe)
    with SilSession(speed="max", seed=8, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        rec = Samples(gs)
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: circling(gs), 30.0, "the circle to start")
        assert gs.px4_mode == ORBIT
        t_c = gs.t
        # hover requests mid-flight: refused with the airframe's reason; it keeps circling
        gs.statustexts.clear()
        reason = af.capabilities.no_hover_reason
        for main, sub in ((3, 0), (4, 3), (6, 0)):  # POSCTL, AUTO.LOITER, OFFBOARD
            assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, main, sub) == ml.MAV_RESULT_DENIED
        assert gs.command(ml.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, NAN, NAN, 3.0) == ml.MAV_RESULT_DENIED
        rejected = gs.latest["SYS_STATUS"].errors_count1
        gs.send_position_target((1.0, 0.0, -3.0))
        gs.wait_sim_time(1.2)
        assert gs.latest["SYS_STATUS"].errors_count1 > rejected
        assert sum(reason in s for s in gs.statustexts) >= 4, gs.statustexts
        with pytest.raises(GcsError, match="NAV_WAYPOINT"):
            mission_client.upload(gs, [PlanItem(ml.MAV_FRAME_LOCAL_NED, ml.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, NAN),
                                                1.0, 0.0, -3.0)])
        assert gs.px4_mode == ORBIT and circling(gs)
        gs.wait_until(lambda: gs.t - t_c >= 70.0, 80.0, "70 s of circle motion")
        after5 = [max(abs(x) for x in m.h) for t, m in rec.circle if t >= t_c + 5.0]
        from60 = [abs(m.e) for t, m in rec.circle if t >= t_c + 60.0]
        assert len(after5) > 1000 and max(after5) < 0.01, max(after5)
        assert len(from60) > 100 and max(from60) < 0.05, max(from60)
        tilt = [max(abs(m.roll), abs(m.pitch)) for t, m in rec.att if t >= t_c]
        assert max(tilt) < 0.3, max(tilt)  # bounded (the zero dynamics): well away from the singular posture
        torques = [abs(u) for t, m in rec.act if t >= t_c for u in m.motor_torque_cmd]
        assert torques and max(torques) <= af.motor.max_torque_nm

        # DO_ORBIT in flight: radius 0.5 -> 0.8 m, then the centre 0.5 m north
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 0.8, NAN, 0, 0, NAN, NAN, NAN) == ml.MAV_RESULT_ACCEPTED
        x0, y0, _ = gs.position()
        gs.wait_sim_time(15.0)
        cx, cy = 0.0, 0.0  # the take-off point
        ring = []
        gs.wait_sim_time(5.0, lambda: ring.append(math.hypot(gs.position()[0] - cx, gs.position()[1] - cy)))
        assert abs(min(ring) - 0.8) < 0.02 and abs(max(ring) - 0.8) < 0.02, (min(ring), max(ring))
        # COMMAND_INT, as QGroundControl sends an orbit: COMMAND_LONG's float32 latitude is 0.4 m coarse
        lat, lon = 47.397742 + math.degrees(0.5 / 6378137.0), 8.545594
        assert gs.command_int(ml.MAV_CMD_DO_ORBIT, ml.MAV_FRAME_GLOBAL_INT, 0.8, NAN, 0, 0, round(lat * 1e7),
                              round(lon * 1e7), NAN) == ml.MAV_RESULT_ACCEPTED
        gs.wait_sim_time(15.0)
        ring.clear()
        gs.wait_sim_time(5.0, lambda: ring.append(math.hypot(gs.position()[0] - 0.5, gs.position()[1])))
        assert abs(min(ring) - 0.8) < 0.02 and abs(max(ring) - 0.8) < 0.02, (min(ring), max(ring))
        # the other direction and yaw behaviours it cannot fly: refused with the reason
        assert gs.command(ml.MAV_CMD_DO_ORBIT, -0.8, NAN, 0, 0, NAN, NAN, NAN) == ml.MAV_RESULT_DENIED
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 8.0, NAN, 0, 0, NAN, NAN, NAN) == ml.MAV_RESULT_DENIED  # too wide
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 0.8, NAN, 1, 0, NAN, NAN, NAN) == ml.MAV_RESULT_DENIED  # initial heading

        # land on a shrinking circle: a soft touchdown, then disarmed on the ground
        vz: list[tuple[float, float]] = []
        gs.listeners.append(lambda m: vz.append((gs.t, m.vz)) if m.get_type() == "LOCAL_POSITION_NED" else None)
        gs.land()
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 60.0, "landing")
        touchdown = max(abs(v) for t, v in vz[-100:])
        assert touchdown < 1.0, (touchdown, [(round(t, 2), round(v, 2)) for t, v in vz[-150:] if abs(v) > 0.1])
        assert math.hypot(gs.position()[0] - 0.5, gs.position()[1]) < 0.5
        assert sil.alive()


@pytest.mark.parametrize("airframe", CIRCLE_AIRFRAMES)
def test_circle_rtl_and_refusals_on_the_ground(airframe):
    with SilSession(speed="max", seed=9, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 3, 1) == ml.MAV_RESULT_DENIED  # ORBIT on the ground
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 0.5) == ml.MAV_RESULT_DENIED
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: circling(gs), 30.0, "the circle to start")
        lat, lon = 47.397742 + math.degrees(1.0 / 6378137.0), 8.545594  # 1 m north, then home
        assert gs.command_int(ml.MAV_CMD_DO_ORBIT, ml.MAV_FRAME_GLOBAL_INT, 0.5, NAN, 0, 0, round(lat * 1e7),
                              round(lon * 1e7), NAN) == ml.MAV_RESULT_ACCEPTED
        gs.wait_sim_time(12.0)
        assert gs.command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: gs.px4_mode == (4, 5), 3.0, "AUTO.RTL in HEARTBEAT")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "RTL")
        x, y, _ = gs.position()
        assert math.hypot(x, y) < 0.5  # landed on the small circle about home
        assert sil.alive()


@pytest.mark.parametrize("airframe", CIRCLE_AIRFRAMES)
def test_a_circle_asked_for_in_the_climb_or_while_the_spin_settles_is_flown_from_the_settled_circle(airframe):
    """After a take-off the vehicle holds while its spin settles (guidance/circle_motion.py: SETTLE_S), then
    circles. A DO_ORBIT (as MAVSDK sends it: here, relative altitude, 4 m) or a LAND 2 s into that settle
    is accepted at once and flown from the settled circle: started from the hold itself, the 4 m orbit
    swung out 65 m before it closed, and the landing touched down 2 m off its point. A DO_ORBIT or an RTL
    during the climb settles at the climb's end first."""
    with SilSession(speed="max", seed=9, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.wait_heartbeat()
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: any(s.startswith("takeoff complete") for s in gs.statustexts), 30.0, "the take-off")
        gs.wait_sim_time(2.0)
        x0, y0, z0 = gs.position()
        lat = 47.397742 + math.degrees(x0 / 6378137.0)
        lon = 8.545594 + math.degrees(y0 / (6378137.0 * math.cos(math.radians(47.397742))))
        assert gs.command_int(ml.MAV_CMD_DO_ORBIT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 4.0, 2.0, 0, NAN,
                              round(lat * 1e7), round(lon * 1e7), -z0) == ml.MAV_RESULT_ACCEPTED
        ring: list[tuple[float, float]] = []
        gs.wait_sim_time(40.0, lambda: ring.append((gs.t, math.hypot(gs.position()[0] - x0, gs.position()[1] - y0))))
        assert max(d for _, d in ring) < 5.0, max(ring, key=lambda r: r[1])
        last = [d for t, d in ring if t >= ring[-1][0] - 10.0]
        assert abs(min(last) - 4.0) < 0.5 and abs(max(last) - 4.0) < 0.5, (min(last), max(last))

        gs.land()
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "landing")
        gs.arm()
        gs.takeoff(3.0)
        gs.statustexts.clear()
        gs.wait_until(lambda: any(s.startswith("takeoff complete") for s in gs.statustexts), 30.0, "the take-off")
        gs.wait_sim_time(2.0)
        x0, y0, _ = gs.position()
        gs.land()
        off: list[float] = []
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "landing",
                      lambda: off.append(math.hypot(gs.position()[0] - x0, gs.position()[1] - y0)))
        assert max(off) < 1.0 and off[-1] < 0.5, (max(off), off[-1])

        # during the take-off's climb: the settle at its end first, then the orbit (from the climb itself a
        # 4 m orbit dropped to the ground 14 m away), and an RTL lands home (it crashed)
        x0, y0, _ = gs.position()  # the take-off point: the orbit's centre
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_sim_time(1.0)
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 2.0, NAN, 0, 0, NAN, NAN, NAN) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: gs.px4_mode == ORBIT, 3.0, "ORBIT in HEARTBEAT")
        ring.clear()
        gs.wait_sim_time(35.0, lambda: ring.append((gs.t, math.hypot(gs.position()[0] - x0, gs.position()[1] - y0))))
        assert max(d for _, d in ring) < 2.5, max(ring, key=lambda r: r[1])
        last = [d for t, d in ring if t >= ring[-1][0] - 10.0]
        assert abs(min(last) - 2.0) < 0.3 and abs(max(last) - 2.0) < 0.3, (min(last), max(last))
        assert abs(gs.position()[2] + 3.0) < 0.2  # at the take-off's altitude
        gs.land()
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "landing")
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_sim_time(1.0)
        gs.statustexts.clear()
        assert gs.command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "RTL")
        assert "landed: disarmed" in gs.statustexts and not [s for s in gs.statustexts if "crash" in s]
        assert math.hypot(gs.position()[0], gs.position()[1]) < 0.5
        assert sil.alive()
