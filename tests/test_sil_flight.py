"""SIL with real processes and real UDP: a pymavlink ground station flies tri-sil.

The vehicle clock is sim time; every wait below is in vehicle seconds (see GroundStation).
"""

import math
import socket

import pytest
from airframe_sets import ALL_AIRFRAMES, HOVER_AIRFRAMES, NDOB_AIRFRAMES

from gcs_tools.client import PX4_HOLD, PX4_OFFBOARD, GroundStation, SetpointStream
from gcs_tools.flight import ensure_airborne, errors, goto, land
from gcs_tools.recorder import FlightRecord
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

# These flights check the controllers' precision (issue 2's 5 cm / 0.02 rad, the NDOB, bad input
# changing nothing, bit-identical telemetry aligned on the wall-clock take-off) on a perfect state,
# as the papers assume full-state feedback. The same flights on the EKF: tests/test_sil_estimator.py.
TRUTH = "ground_truth"

TARGET = (1.0, 1.0, -3.0)
ATTITUDE = (0.2, 0.1, 0.3)
SPEED = "4"  # lockstep at 4x wall time: fast, yet the client's 20 Hz stream never starves


def hold_and_measure(gs: GroundStation, seconds: float, each=None) -> tuple[float, float]:
    """Keep streaming the target for `seconds` and return the worst errors seen."""
    stream = gs.offboard_stream(lambda t: (TARGET, ATTITUDE))
    worst = [0.0, 0.0]

    def tick():
        stream()
        if each is not None:
            each()
        e_pos, e_att = errors(gs, TARGET, ATTITUDE)
        worst[0] = max(worst[0], e_pos)
        worst[1] = max(worst[1], e_att)

    gs.wait_sim_time(seconds, tick)
    return worst[0], worst[1]


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_offboard_position_and_attitude_then_land(tmp_path, airframe):
    with SilSession(speed=SPEED, seed=3, airframe=airframe, tlog=tmp_path / "flight.tlog",
                    estimator=TRUTH) as (sil, gs):
        ensure_airborne(gs, 3.0)
        assert gs.px4_mode == PX4_HOLD
        goto(gs, TARGET, ATTITUDE, timeout_s=40)
        e_pos, e_att = hold_and_measure(gs, 5.0)
        assert e_pos < 0.05 and e_att < 0.02, (e_pos, e_att)
        sat = gs.latest["TRI_ALLOCATION_STATUS"]
        assert sat.feasible == 1
        land(gs)
        assert gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND and not gs.armed
        assert sil.alive()
    assert (tmp_path / "flight.tlog").stat().st_size > 10_000


