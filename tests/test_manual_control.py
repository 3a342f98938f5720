"""Sticks from a ground station (autopilot/gcs/manual_control.py): PX4's MANUAL_CONTROL in POSCTL, ArduPilot's
RC_CHANNELS_OVERRIDE in LOITER, flown through tri-sil with a pymavlink ground station on every airframe; the
airframe that cannot hover refuses the stick modes and keeps circling. The decoding is checked on its own
first, against the message definitions' ranges."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest
from airframe_sets import CIRCLE_AIRFRAMES, HOVER_AIRFRAMES

from autopilot.app import DEFAULT_HOME
from autopilot.gcs.manual_control import (
    INT16_MAX,
    UINT16_MAX,
    StickRefused,
    override_pulses,
    shaped,
    sticks_from_manual_control,
    sticks_from_pulses,
)
from autopilot.geo import local_to_global
from gcs_tools.client import PX4_HOLD, PX4_ORBIT, GroundStation, SetpointStream
from gcs_tools.flight import ensure_airborne
from gcs_tools.params_client import param_get
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

PX4_POSCTL = (3, 0)
ARDUPILOT_LOITER = 5  # DO_SET_MODE param2 as MAVProxy's `mode LOITER` sends it
# a hold on the EKF's estimate: a GPS correction moves it by up to ~10 cm on paper 001's softer loop
ARDUPILOT_CIRCLE = 7
HOLD_TOL_M = 0.15
STILL_M_S = 0.15  # and its velocity, by as much


def test_manual_control_axes_as_px4_reads_them():
    s = sticks_from_manual_control(ml.MAVLink_manual_control_message(1, 500, -1000, 1000, 250, 0))
    assert s == (0.5, -1.0, 1.0, 0.25)  # x forward, y right, z 0..1000 about 500, r yaw
    unused = sticks_from_manual_control(ml.MAVLink_manual_control_message(1, INT16_MAX, INT16_MAX, INT16_MAX,
                                                                          INT16_MAX, 0))
    assert unused == (0.0, 0.0, 0.0, 0.0)  # INT16_MAX: an axis the sender does not use, centred
    low = sticks_from_manual_control(ml.MAVLink_manual_control_message(1, 0, 0, -1000, 0, 0))
    assert low.up == -1.0  # MAVLink's z range is +-1000: PX4 reads below 0 as the throttle's bottom
    for bad in ((1001, 0, 500, 0), (0, -1001, 500, 0), (0, 0, -1001, 0), (0, 0, 1001, 0), (0, 0, 500, -30000)):
        with pytest.raises(StickRefused, match="outside"):
            sticks_from_manual_control(ml.MAVLink_manual_control_message(1, *bad, 0))


def test_rc_override_channels_as_arducopter_reads_them():
    def msg(*chans: int) -> Any:
        c = list(chans) + [UINT16_MAX] * (18 - len(chans))
        return ml.MAVLink_rc_channels_override_message(1, 1, *c)

    pulses, refused, taken = override_pulses(msg(1500, 1300, 1800, 1750), [None] * 4)
    assert pulses == [1500, 1300, 1800, 1750] and not refused and taken == 4
    s = sticks_from_pulses(pulses)
    assert s == pytest.approx((0.4, 0.0, 0.6, 0.5))  # channel 2 low: nose down, forward
    # 0 releases a channel (centred: no radio behind it), UINT16_MAX leaves it; a pulse out of range is refused
    # and leaves that channel alone, the others are taken
    pulses, refused, taken = override_pulses(msg(0, UINT16_MAX, 9999, 1400), [1500, 1300, 1800, 1750])
    assert pulses == [None, 1300, 1800, 1400] and taken == 2
    assert refused == ["channel 3 at 9999 us outside [800, 2200]"]
    assert sticks_from_pulses([2200, 800, None, None]) == pytest.approx((1.0, 1.0, 0.0, 0.0))  # clipped to 1000-2000


def test_deadzone_then_linear_to_full_deflection():
    assert shaped(0.1, 0.1) == 0.0 and shaped(-0.05, 0.1) == 0.0
    assert shaped(0.55, 0.1) == pytest.approx(0.5) and shaped(-1.0, 0.1) == -1.0
    assert shaped(0.1 + 1e-9, 0.1) == pytest.approx(0.0, abs=1e-8)  # no jump at the deadzone's edge


def stick_stream(gs: GroundStation, send: Callable[[list[int]], None], values: list[int],
                 rate_hz: float = 20.0) -> SetpointStream:
    """The current ``values`` sent at rate_hz of vehicle time (as a joystick or MAVProxy's repeats do)."""
    return SetpointStream(gs, lambda _t: send(values), rate_hz)


def speed_xy(gs: GroundStation) -> tuple[float, float]:
    m = gs.latest["LOCAL_POSITION_NED"]
    return m.vx, m.vy


def mean_velocity(gs: GroundStation, seconds: float, each: Callable[[], None]) -> tuple[float, float]:
    """The horizontal velocity estimate averaged over ``seconds`` (one sample is the EKF's, noisy by ~0.1 m/s)."""
    samples: list[tuple[float, float]] = []

    def watch() -> None:
        each()
        samples.append(speed_xy(gs))

    gs.wait_sim_time(seconds, watch)
    return sum(v[0] for v in samples) / len(samples), sum(v[1] for v in samples) / len(samples)


def holds_still(gs: GroundStation, seconds: float, each: Callable[[], None], tol: float) -> float:
    """The largest distance from where the vehicle was over ``seconds``."""
    start = gs.position()
    worst = [0.0]

    def watch() -> None:
        each()
        worst[0] = max(worst[0], math.dist(gs.position(), start))

    gs.wait_sim_time(seconds, watch)
    assert worst[0] < tol, worst[0]
    return worst[0]


def wait_stopped(gs: GroundStation, each: Callable[[], None], axis: int, moving_sign: float) -> float:
    """After a stick is let go: wait until the vehicle has stopped and held 3 s; the largest distance it came
    back from the furthest point it reached along ``axis`` (a pull-back towards where the stick was let go)."""
    furthest = [gs.position()[axis] * moving_sign]

    def watch() -> None:
        each()
        furthest[0] = max(furthest[0], gs.position()[axis] * moving_sign)

    gs.wait_sim_time(3.0, watch)
    holds_still(gs, 3.0, watch, HOLD_TOL_M)  # stopped (positions: the 1-dof EKF's velocity wanders by 0.15 m/s)
    return furthest[0] - gs.position()[axis] * moving_sign


def yaw_deg(gs: GroundStation) -> float:
    return math.degrees(gs.attitude()[2])


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_manual_control_flies_position_mode_the_px4_way(airframe):
    """QGC's joystick / MAVSDK's manual_control in POSCTL: arming refused with the throttle up; the throttle
    takes off; the sticks are velocities along and across the heading (flown at two headings), centred ones
    brake without pulling back and hold; the yaw stick turns and stops turning when let go; Hold takes no
    sticks; a bad message is refused; the throttle down near the ground lands, centred stops that landing, and
    the climb after a landing is at the sticks' climb speed; the stream's loss holds (Hold)."""
    with SilSession(speed="max", seed=61, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        sticks = [0, 0, 1000, 0]  # x, y, z, r as MANUAL_CONTROL carries them
        stream = stick_stream(gs, lambda v: gs.conn.mav.manual_control_send(1, *v, 0), sticks)
        gs.wait_until(lambda: gs.ready_to_arm, 30.0, "ready to arm", stream)
        v_manual, v_up = param_get(gs, "MPC_VEL_MANUAL"), param_get(gs, "MPC_Z_VEL_MAX_UP")
        gs.set_mode(*PX4_POSCTL, each=stream)
        n_texts = len(gs.statustexts)
        arm = ml.MAV_CMD_COMPONENT_ARM_DISARM
        assert gs.command(arm, 1, each=stream) == ml.MAV_RESULT_DENIED  # throttle up: it would leave at once
        gs.wait_sim_time(0.2, stream)
        assert any("throttle above its centre" in t for t in gs.statustexts[n_texts:])
        sticks[2] = 500
        stream.send()
        gs.arm()
        gs.wait_sim_time(1.5, stream)
        assert gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND  # throttle centred: no take-off

        sticks[0], sticks[2] = 1000, 1000  # forward too: straight up all the same until clear of the ground
        x0, y0, _ = gs.position()
        gs.wait_until(lambda: gs.position()[2] < -2.5, 10.0, "the climb on the throttle", stream)
        assert gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
        sticks[0], sticks[2] = 0, 500
        gs.wait_sim_time(3.0, stream)
        holds_still(gs, 2.0, stream, HOLD_TOL_M)

        # forward at a heading of 0: north, at (0.55 - 0.1) / 0.9 = 0.5 of full deflection
        sticks[0] = 550
        gs.wait_sim_time(2.5, stream)
        vx, vy = mean_velocity(gs, 1.0, stream)
        assert vx == pytest.approx(0.5 * v_manual, abs=0.12) and abs(vy) < 0.1, (vx, vy)
        sticks[0] = 0
        assert wait_stopped(gs, stream, 0, 1.0) < 0.05  # braked where it was: not pulled back

        # the yaw stick: MPC_MAN_Y_MAX (45 deg/s) for 2 s; let go, it stops turning
        yaw0 = yaw_deg(gs)
        sticks[3] = 1000
        gs.wait_sim_time(2.0, stream)
        sticks[3] = 0
        at_release = yaw_deg(gs)
        gs.wait_sim_time(2.0, stream)
        assert math.remainder(at_release - yaw0, 360.0) > 65.0  # 90 less the reference's spin-up
        # then only the reference's braking (it ran on by 44 deg, a turn as long again, before)
        assert abs(math.remainder(yaw_deg(gs) - at_release, 360.0)) < 20.0
        stopped = yaw_deg(gs)
        gs.wait_sim_time(1.0, stream)
        assert abs(math.remainder(yaw_deg(gs) - stopped, 360.0)) < 1.0
        heading = math.radians(yaw_deg(gs))

        # forward and right at that heading (about east): the sticks turn with the nose
        sticks[0] = 550
        gs.wait_sim_time(2.5, stream)
        vx, vy = mean_velocity(gs, 1.0, stream)
        assert vx * math.cos(heading) + vy * math.sin(heading) == pytest.approx(0.5 * v_manual, abs=0.12)
        assert abs(-vx * math.sin(heading) + vy * math.cos(heading)) < 0.1
        sticks[0], sticks[1] = 0, 550
        gs.wait_sim_time(2.5, stream)
        vx, vy = mean_velocity(gs, 1.0, stream)
        assert -vx * math.sin(heading) + vy * math.cos(heading) == pytest.approx(0.5 * v_manual, abs=0.12)
        sticks[1] = 0
        wait_stopped(gs, stream, 0, -math.sin(heading))

        # PX4's Hold takes no sticks; back in POSCTL they fly again
        gs.set_mode(*PX4_HOLD, each=stream)
        sticks[0] = 1000
        holds_still(gs, 2.0, stream, HOLD_TOL_M)
        sticks[0] = 0
        gs.set_mode(*PX4_POSCTL, each=stream)

        n_texts = len(gs.statustexts)
        gs.conn.mav.manual_control_send(1, 30000, 0, 500, 0, 0)
        gs.wait_sim_time(0.3, stream)
        assert any("manual control refused: x 30000 outside [-1000, 1000]" in t for t in gs.statustexts[n_texts:])
        holds_still(gs, 1.0, stream, HOLD_TOL_M)  # nothing changed

        # down to the ground: below 0.5 m the throttle down lands; centred there, the landing stops and it holds
        sticks[2] = 0
        gs.wait_until(lambda: gs.position()[2] > -0.55, 20.0, "the descent to the ground", stream)
        sticks[2] = 500
        gs.wait_sim_time(2.0, stream)
        holds_still(gs, 2.0, stream, HOLD_TOL_M)  # (it brakes from the landing's descent, a little lower)
        assert gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
        sticks[2] = 0
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 20.0,
                      "landing on the throttle", stream)

        # armed again: the climb is the sticks' (the landing's descent limit did not outlive it)
        sticks[2] = 500
        stream.send()
        gs.arm()
        sticks[2] = 1000
        gs.wait_until(lambda: gs.position()[2] < -1.5, 10.0, "the second climb", stream)
        assert -gs.latest["LOCAL_POSITION_NED"].vz == pytest.approx(v_up, abs=0.2)
        sticks[2] = 500
        gs.wait_sim_time(3.0, stream)

        n_texts = len(gs.statustexts)  # no stream: lost after COM_RC_LOSS_T on both clocks
        gs.wait_until(lambda: any("manual control lost: holding position" in t for t in gs.statustexts[n_texts:]),
                      60.0, "the loss of the stick stream")
        gs.wait_until(lambda: gs.px4_mode == PX4_HOLD, 3.0, "Hold in the HEARTBEAT")
        assert gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
        assert sil.alive()


def send_override(gs: GroundStation, chans: list[int]) -> None:
    gs.conn.mav.rc_channels_override_send(1, 1, *chans, *([UINT16_MAX] * (18 - len(chans))))


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_rc_override_flies_loiter_the_ardupilot_way(airframe):
    """MAVProxy's `rc` in ArduCopter's LOITER: throttle above mid takes off, channel 2 low flies forward at its
    share of MPC_VEL_MANUAL, a pulse out of range is refused for its channel alone (which keeps its value), a
    reposition is flown, not overridden, BRAKE takes no sticks, a timed-out override centres the sticks and is
    forgotten (a later partial one does not bring its old channels back), throttle low lands and disarms."""
    with SilSession(speed="max", seed=62, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        pulses = [1500, 1500, 1500, 1500]
        stream = stick_stream(gs, lambda v: send_override(gs, v), pulses, rate_hz=1.0)  # MAVProxy's repeats
        gs.wait_until(lambda: gs.ready_to_arm, 30.0, "ready to arm", stream)
        v_manual = param_get(gs, "MPC_VEL_MANUAL")
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, ARDUPILOT_LOITER, 0) == ml.MAV_RESULT_ACCEPTED
        gs.arm()
        pulses[2] = 1800
        stream.send()
        gs.wait_until(lambda: gs.position()[2] < -2.0, 10.0, "the climb on channel 3", stream)
        pulses[2] = 1500
        stream.send()
        gs.wait_sim_time(3.0, stream)
        holds_still(gs, 2.0, stream, HOLD_TOL_M)
        assert gs.latest["HEARTBEAT"].custom_mode == ARDUPILOT_LOITER  # ArduCopter's number: a LOITER station

        pulses[1] = 1300  # pitch forward: (0.4 - 0.1) / 0.9 of full deflection
        stream.send()
        gs.wait_sim_time(3.0, stream)
        vx, vy = speed_xy(gs)
        assert vx == pytest.approx(v_manual / 3.0, abs=0.12) and abs(vy) < 0.1, (vx, vy)
        pulses[0], pulses[1] = 1600, 1500  # roll right a little, pitch centred
        stream.send()
        gs.wait_sim_time(3.0, stream)
        n_texts = len(gs.statustexts)
        pulses[0] = 9999  # refused: channel 1 keeps its 1600 (the vehicle still slides right, east)
        stream.send()
        gs.wait_sim_time(2.0, stream)
        assert any("RC override refused: channel 1 at 9999 us" in t for t in gs.statustexts[n_texts:])
        vx, vy = speed_xy(gs)
        assert vy == pytest.approx(v_manual / 9.0, abs=0.08) and abs(vx) < 0.08, (vx, vy)
        pulses[0] = 1500
        stream.send()
        gs.wait_sim_time(3.0, stream)

        # a reposition from the station is flown (its activity, not the sticks', owns the hold)
        here = gs.position()
        lat, lon, _ = local_to_global(DEFAULT_HOME, (here[0] + 2.0, here[1], 0.0))
        assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, math.nan,
                              round(lat * 1e7), round(lon * 1e7), -here[2]) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: math.dist(gs.position(), (here[0] + 2.0, here[1], here[2])) < 0.2, 20.0,
                      "the reposition", stream)
        gs.wait_sim_time(3.0, stream)
        # BRAKE (17) is a hold that takes no sticks; LOITER again takes them
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 17, 0) == ml.MAV_RESULT_ACCEPTED
        pulses[1] = 1000
        stream.send()
        holds_still(gs, 2.0, stream, HOLD_TOL_M)
        pulses[1] = 1500
        stream.send()
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, ARDUPILOT_LOITER, 0) == ml.MAV_RESULT_ACCEPTED

        n_texts = len(gs.statustexts)
        pulses[1] = 1300
        stream.send()
        gs.wait_sim_time(1.5, stream)
        gs.wait_until(lambda: any("RC override timed out: sticks centred" in t for t in gs.statustexts[n_texts:]),
                      60.0, "the override to time out")  # no repeats: RC_OVERRIDE_TIME on both clocks
        wait_stopped(gs, lambda: None, 0, 1.0)
        assert gs.latest["HEARTBEAT"].custom_mode == ARDUPILOT_LOITER
        send_override(gs, [UINT16_MAX, UINT16_MAX, 1500])  # throttle only: the old pitch is forgotten
        holds_still(gs, 2.0, lambda: send_override(gs, [UINT16_MAX, UINT16_MAX, 1500]), HOLD_TOL_M)

        pulses[1], pulses[2] = 1500, 1100
        stream.send()
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 40.0,
                      "landing on channel 3", stream)
        assert sil.alive()


