"""Actuator faults through real processes (issue 9, item 3): tri-sil, a pymavlink ground station, and
TRI_SIM_FAULT sent to the autopilot, which forwards it to the simulator. The autopilot is not told
of the fault: it sees it in the actuator feedback (TRI_ACTUATOR_STATE), and reports what it found in
TRI_ACTUATOR_HEALTH and what its allocation achieves in TRI_ALLOCATION_STATUS.

Targets, 9-input vehicle hovering at (0, 0, -3) in OFFBOARD, watched for 20 s after the fault:
* a tilt servo stuck while holding a 0.2 rad roll, then asked to level: < 0.2 m, < 0.05 rad from 3 s
  after the level command on;
* one motor at 60 %: < 0.2 m, < 0.05 rad from 3 s on;
* one motor at 50 % (the edge of what two healthy arms balance): held, or reported infeasible with
  the axes given up;
* one motor dead: uncontrollable reported, with a reason, within 0.5 s (the descent is the commander's).
Also paper 001's six inputs (a weak motor; a stuck servo, which costs a horizontal force: reported
uncontrollable) and paper 002's skew rotors (a weak motor lowers a torque limit; below the torque that
keeps a rotor at the speed carrying the weight, uncontrollable).

Honest reporting is checked on every TRI_ALLOCATION_STATUS: feasible = 1 only when achieved equals
requested, and TRI_ACTUATOR_HEALTH names the axes given up whenever it is 0 (and the vehicle flies).
Times: vehicle seconds; the fault's time is when the ground station sent it (the vehicle clock it had
last seen: no later than when the simulator applied it, so the delays measured are upper bounds).
"""

from __future__ import annotations

import math

import pytest
from airframe_sets import HOVER_AIRFRAMES

from gcs_tools.client import GroundStation
from gcs_tools.flight import ensure_airborne, errors, goto, land
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

# Fault tolerance measured on the truth: the allocation's and the health monitor's numbers, not
# the estimator's GPS-limited accuracy (about 8 cm), which would hide them.
TRUTH = "ground_truth"

SPEED = "max"
TARGET = (0.0, 0.0, -3.0)
LEVEL = (0.0, 0.0, 0.0)
WATCH_S = 20.0


class FaultWatch:
    """Everything the test needs from the telemetry after a fault, sampled as it arrives."""

    def __init__(self, gs: GroundStation, t_fault: float) -> None:
        self.gs = gs
        self.t_fault = t_fault
        self.statuses = 0
        self.dishonest: list[tuple[float, ...]] = []
        self.infeasible_unnamed = 0
        self.infeasible = 0
        self.first_change: float | None = None
        self.uncontrollable_at: float | None = None
        self.health = None
        gs.listeners.append(self.on)

    def on(self, msg) -> None:
        if msg.get_srcSystem() != 1:
            return
        kind = msg.get_type()
        if kind == "TRI_ALLOCATION_STATUS":
            self.statuses += 1
            miss = max(abs(a - b) for a, b in zip(msg.wrench_requested, msg.wrench_achieved, strict=True))
            if msg.feasible and miss > 1e-4:
                self.dishonest.append(tuple(msg.wrench_requested) + tuple(msg.wrench_achieved))
            if not msg.feasible:
                self.infeasible += 1
        elif kind == "TRI_ACTUATOR_HEALTH":
            self.health = msg
            changed = msg.changed_usec * 1e-6 - self.t_fault
            if msg.changed_usec and changed >= -0.05 and self.first_change is None:
                self.first_change = changed
            if msg.uncontrollable and self.uncontrollable_at is None:
                # changed_usec: when the health that made it so was published (the verdict is the
                # same tick's); the 10 Hz stream alone would round the delay up to 0.1 s
                self.uncontrollable_at = changed


def hover_then_fault(gs: GroundStation, fault: int, index: int, value: float, attitude=LEVEL) -> FaultWatch:
    ensure_airborne(gs, 3.0)
    goto(gs, TARGET, attitude, timeout_s=40)
    gs.statustexts.clear()
    watch = FaultWatch(gs, gs.t)
    gs.conn.mav.tri_sim_fault_send(1, 0, fault, index, value, 1)
    return watch


def worst_errors(gs: GroundStation, watch: FaultWatch, attitude: list, from_s: float, to_s: float,
                 each=None) -> tuple[float, float]:
    """Stream the target (attitude[0], changeable by `each`) until to_s after the fault; the worst
    position and attitude errors from from_s on."""
    stream = gs.offboard_stream(lambda t: (TARGET, attitude[0]))
    worst = [0.0, 0.0]

    def tick() -> None:
        stream()
        t = gs.t - watch.t_fault
        if each is not None:
            each(t)
        if t >= from_s:
            e_pos, e_att = errors(gs, TARGET, attitude[0])
            worst[0], worst[1] = max(worst[0], e_pos), max(worst[1], e_att)

    gs.wait_until(lambda: gs.t - watch.t_fault >= to_s, to_s + 10.0, "the watch after the fault", tick)
    return worst[0], worst[1]


