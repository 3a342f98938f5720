"""SIL with real processes and real UDP: the failsafes of autopilot/failsafes.py as a ground station sees them.

* Ground-station link loss on every airframe: our pymavlink ground station sends HEARTBEAT (MAV_TYPE_GCS)
  at 1 Hz of vehicle time (GroundStation sends none by itself), flies normally (paper 000/001: a tilted
  hold; paper 002: its circle), falls silent: the return (NAV_DLL_ACT 2, the airframes' default) starts
  within COM_DL_LOSS_T (on both clocks: vehicle and wall) + one heartbeat period; heartbeats resume:
  "regained", still returning; it lands.
  The crash check is on all along and must never fire in this normal flight.
* A dead motor (TRI_FAULT_MOTOR_EFFICIENCY 0) in flight, on every airframe: the vehicle must not lie on the
  ground armed and IN_AIR. Without a health monitor the crash check (stuck at the ground, below its
  reference) disarms it; with one (autopilot/health/), the uncontrollable verdict lands it and ground
  contact disarms it. Either way: disarmed, ON_GROUND, an EMERGENCY STATUSTEXT that says why.

Every wait is on the vehicle's clock (sim time); wall-clock limits only guard a dead link.
"""

from __future__ import annotations

import time
from typing import Any

import pytest
from airframe_sets import ALL_AIRFRAMES

from airframes import load_airframe
from gcs_tools.client import PX4_HOLD, GroundStation
from gcs_tools.flight import ensure_airborne, goto
from gcs_tools.params_client import param_set
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

PX4_RTL = (4, 5)
HEARTBEAT_PERIOD_S = 1.0
LOSS_TIMEOUT_S = 3.0  # COM_DL_LOSS_T for these tests (the airframes' 10 s would cost 10 s of wall time each)
CRASH_TIME_S = 2.0  # FS_CRASH_T
BOUNCE_S = 0.5  # the rotors may lift it off once more after it first hits the ground
REST_Z = -0.10


class GcsHeartbeats:
    """Our HEARTBEAT as a ground station's, every HEARTBEAT_PERIOD_S of vehicle time, sent from the receive
    loop (every wait pumps it) while `on`."""

    def __init__(self, gs: GroundStation) -> None:
        self.gs = gs
        self.on = True
        self.next_t = -1.0
        self.last_sent_t = float("nan")
        self.last_sent_wall = float("nan")
        gs.listeners.append(self._on_message)

    def _on_message(self, msg: Any) -> None:
        gs = self.gs
        if self.on and gs.t >= self.next_t:
            self.next_t = gs.t + HEARTBEAT_PERIOD_S
            gs.conn.mav.heartbeat_send(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, ml.MAV_STATE_ACTIVE)
            self.last_sent_t = gs.t
            self.last_sent_wall = time.monotonic()


class Severities:
    """Severity of each STATUSTEXT whose (first chunk's) text holds one of the words."""

    def __init__(self, gs: GroundStation, *words: str) -> None:
        self.words = words
        self.seen: list[tuple[int, str]] = []
        gs.listeners.append(self._on_message)

    def _on_message(self, msg: Any) -> None:
        if msg.get_type() == "STATUSTEXT" and any(w in msg.text for w in self.words):
            self.seen.append((int(msg.severity), msg.text))


def wait_text(gs: GroundStation, words: str, sim_timeout_s: float) -> float:
    """Vehicle time at which a STATUSTEXT holding `words` has arrived."""
    gs.wait_until(lambda: any(words in s for s in gs.statustexts), sim_timeout_s, f"STATUSTEXT '{words}'")
    return gs.t


