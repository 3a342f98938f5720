"""The sim loop in-process, with a fake clock and an in-memory autopilot: pacing and ordering."""

from __future__ import annotations

import gc
from typing import Any

import pytest

from airframes import load_airframe
from mavlink_dialect import mavlink, new_mav
from simulator.lockstep import SimLoop, timing_from_airframe
from simulator.sim_link import SimLink
from simulator.vehicle import Vehicle

AF = load_airframe("tilt_tri_2dof")


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += s


class EchoAutopilot:
    """A transport whose peer answers every HIL_SENSOR at once with fixed controls."""

    description = "memory"
    connected = True

    def __init__(self, clock: FakeClock, controls: list[float]) -> None:
        self.clock = clock
        self.controls = controls
        self.mav = new_mav(1, 1)
        self.sent: list[tuple[float, list[Any]]] = []  # (fake wall time, messages)
        self.extra: dict[int, Any] = {}  # time_usec -> a message sent along with that answer
        self._out = b""

    def wait_for_peer(self, timeout_s: float) -> bool:
        return True

    def send(self, data: bytes) -> bool:
        msgs = self.mav.parse_buffer(data) or []
        self.sent.append((self.clock(), msgs))
        for m in msgs:
            if m.get_type() == "HIL_SENSOR":
                reply = mavlink.MAVLink_hil_actuator_controls_message(m.time_usec, self.controls, 128, 1)
                self._out += reply.pack(self.mav)
                if m.time_usec in self.extra:
                    self._out += self.extra[m.time_usec].pack(self.mav)
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        out, self._out = self._out, b""
        if not out:
            self.clock.sleep(timeout_s)
        return out

    def close(self) -> None:
        pass


def _loop(speed: float | None, duration_s: float, controls: list[float] | None = None) -> tuple[SimLoop, Any]:
    clock = FakeClock()
    peer = EchoAutopilot(clock, controls or [0.0] * 16)
    loop = SimLoop(Vehicle(AF), SimLink(peer), speed=speed, duration_s=duration_s, clock=clock, sleep=clock.sleep)
    return loop, peer


def test_timing_from_airframe() -> None:
    assert timing_from_airframe(250, 1000) == (4000, 4, 0.001)
    with pytest.raises(ValueError, match="integer multiple"):
        timing_from_airframe(250, 1100)
    with pytest.raises(ValueError, match="whole number"):
        timing_from_airframe(300, 1200)


@pytest.mark.parametrize("speed", [1.0, 2.5, 10.0])
def test_pacing_sends_period_k_at_wall_start_plus_sim_time_over_speed(speed: float) -> None:
    loop, peer = _loop(speed, 0.4)
    loop.run()
    assert loop.stats.periods == 100 and loop.t_us == 400_000
    start = peer.sent[0][0]
    for k, (wall, msgs) in enumerate(peer.sent):
        assert msgs[-1].get_type() == "HIL_SENSOR" and msgs[-1].time_usec == 4000 * k
        assert wall == pytest.approx(start + k * 0.004 / speed, abs=1e-9)  # fake clock: no drift


def test_speed_max_does_not_sleep() -> None:
    loop, peer = _loop(None, 0.2)
    loop.run()
    assert loop.stats.periods == 50
    assert {wall for wall, _ in peer.sent} == {peer.sent[0][0]}
    # the loop froze start-up's objects while it ran (mavlink_dialect/realtime.py), and nothing after it
    assert gc.get_freeze_count() == 0


def test_hover_command_lifts_off() -> None:
    hover_u = 0.75  # above m g / 3 per arm
    loop, peer = _loop(None, 1.0, [hover_u] * 3 + [0.0] * 13)
    loop.run()
    assert not loop.vehicle.ground.on_ground
    assert loop.vehicle.body.pz < -0.2
    assert loop.stats.stale_actuator_frames == 0


def _status(peer: EchoAutopilot, t_us: int) -> Any:
    msgs = next(msgs for _, msgs in peer.sent if msgs[0].time_usec == t_us)
    return next(m for m in msgs if m.get_type() == "TRI_SIM_STATUS")


def test_fault_lands_at_the_next_period_boundary() -> None:
    loop, peer = _loop(None, 0.3)
    fault = mavlink.MAVLink_tri_sim_fault_message(1, 25, mavlink.TRI_FAULT_MOTOR_EFFICIENCY, 2, 0.5, 1)
    bad = mavlink.MAVLink_tri_sim_fault_message(1, 25, mavlink.TRI_FAULT_SERVO_STUCK, 0, 0.0, 1)  # ch 0: a motor
    peer.extra[24 * 4000] = fault  # arrives with the answer to period 24
    peer.extra[30 * 4000] = bad
    loop.run()
    assert _status(peer, 0).faults_active == 0
    assert _status(peer, 25 * 4000).faults_active == 1 << mavlink.TRI_FAULT_MOTOR_EFFICIENCY
    assert loop.vehicle.motors.efficiency == [1.0, 1.0, 0.5]
    assert loop.stats.faults_applied == 1 and loop.stats.faults_rejected == 1