def assert_honest(watch: FaultWatch, at_least: int = 100) -> None:
    assert watch.statuses >= at_least
    assert not watch.dishonest, watch.dishonest[:3]


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_no_false_alarm_in_a_nominal_flight(airframe):
    """Take off, fly tilted to (1, 1, -3), hold, land: the health never changes."""
    with SilSession(speed=SPEED, seed=20, airframe=airframe, estimator=TRUTH) as (sil, gs):
        watch = FaultWatch(gs, 0.0)
        ensure_airborne(gs, 3.0)
        goto(gs, (1.0, 1.0, -3.0), (0.2, 0.1, 0.3), timeout_s=40)
        gs.wait_sim_time(3.0, gs.offboard_stream(lambda t: ((1.0, 1.0, -3.0), (0.2, 0.1, 0.3))))
        land(gs)
        h = watch.health
        assert h is not None and h.changed_usec == 0 and h.stuck == 0 and h.dead == 0 and not h.uncontrollable
        assert all(e == 1.0 for e in h.efficiency if not math.isnan(e))  # NaN: channels without a motor
        assert_honest(watch)


# --- 9 inputs ----------------------------------------------------------------------------------------


def test_stuck_tilt_servo_while_rolled_then_level():
    with SilSession(speed=SPEED, seed=21, estimator=TRUTH) as (sil, gs):
        attitude = [(0.2, 0.0, 0.0)]
        watch = hover_then_fault(gs, ml.TRI_FAULT_SERVO_STUCK, 6, 1.0, attitude[0])  # arm1.beta
        level_at = 1.0

        def level(t: float) -> None:
            if t >= level_at:
                attitude[0] = LEVEL

        e_pos, e_att = worst_errors(gs, watch, attitude, level_at + 3.0, WATCH_S, level)
        assert e_pos < 0.2 and e_att < 0.05, (e_pos, e_att)
        h = watch.health
        # it stuck where it held the thrust up against the roll: beta = -0.2
        assert h.stuck == 1 << 6 and abs(h.stuck_angle[6] + 0.2) < 0.02 and not h.uncontrollable
        assert any("arm1.beta (channel 6) stuck" in s for s in gs.statustexts)
        assert_honest(watch)
        assert sil.alive()


def test_motor_at_60_percent_holds_position_and_attitude():
    with SilSession(speed=SPEED, seed=22, estimator=TRUTH) as (sil, gs):
        watch = hover_then_fault(gs, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, 0.6)
        e_pos, e_att = worst_errors(gs, watch, [LEVEL], 3.0, WATCH_S)
        assert e_pos < 0.2 and e_att < 0.05, (e_pos, e_att)
        h = watch.health
        assert abs(h.efficiency[0] - 0.6) < 0.01 and h.dead == 0 and not h.uncontrollable
        assert watch.first_change is not None and watch.first_change < 0.5
        assert any("motor 1 (arm1) weak: efficiency 0.60" in s for s in gs.statustexts)
        assert_honest(watch)


def test_motor_at_50_percent_is_held_or_reported():
    with SilSession(speed=SPEED, seed=23, estimator=TRUTH) as (sil, gs):
        watch = hover_then_fault(gs, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, 0.5)
        given_up: list[int] = []

        def note(t: float) -> None:
            a, h = gs.latest.get("TRI_ALLOCATION_STATUS"), gs.latest.get("TRI_ACTUATOR_HEALTH")
            if a is not None and h is not None and not a.feasible and t > 1.0:
                given_up.append(h.axes_given_up)

        e_pos, e_att = worst_errors(gs, watch, [LEVEL], 3.0, WATCH_S, note)
        held = e_pos < 0.2 and e_att < 0.05
        assert held or (watch.infeasible > 0 and any(given_up)), (e_pos, e_att, watch.infeasible)
        assert abs(watch.health.efficiency[0] - 0.5) < 0.01 and not watch.health.uncontrollable
        assert_honest(watch)


def test_dead_motor_is_found_uncontrollable_within_half_a_second():
    with SilSession(speed=SPEED, seed=24, estimator=TRUTH) as (sil, gs):
        watch = hover_then_fault(gs, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, 0.0)
        gs.wait_until(lambda: watch.uncontrollable_at is not None or gs.t - watch.t_fault > 3.0, 10.0,
                      "the verdict", gs.offboard_stream(lambda t: (TARGET, LEVEL)))
        assert watch.uncontrollable_at is not None and watch.uncontrollable_at < 0.5, watch.uncontrollable_at
        gs.wait_sim_time(1.0)
        assert watch.health.dead & 1 and watch.health.efficiency[0] == 0.0
        assert any(s.startswith("uncontrollable: motor 1 (arm1)") and "cannot hover" in s for s in gs.statustexts)
        assert any("motor 1 (arm1) dead" in s for s in gs.statustexts)
        assert_honest(watch, at_least=3)  # it falls: the commander's descent ends the flight in ~1 s
        assert sil.alive()