VELOCITY_ONLY = 0b1100_0000_0111 | 0b1_1100_0000  # SET_POSITION_TARGET type mask: position, acceleration, yaw ignored


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_offboard_on_the_ground_takes_off_only_when_a_setpoint_asks_up(airframe):
    """MAVSDK's offboard examples: arm on the ground, start offboard with a setpoint, climb by velocity. As
    PX4's take-off trigger in offboard (a setpoint above the vehicle, or a velocity or acceleration up), a level
    one leaves the vehicle on the ground: a 1 m/s north setpoint slid it 5 m over the ground, reported in the air."""
    with SilSession(speed=SPEED, seed=5, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        gs.arm()
        x0, y0, _ = gs.position()
        velocity = [(1.0, 0.0, 0.0)]

        def send(t: float) -> None:
            gs.conn.mav.set_position_target_local_ned_send(gs.time_boot_ms, gs.target_system, gs.target_component,
                                                           ml.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY, 0, 0, 0,
                                                           *velocity[0], 0, 0, 0, 0, 0)

        stream = SetpointStream(gs, send, 20.0)
        gs.wait_sim_time(0.3, stream)
        gs.enter_offboard(stream)
        gs.wait_sim_time(3.0, stream)
        assert gs.px4_mode == PX4_OFFBOARD and gs.armed
        assert gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND
        assert math.hypot(gs.position()[0] - x0, gs.position()[1] - y0) < 0.05
        velocity[0] = (0.0, 0.0, -1.0)
        gs.wait_until(lambda: gs.position()[2] < -2.0, 10.0, "the climb by velocity", stream)
        assert gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
        assert math.hypot(gs.position()[0] - x0, gs.position()[1] - y0) < 0.1
        velocity[0] = (0.0, 0.0, 0.0)
        gs.wait_sim_time(1.0, stream)
        land(gs)
        assert sil.alive()


@pytest.mark.parametrize("airframe", NDOB_AIRFRAMES)
def test_disturbance_rejected_with_ndob(airframe):
    """Eq. (40) on from t = 0 of the sim (windows are in sim time); the NDOB must hold the pose."""
    args = ["--disturbance-window", "0", "1000", "--ndob", "on"]
    with SilSession(speed=SPEED, seed=4, airframe=airframe, extra_args=args, estimator=TRUTH) as (sil, gs):
        ensure_airborne(gs, 3.0)
        goto(gs, TARGET, ATTITUDE, timeout_s=40)
        status = gs.latest.get("TRI_SIM_STATUS")
        assert status is not None and status.disturbance_active == 1
        d_hat = gs.latest["TRI_DISTURBANCE_ESTIMATE"].d
        assert abs(d_hat[3] - 1.7) < 0.1 and abs(d_hat[4] - 2.5) < 0.1, d_hat  # constant parts of eq. 40
        e_pos, e_att = hold_and_measure(gs, 5.0)
        assert e_pos < 0.05 and e_att < 0.02, (e_pos, e_att)
        land(gs)


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_garbage_and_nan_setpoints_change_nothing(airframe):
    with SilSession(speed=SPEED, seed=5, airframe=airframe, estimator=TRUTH) as (sil, gs):
        ensure_airborne(gs, 3.0)
        goto(gs, TARGET, ATTITUDE, timeout_s=40)
        # garbage datagrams to the autopilot's port, from another socket
        ap_addr = next(iter(gs.conn.clients))  # pymavlink udpin learns the autopilot address
        junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rejected_before = gs.latest["SYS_STATUS"].errors_count1
        bad_before = gs.latest["SYS_STATUS"].errors_comm
        gs.statustexts.clear()
        sent = {"n": 0}

        def attack():
            if sent["n"] < 200:
                sent["n"] += 1
                junk.sendto(bytes([0xFD, 9, 0, 0, 0, 1, 1, 84, 0, 0]) + b"\x00" * 7 + b"\xff\xff", ap_addr)
                junk.sendto(b"\x55" * 40, ap_addr)
                # NaN setpoints through the real client
                gs.send_position_target((math.nan, 1.0, -3.0))
                gs.conn.mav.set_attitude_target_send(0, 1, 1, 0b01000111, [math.nan, 0, 0, 0], 0, 0, 0, 0)
                gs.send_position_target((1.0, 1.0, 1e9))

        try:
            e_pos, e_att = hold_and_measure(gs, 5.0, attack)
        finally:
            junk.close()
        assert e_pos < 0.05 and e_att < 0.02
        gs.wait_sim_time(1.5)
        status = gs.latest["SYS_STATUS"]
        assert status.errors_count1 - rejected_before >= 400  # every bad setpoint counted
        assert status.errors_comm > bad_before  # malformed frames counted
        assert any("refused" in s for s in gs.statustexts)
        assert sil.alive()
        land(gs)


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_commands_in_wrong_state_are_refused(airframe):
    with SilSession(speed=SPEED, seed=6, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10, "telemetry")
        assert gs.command(ml.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 3.0) \
            == ml.MAV_RESULT_TEMPORARILY_REJECTED  # not armed
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 6, 0) == ml.MAV_RESULT_DENIED  # no setpoints yet
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 1, 0) == ml.MAV_RESULT_DENIED  # MANUAL: no such mode here
        assert gs.command(ml.MAV_CMD_DO_MOTOR_TEST, 1) == ml.MAV_RESULT_UNSUPPORTED
        assert gs.command(ml.MAV_CMD_DO_FENCE_ENABLE, 3) == ml.MAV_RESULT_DENIED  # 0 or 1 only
        assert gs.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 7) == ml.MAV_RESULT_DENIED
        assert any("arm first" in s for s in gs.statustexts)
        assert not gs.armed and sil.alive()


def sample_trajectory(seed: int, airframe: str) -> tuple[float, dict[int, tuple]]:
    """Take off and hold; per-tick (position, attitude) keyed by vehicle time in ms, and the
    time of the first sample that left the ground."""
    rec = FlightRecord()
    with SilSession(speed=SPEED, seed=seed, airframe=airframe, estimator=TRUTH) as (sil, gs):
        gs.listeners.append(rec.on_message)
        gs.wait_heartbeat()
        for name in ("LOCAL_POSITION_NED", "ATTITUDE"):  # every tick, so samples line up exactly
            msg_id = getattr(ml, f"MAVLINK_MSG_ID_{name}")
            assert gs.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 4000) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10, "telemetry")
        ensure_airborne(gs, 2.0)
        gs.wait_sim_time(3.0)
    rest_z = rec.pos[0][2]
    t_off = next(t for t, p in zip(rec.t_pos, rec.pos, strict=True) if p[2] < rest_z - 1e-6)
    atts = {round(t * 1000): a for t, a in zip(rec.t_att, rec.att, strict=True)}
    samples = {round(t * 1000): (p, atts.get(round(t * 1000)))
               for t, p in zip(rec.t_pos, rec.pos, strict=True) if t >= t_off}
    return t_off, samples


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_same_seed_gives_identical_telemetry(airframe):
    """Lockstep is deterministic: with one seed the flight is bit-identical.

    A wall-clock client cannot put its commands on the same tick twice, so the runs are
    compared from the take-off on (before it the vehicle rests, armed, with motors stopped:
    the same state whatever the delay). UDP on loopback may drop a sample under load, so the
    comparison is over the samples both runs received, aligned on the take-off tick.
    """
    t_a, a = sample_trajectory(11, airframe)
    t_b, b = sample_trajectory(11, airframe)
    base = round((t_b - t_a) * 1000)

    def matches(shift_ms: int) -> int:
        return sum(1 for k, v in a.items() if b.get(k + shift_ms) == v)

    # a dropped first sample would misplace the take-off by a tick: try the neighbours too
    shift = max((base + 4 * j for j in range(-3, 4)), key=matches)
    common = [k for k in a if k + shift in b]
    assert len(common) > 1000  # over 4 s of per-tick samples in both runs
    assert all(a[k] == b[k + shift] for k in common)
