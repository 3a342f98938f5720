"""Failsafes on the commander, in process, with states made by hand (autopilot/failsafes.py):
crash and flip detection, the uncontrollable vehicle (a fake health monitor), ground-station link loss.

Each commander comes from a real Autopilot of the airframe (so mode entries such as RTL and the circle
are the real ones); the tests then call Commander.update directly, with the navigator stepped as the
loop steps it, on a 250 Hz clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest
from airframe_sets import ALL_AIRFRAMES, CIRCLE_AIRFRAMES, HOVER_AIRFRAMES

from airframes import load_airframe
from autopilot.app import Autopilot
from autopilot.commander import Commander
from autopilot.failsafes import angle_between, body_z_ned, euler_body_z_ned
from autopilot.gcs.handlers import HANDLERS
from autopilot.gcs.link import GcsLink
from autopilot.guidance.goals import PositionGoal
from autopilot.mathutil import euler_to_quat, euler_to_rotation
from autopilot.modes import FlightMode
from autopilot.types import Vec3, VehicleState
from mavlink_dialect import mavlink as ml

DT = 0.004
REST_Z = -0.10  # every airframe's gear height
EMERGENCY, CRITICAL = 0, 2


def state(t: float, pos: Vec3 = (0.0, 0.0, REST_Z), euler: Vec3 = (0.0, 0.0, 0.0),
          vel: Vec3 = (0.0, 0.0, 0.0), on_ground: bool | None = None) -> VehicleState:
    if on_ground is None:
        on_ground = pos[2] >= REST_Z - 1e-6
    return VehicleState(t, pos, vel, euler_to_quat(*euler), euler, (0.0, 0.0, 0.0), on_ground)


class Rig:
    """A commander of the airframe, its STATUSTEXTs recorded, run tick by tick."""

    def __init__(self, airframe: str = "tilt_tri_2dof") -> None:
        self.ap = Autopilot(load_airframe(airframe), GcsLink([]))
        self.c: Commander = self.ap.commander
        self.c.estimator = None  # the states below are made here, not estimated: no estimator checks
        self.texts: list[tuple[int, str]] = []
        self.c.notify = lambda sev, text: self.texts.append((sev, text))
        self.t = 0.0
        self.c.failsafes.wall_clock = lambda: self.t / self.speed  # the ground station's clock
        self.speed = 1.0  # vehicle seconds per wall second, as tri-sil --speed

    def tick(self, s: VehicleState) -> None:
        self.c.update(self.t, s._replace(t=self.t))
        if self.c.status.armed and self.c.status.flying:
            self.c.nav.step(DT)
        self.t += DT

    def run(self, seconds: float, make=None, until=None) -> float:
        """Tick for `seconds` with make(t) -> state (default: where the reference is, at rest);
        returns the time `until()` first held (nan if never)."""
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.tick(make(self.t) if make is not None else self.on_reference())
            if until is not None and until():
                return self.t
        return math.nan

    def on_reference(self) -> VehicleState:
        """The vehicle exactly where its references are (a perfect controller)."""
        nav = self.c.nav
        a0, a1, a2 = nav.att_ref
        return state(self.t, nav.pos_ref.pos, (a0.p, a1.p, a2.p), nav.pos_ref.vel)

    def airborne(self, altitude: float = 3.0) -> None:
        """Armed, took off, holding (circling where it cannot hover) at the altitude."""
        self.c.state = state(self.t)
        assert self.c.arm(self.t)[0] == 0
        assert self.c.takeoff(altitude, self.t)[0] == 0
        self.run(12.0, until=lambda: self.c.status.mode != FlightMode.AUTO_TAKEOFF)
        assert self.c.status.flying and self.c.status.mode in (FlightMode.AUTO_LOITER, FlightMode.ORBIT)
        self.texts.clear()

    def said(self, words: str) -> list[tuple[int, str]]:
        return [(sev, text) for sev, text in self.texts if words in text]


# --- the geometry -------------------------------------------------------------------------------------


def test_body_z_axes_agree_with_the_rotation_matrix():
    for euler in [(0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (2.9, 0.4, -2.0), (-1.0, 1.2, 3.0)]:
        r = euler_to_rotation(*euler)
        column = (r[0][2], r[1][2], r[2][2])
        assert euler_body_z_ned(*euler) == pytest.approx(column, abs=1e-12)
        assert body_z_ned(euler_to_quat(*euler)) == pytest.approx(column, abs=1e-12)
    # a heading change leaves the thrust axis where it is: yaw never counts as a tilt error
    assert angle_between(euler_body_z_ned(0.3, 0.1, 0.0), euler_body_z_ned(0.3, 0.1, 2.0)) > 0.0
    assert angle_between(euler_body_z_ned(0.0, 0.0, 0.0), euler_body_z_ned(0.0, 0.0, 2.5)) == pytest.approx(0.0)


# --- crash check ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_no_crash_in_normal_flight_on_references(airframe):
    rig = Rig(airframe)
    rig.airborne()
    if rig.c.capabilities.independent_attitude:  # paper 000's hold at a 0.3 rad roll, then a yaw sweep
        rig.c.nav.set_attitude_goal(rig.c.nav.attitude_goal._replace(euler=(0.3, 0.0, 0.0)))
        rig.run(5.0)
        rig.c.nav.set_attitude_goal(rig.c.nav.attitude_goal._replace(euler=(0.3, 0.1, 2.5)))
    rig.run(10.0)
    assert rig.c.armed and rig.c.status.flying and not rig.said("crash")


def test_circle_airframe_spinning_about_the_vertical_is_no_crash():
    """Paper 002: yaw uncommanded and spinning, roll and pitch small: the thrust axis is vertical."""
    rig = Rig(CIRCLE_AIRFRAMES[0])
    rig.airborne()
    rig.run(10.0, lambda t: state(t, (0.5 * math.cos(0.87 * t), 0.5 * math.sin(0.87 * t), -3.0),
                                  (0.05 * math.sin(t), -0.04, 0.87 * t), (0.43, 0.0, 0.0)))
    assert rig.c.armed and not rig.said("crash")


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_lost_control_and_not_moving_disarms_after_the_trigger_time(airframe):
    rig = Rig(airframe)
    rig.airborne(0.8)  # low: its reference is less than FS_CRASH_POS above the ground
    t0 = rig.t
    # lying 2 m to the side of its reference, 45 deg off, not moving
    tripped = rig.run(5.0, lambda t: state(t, (2.0, 0.0, REST_Z + 0.05), (0.8, 0.0, 0.0)),
                      until=lambda: not rig.c.armed)
    assert tripped - t0 == pytest.approx(2.0, abs=2 * DT)
    (sev, text), = rig.said("crash detected")
    assert sev == EMERGENCY and "deg off its setpoint" in text
    assert not rig.c.status.flying  # the landed state is ON_GROUND
    assert rig.ap.landed_state() == ml.MAV_LANDED_STATE_ON_GROUND
    assert rig.c.activity is None
    rig.run(3.0, lambda t: state(t))  # nothing arms it again by itself
    assert not rig.c.armed
    rig.c.state = state(rig.t)
    assert rig.c.arm(rig.t)[0] == 0  # a fresh arm command does


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_attitude_given_up_while_holding_position_is_no_crash(airframe):
    """An over-actuated vehicle with a weak motor may hold its position 45 deg off its attitude."""
    rig = Rig(airframe)
    rig.airborne()
    rig.run(5.0, lambda t: state(t, rig.c.nav.pos_ref.pos, (0.0, 0.8, 0.0)))
    assert rig.c.armed and not rig.said("crash")


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_far_off_attitude_and_position_in_the_air_is_no_crash(airframe):
    """Paper 000 without the NDOB under eq. 40 (exp2-no-ndob): 52 deg off, over a metre off, nearly still."""
    rig = Rig(airframe)
    rig.airborne()
    rig.run(10.0, lambda t: state(t, (1.3, 0.0, -3.0), (0.9, 0.0, 0.0), (0.3, 0.0, 0.0)))
    assert rig.c.armed and not rig.said("crash")


def test_falling_or_tumbling_is_no_crash_until_it_stops():
    rig = Rig()
    rig.airborne()
    rig.run(3.0, lambda t: state(t, (1.0, 0.0, -3.0), (3.0 * t, 1.0, 0.0), (0.0, 0.0, 5.0)))
    assert rig.c.armed and not rig.said("crash")


def test_stuck_at_the_ground_below_its_reference_disarms():
    """What the simulator shows after a fall: levelled on the ground, the reference still 3 m up."""
    rig = Rig()
    rig.airborne()
    t0 = rig.t
    tripped = rig.run(5.0, lambda t: state(t, (0.6, -0.1, REST_Z), (0.0, 0.0, 2.9)), until=lambda: not rig.c.armed)
    assert tripped - t0 == pytest.approx(2.0, abs=2 * DT)
    (sev, text), = rig.said("crash detected")
    assert sev == EMERGENCY and "on the ground, 2.9 m below its setpoint" in text


def test_a_take_off_that_never_leaves_the_ground_is_a_crash():
    rig = Rig()
    rig.c.state = state(0.0)
    rig.c.arm(0.0)
    rig.c.takeoff(3.0, 0.0)
    tripped = rig.run(8.0, lambda t: state(t), until=lambda: not rig.c.armed)
    assert math.isfinite(tripped) and rig.said("crash detected: on the ground")


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_a_landing_touching_down_is_no_crash(airframe):
    rig = Rig(airframe)
    rig.airborne(1.5)
    assert rig.c.land(rig.t)[0] == 0
    t0, z0 = rig.t, -1.5

    def descending(t: float) -> VehicleState:  # at 0.5 m/s, then resting (paper 002's circle: no reference)
        z = min(z0 + 0.5 * (t - t0), REST_Z)
        return state(t, (0.0, 0.0, z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.5 if z < REST_Z else 0.0))

    rig.run(30.0, descending, until=lambda: not rig.c.armed)
    assert not rig.c.armed and rig.said("landed: disarmed") and not rig.said("crash")


@pytest.mark.parametrize("euler,words", [((3.0, 0.1, 0.0), "roll 172"), ((0.2, 1.3, 0.5), "pitch 74")])
def test_flipped_at_the_ground_disarms_armed_or_flying(euler, words):
    rig = Rig()
    rig.c.state = state(0.0)
    rig.c.arm(0.0)  # armed on the ground, waiting for a take-off
    tripped = rig.run(2.0, lambda t: state(t, (0.0, 0.0, REST_Z + 0.05), euler), until=lambda: not rig.c.armed)
    assert tripped == pytest.approx(0.3, abs=2 * DT)
    (sev, text), = rig.said("crash detected: flipped at the ground")
    assert sev == EMERGENCY and words in text
    rig.c.state = state(rig.t, (0.0, 0.0, REST_Z), euler)
    result, why = rig.c.arm(rig.t)  # no re-arming while it lies flipped
    assert result == 2 and "tilted" in why


def test_flip_beyond_the_thresholds_in_the_air_is_left_to_the_crash_check():
    rig = Rig()
    rig.airborne()
    rig.run(1.0, lambda t: state(t, (0.0, 0.0, -3.0), (2.0, 0.0, 0.0), (0.0, 0.0, 4.0)))
    assert rig.c.armed


def test_crash_check_off_and_parameters_reach_the_check():
    rig = Rig()
    store = rig.ap.params.store
    assert store.set("FS_CRASH_CHECK", 0.0, persist=False).accepted
    rig.airborne(0.8)
    lying = (2.0, 0.0, REST_Z)
    rig.run(4.0, lambda t: state(t, lying, (0.8, 0.0, 0.0)))
    assert rig.c.armed
    assert store.set("FS_CRASH_CHECK", 1.0, persist=False).accepted
    assert store.set("FS_CRASH_ANG", 50.0, persist=False).accepted
    assert store.set("FS_CRASH_T", 1.0, persist=False).accepted
    rig.run(4.0, lambda t: state(t, lying, (0.8, 0.0, 0.0)))  # 46 deg < 50
    assert rig.c.armed
    t0 = rig.t
    tripped = rig.run(4.0, lambda t: state(t, lying, (1.0, 0.0, 0.0)), until=lambda: not rig.c.armed)
    assert tripped - t0 == pytest.approx(1.0, abs=2 * DT)


# --- the uncontrollable vehicle --------------------------------------------------------------------


@dataclass
class FakeHealth:
    uncontrollable: bool = False
    reason: str = ""


def test_the_commander_reads_the_autopilots_health_monitor():
    rig = Rig()
    assert rig.c.health is rig.ap.health and not rig.c.health.uncontrollable


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_uncontrollable_in_the_air_lands_and_disarms_at_touchdown(airframe):
    rig = Rig(airframe)
    health = FakeHealth()
    rig.c.health = health
    rig.airborne()
    health.uncontrollable, health.reason = True, "motor 0 dead: pitch moment unbalanced"
    rig.tick(rig.on_reference())
    (sev, text), = rig.said("uncontrollable")
    assert sev == EMERGENCY and "motor 0 dead: pitch moment unbalanced" in text and "emergency landing" in text
    assert rig.c.status.mode == FlightMode.AUTO_LAND and rig.c.landing
    rig.c.hold(rig.t)  # a ground station may take over; touchdown still disarms, in any mode
    # tumbling down (no control), then the ground: disarmed on the first tick of contact
    rig.run(0.8, lambda t: state(t, (0.2, 0.0, -2.0), (2.0, 1.0, 0.0), (0.0, 0.0, 6.0)))
    assert rig.c.armed
    touch = rig.t
    tripped = rig.run(1.0, lambda t: state(t, (0.6, 0.0, REST_Z), (0.0, 0.0, 1.0)), until=lambda: not rig.c.armed)
    assert tripped - touch <= DT + 1e-9
    assert rig.said("touched down: disarmed") and not rig.c.status.flying
    assert rig.ap.landed_state() == ml.MAV_LANDED_STATE_ON_GROUND
    rig.c.state = state(rig.t)
    result, why = rig.c.arm(rig.t)
    assert result == 2 and "uncontrollable: motor 0 dead" in why
    health.uncontrollable = False
    rig.tick(state(rig.t))
    assert rig.said("controllable again")
    assert rig.c.arm(rig.t)[0] == 0


def test_uncontrollable_armed_on_the_ground_disarms():
    rig = Rig()
    rig.c.health = FakeHealth()
    rig.c.state = state(0.0)
    rig.c.arm(0.0)
    rig.c.health = FakeHealth(True, "motor 1 dead")
    rig.tick(state(rig.t))
    assert not rig.c.armed and rig.said("uncontrollable: motor 1 dead: disarmed")


# --- ground-station link loss ---------------------------------------------------------------------------


def heartbeat(rig: Rig, mav_type: int = ml.MAV_TYPE_GCS) -> None:
    msg: Any = ml.MAVLink_heartbeat_message(mav_type, ml.MAV_AUTOPILOT_INVALID, 0, 0, ml.MAV_STATE_ACTIVE, 3)
    rig.ap.t = rig.t
    HANDLERS["HEARTBEAT"](rig.ap, msg)


def test_no_ground_station_ever_heard_never_fails_safe():
    rig = Rig()
    rig.airborne()
    heartbeat(rig, ml.MAV_TYPE_TRICOPTER)  # another vehicle is no ground station
    rig.run(30.0)
    assert rig.c.status.mode == FlightMode.AUTO_LOITER and not rig.said("link")


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_link_loss_returns_home_after_the_timeout_and_regained_keeps_the_mode(airframe):
    rig = Rig(airframe)
    rig.airborne()
    heartbeat(rig)
    last = rig.t
    lost = rig.run(15.0, until=lambda: bool(rig.said("link lost")))
    assert lost - last == pytest.approx(10.0, abs=2 * DT)  # COM_DL_LOSS_T, the airframe's default
    (sev, text), = rig.said("link lost")
    assert sev == CRITICAL and "returning home" in text
    assert rig.c.status.mode == FlightMode.AUTO_RTL
    rig.run(2.0)
    heartbeat(rig)
    assert rig.said("link regained") and rig.c.status.mode == FlightMode.AUTO_RTL
    rig.run(1.0)
    assert len(rig.said("link lost")) == 1  # once per loss


def test_link_loss_needs_the_timeout_on_the_ground_stations_clock_too():
    """At --speed 20 a 1 Hz heartbeat is 20 vehicle seconds apart: no loss while it keeps coming;
    once it stops, the loss comes when COM_DL_LOSS_T has passed on both clocks."""
    rig = Rig()
    rig.speed = 20.0
    rig.airborne()
    for _ in range(5):
        heartbeat(rig)
        rig.run(20.0)  # one wall-clock second
    assert not rig.said("link lost") and rig.c.status.mode == FlightMode.AUTO_LOITER
    heartbeat(rig)
    last = rig.t
    lost = rig.run(300.0, until=lambda: bool(rig.said("link lost")))
    assert lost - last == pytest.approx(10.0 * rig.speed, abs=2 * DT)


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
@pytest.mark.parametrize("action", [0, 1, 3])
def test_link_loss_actions(airframe, action):
    rig = Rig(airframe)
    store = rig.ap.params.store
    assert store.set("NAV_DLL_ACT", float(action), persist=False).accepted
    assert store.set("COM_DL_LOSS_T", 3.0, persist=False).accepted
    rig.airborne()
    hover = rig.c.capabilities.hover
    if hover:
        assert rig.c.set_mode(FlightMode.OFFBOARD, rig.t, guided=True)[0] == 0  # flying GUIDED
    before = rig.c.status.mode
    heartbeat(rig)
    lost = rig.run(5.0, until=lambda: bool(rig.said("link lost")))
    assert lost == pytest.approx(rig.t, abs=DT) and math.isfinite(lost)
    (_, text), = rig.said("link lost")
    expected = {
        0: (before, "no action"),
        1: (FlightMode.AUTO_LOITER, "holding") if hover else (FlightMode.ORBIT, "ORBIT continues"),  # it circles
        3: (FlightMode.AUTO_LAND, "landing"),
    }[action]
    assert (rig.c.status.mode, expected[1] in text) == (expected[0], True), text


def test_link_loss_never_undoes_a_stronger_action():
    rig = Rig()
    rig.ap.params.store.set("NAV_DLL_ACT", 1.0, persist=False)  # hold
    rig.ap.params.store.set("COM_DL_LOSS_T", 2.0, persist=False)
    rig.airborne()
    rig.c.nav.set_position_goal(PositionGoal((6.0, 0.0, -3.0), None, None, None, None))
    rig.run(6.0)
    rig.c.set_mode(FlightMode.AUTO_RTL, rig.t)
    heartbeat(rig)
    rig.run(2.5)  # still on its way home
    assert rig.said("AUTO.RTL continues") and rig.c.status.mode == FlightMode.AUTO_RTL


def test_link_loss_in_offboard_and_guided_too():
    rig = Rig()
    rig.airborne()
    rig.c.set_mode(FlightMode.OFFBOARD, rig.t, guided=True)
    heartbeat(rig)
    rig.run(10.5)
    assert rig.c.status.mode == FlightMode.AUTO_RTL


def test_link_loss_while_landing_keeps_landing_and_on_the_ground_disarms():
    rig = Rig()
    rig.airborne()
    heartbeat(rig)
    rig.c.land(rig.t)
    rig.run(10.5, lambda t: state(t, (0.0, 0.0, -2.0), vel=(0.0, 0.0, 0.7)))
    assert rig.said("landing continues") and rig.c.status.mode == FlightMode.AUTO_LAND
    rig2 = Rig()
    rig2.c.state = state(0.0)
    rig2.c.arm(0.0)
    heartbeat(rig2)
    rig2.run(10.5, lambda t: state(t))
    assert not rig2.c.armed and rig2.said("link lost (10 s without a GCS heartbeat): disarmed on the ground")
    rig3 = Rig()
    heartbeat(rig3)
    rig3.run(10.5, lambda t: state(t))
    assert rig3.said("no action (disarmed)")


# --- armed on the ground without a take-off ------------------------------------------------------------


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_armed_on_the_ground_without_a_take_off_disarms_after_com_disarm_prflt(airframe):
    """PX4's COM_DISARM_PRFLT and ArduCopter's DISARM_DELAY (10 s): armed and never taken off, the vehicle
    disarms by itself (it stayed armed forever); -1 (or 0) turns it off, and a take-off keeps it armed."""
    rig = Rig(airframe)
    rig.c.state = state(rig.t)
    assert rig.c.arm(rig.t)[0] == 0
    disarmed_at = rig.run(12.0, until=lambda: not rig.c.status.armed)
    assert disarmed_at == pytest.approx(10.0, abs=2 * DT)
    assert rig.said("no take-off within 10 s")
    rig.ap.params.store.set("COM_DISARM_PRFLT", -1.0, persist=False)  # PX4's "never"
    assert rig.c.arm(rig.t)[0] == 0
    rig.run(30.0)
    assert rig.c.status.armed
    assert rig.c.takeoff(3.0, rig.t)[0] == 0
    rig.run(15.0)
    assert rig.c.status.armed and rig.c.status.flying