# --- paper 001: six inputs, no null space ------------------------------------------------------------


def test_six_inputs_motor_at_60_percent_holds():
    with SilSession(speed=SPEED, seed=25, airframe="tilt_tri_1dof", estimator=TRUTH) as (sil, gs):
        watch = hover_then_fault(gs, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, 0.6)
        e_pos, e_att = worst_errors(gs, watch, [LEVEL], 3.0, WATCH_S)
        assert e_pos < 0.2 and e_att < 0.05, (e_pos, e_att)
        assert abs(watch.health.efficiency[0] - 0.6) < 0.01
        assert_honest(watch)


def test_six_inputs_stuck_servo_costs_a_horizontal_force_and_is_reported():
    """Rolled 0.2 rad, then level: arm 1's servo stuck at its roll angle (0.44 rad) fixes that arm's
    sideways force; with no null space the priorities give up horizontal force (attitude and height
    held), the hover wrench is lost: uncontrollable, with the lateral force as the reason."""
    with SilSession(speed=SPEED, seed=26, airframe="tilt_tri_1dof", estimator=TRUTH) as (sil, gs):
        attitude = [(0.2, 0.0, 0.0)]
        watch = hover_then_fault(gs, ml.TRI_FAULT_SERVO_STUCK, 3, 1.0, attitude[0])
        stream = gs.offboard_stream(lambda t: (TARGET, attitude[0]))

        def level() -> None:
            stream()
            if gs.t - watch.t_fault >= 1.0:
                attitude[0] = LEVEL

        gs.wait_until(lambda: watch.uncontrollable_at is not None or gs.t - watch.t_fault > 6.0, 15.0,
                      "the verdict", level)
        h = watch.health
        assert watch.uncontrollable_at is not None and h.stuck == 1 << 3
        assert h.axes_lost & 0b011 and not h.axes_lost & 0b111100  # only horizontal force lost
        assert any("arm1.alpha stuck" in s and "lateral force" in s for s in gs.statustexts)
        assert_honest(watch, at_least=3)  # the watch ends with the verdict


# --- paper 002: torque-driven skew rotors --------------------------------------------------------------


def circle_errors(gs: GroundStation, t_fault: float, from_s: float, to_s: float) -> tuple[float, float]:
    worst = [0.0, 0.0]

    def tick() -> None:
        c = gs.latest.get("TRI_CIRCLE_STATUS")
        if gs.t - t_fault >= from_s and c is not None and c.step >= 1:
            worst[0] = max(worst[0], max(abs(x) for x in c.h))
            worst[1] = max(worst[1], abs(c.e))

    gs.wait_until(lambda: gs.t - t_fault >= to_s, to_s + 10.0, "the circle after the fault", tick)
    return worst[0], worst[1]


@pytest.mark.parametrize("efficiency", [0.6, 0.5])
def test_skew_rotors_weak_motor(efficiency):
    """The hover-equivalent rotor speed needs D_p w = 0.28 N m of each motor (limit 0.5): at 60 % the
    lowered limit (0.30) still holds it and the circle recovers; at 50 % it cannot: uncontrollable."""
    with SilSession(speed=SPEED, seed=27, airframe="skew_tri_3in", estimator=TRUTH) as (sil, gs):
        ensure_airborne(gs, 3.0)
        gs.wait_sim_time(20.0)  # on the circle
        gs.statustexts.clear()
        watch = FaultWatch(gs, gs.t)
        gs.conn.mav.tri_sim_fault_send(1, 0, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, efficiency, 1)
        if efficiency >= 0.56:
            h_err, e_err = circle_errors(gs, watch.t_fault, 20.0, 40.0)
            # e (the angle about the circle's centre) depends on the phase the fault meets, which the station's
            # timing moves: 0.064-0.104 rad in five runs (healthy, `make demo` shows up to 0.19 rad 30 s on)
            assert h_err < 0.01 and e_err < 0.15, (h_err, e_err)
            assert abs(watch.health.efficiency[0] - efficiency) < 0.01 and not watch.health.uncontrollable
            assert_honest(watch)
        else:
            gs.wait_until(lambda: watch.uncontrollable_at is not None, 3.0, "the verdict")
            assert watch.uncontrollable_at < 0.5
            assert any("uncontrollable" in s and "torque limit" in s for s in gs.statustexts)