def fast_telemetry(gs: GroundStation) -> None:
    for name in ("LOCAL_POSITION_NED", "EXTENDED_SYS_STATE"):  # 50 Hz: the timings below to 20 ms
        msg_id = getattr(ml, f"MAVLINK_MSG_ID_{name}")
        assert gs.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 20000) == ml.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_link_loss_returns_home_regained_is_announced_and_no_crash_in_normal_flight(airframe):
    caps = load_airframe(airframe).capabilities
    with SilSession(speed="max", seed=31, airframe=airframe) as (sil, gs):
        heartbeats = GcsHeartbeats(gs)
        crash = Severities(gs, "crash")
        gs.wait_heartbeat()
        assert param_set(gs, "COM_DL_LOSS_T", LOSS_TIMEOUT_S) == pytest.approx(LOSS_TIMEOUT_S)
        ensure_airborne(gs, 3.0)
        if caps.independent_attitude:  # paper 000's tilted hold, then hold there (AUTO.LOITER keeps it)
            goto(gs, (1.0, 1.0, -3.0), (0.3, 0.0, 0.4), timeout_s=40)
            gs.set_mode(*PX4_HOLD)
            gs.wait_sim_time(5.0)
        else:  # circle motion: the body spins about the vertical, its attitude has no setpoint
            gs.wait_sim_time(15.0)
        assert gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR

        heartbeats.on = False
        last, last_wall = heartbeats.last_sent_t, heartbeats.last_sent_wall
        # lost once COM_DL_LOSS_T has passed on both clocks: at --speed max the wall clock is the later one
        lost = wait_text(gs, "ground-station link lost", 100 * LOSS_TIMEOUT_S)
        lost_v, lost_w = lost - last, time.monotonic() - last_wall
        print(f"{airframe}: link loss announced {lost_v:.2f} s of vehicle time, {lost_w:.2f} s of wall time after "
              "the last heartbeat")
        assert lost_v >= LOSS_TIMEOUT_S - 0.1 and lost_w >= LOSS_TIMEOUT_S - 0.1  # neither clock early
        assert min(lost_v, lost_w) <= LOSS_TIMEOUT_S + HEARTBEAT_PERIOD_S  # and no later than the later one
        assert any("returning home" in s for s in gs.statustexts if "link lost" in s)
        gs.wait_until(lambda: gs.px4_mode == PX4_RTL, 2.0, "AUTO.RTL in HEARTBEAT")

        gs.wait_sim_time(2.0)
        heartbeats.on = True
        wait_text(gs, "ground-station link regained", 3.0)
        gs.wait_sim_time(1.5)
        assert gs.px4_mode == PX4_RTL  # as PX4: the vehicle stays in the failsafe mode

        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0,
                      "the return's landing and disarm")
        assert abs(gs.position()[0]) < 0.8 and abs(gs.position()[1]) < 0.8  # home
        assert not crash.seen, crash.seen
        assert sil.alive()


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_dead_motor_in_flight_ends_disarmed_on_the_ground(airframe):
    with SilSession(speed="max", seed=32, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        fast_telemetry(gs)
        why = Severities(gs, "crash detected", "uncontrollable")
        ensure_airborne(gs, 3.0)
        gs.wait_sim_time(2.0)
        times: dict[str, float] = {}

        def watch() -> None:
            if "contact" not in times and gs.position()[2] >= REST_Z - 0.02:
                times["contact"] = gs.t
            if "disarmed" not in times and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND:
                times["disarmed"] = gs.t
            if "uncontrollable" not in times and any("uncontrollable" in s for s in gs.statustexts):
                times["uncontrollable"] = gs.t

        t_fault = gs.t
        gs.conn.mav.tri_sim_fault_send(1, 0, ml.TRI_FAULT_MOTOR_EFFICIENCY, 0, 0.0, 1)
        gs.wait_until(lambda: "disarmed" in times, 10.0, "disarmed on the ground", watch)
        gs.wait_sim_time(1.5, watch)  # the 1 Hz HEARTBEAT catches up; contact may come just after the disarm
        print(f"{airframe}: " + ", ".join(f"{k} {v - t_fault:.2f} s" for k, v in times.items()) + f" after the fault;"
              f" {[text for _, text in why.seen]}")
        assert not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND
        assert why.seen and all(sev == ml.MAV_SEVERITY_EMERGENCY for sev, _ in why.seen)
        # FS_CRASH_T after it comes to rest; a bounce after the first contact restarts the count
        assert "contact" in times and times["disarmed"] - times["contact"] <= CRASH_TIME_S + BOUNCE_S
        if "uncontrollable" in times:  # a health monitor is flying (issue 9's target: detect within 0.5 s)
            assert times["uncontrollable"] - t_fault <= 0.5 + 0.1
            # ground contact disarms at once (within 0.15 m of the ground: it may precede resting height)
            assert times["disarmed"] - times["contact"] <= 0.1
        # nothing arms it again by itself
        gs.wait_sim_time(3.0)
        assert not gs.armed and sil.alive()