@pytest.mark.parametrize("airframe", CIRCLE_AIRFRAMES)
def test_sticks_on_an_airframe_that_cannot_hover_change_nothing(airframe):
    """No hover, no stick mode: POSCTL and LOITER are refused with the reason, and sticks sent while it
    circles move nothing (it stays on its circle, at its altitude) and announce nothing."""
    with SilSession(speed="max", seed=63, airframe=airframe) as (sil, gs):
        ensure_airborne(gs)
        assert gs.px4_mode == PX4_ORBIT
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, *PX4_POSCTL) == ml.MAV_RESULT_DENIED
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, ARDUPILOT_LOITER, 0) == ml.MAV_RESULT_DENIED
        assert any("no hover" in t or "cannot hover" in t for t in gs.statustexts)
        gs.wait_sim_time(3.0)

        n_texts = len(gs.statustexts)
        sticks = stick_stream(gs, lambda v: gs.conn.mav.manual_control_send(1, *v, 0), [1000, 1000, 1000, 1000])
        rc = stick_stream(gs, lambda v: gs.conn.mav.rc_channels_override_send(1, 1, *v, *([UINT16_MAX] * 14)),
                          [2000, 1000, 2000, 2000])
        start = gs.position()
        moved = [0.0, 0.0]  # horizontally, vertically: full sticks flown would be 8 m and 6 m in 4 s

        def both() -> None:
            sticks()
            rc()
            p = gs.position()
            moved[0] = max(moved[0], math.dist(p[:2], start[:2]))
            moved[1] = max(moved[1], abs(p[2] - start[2]))

        gs.wait_sim_time(4.0, both)
        gs.wait_sim_time(4.0)  # and their loss
        # circling still (ArduCopter's CIRCLE in the HEARTBEAT: the refused LOITER taught the station's style)
        assert gs.latest["HEARTBEAT"].custom_mode == ARDUPILOT_CIRCLE and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
        assert moved[0] < 1.5 and moved[1] < 0.1, moved  # its circle's own motion: under 0.35 m/s
        assert not [t for t in gs.statustexts[n_texts:] if "manual" in t or "RC override" in t]
        assert sil.alive()
