"""Fly one scenario through tri-sil as an external ground station would, and report on it.

1. start tri-sil (lockstep) with the scenario's controller, observer and loop rate, and a tlog;
2. arm, take off to the paper's start point (ORIGIN_NED, 7 m up);
3. stream the reference (SET_POSITION_TARGET_LOCAL_NED with position, velocity, acceleration;
   SET_ATTITUDE_TARGET with attitude and body rates) at 50 Hz of vehicle time, in OFFBOARD;
4. switch the eq. (40) disturbance on and off at 25 s and 35 s with TRI_SIM_FAULT, sent to the
   autopilot like any other message (it forwards fault injection to the simulator);
5. land, then compute metrics.json and the figures from the tlog.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from gcs_tools.client import GroundStation, SetpointStream, euler_to_quat
from gcs_tools.flight import ensure_airborne, land
from gcs_tools.scenarios import figures, metrics
from gcs_tools.scenarios.definitions import DISTURBANCE_WINDOW_S, Scenario
from gcs_tools.scenarios.references import ORIGIN_NED, Reference
from gcs_tools.scenarios.result import PAPER_ESTIMATOR, RunResult
from gcs_tools.sil_session import SilSession
from gcs_tools.tlog import read_tlog
from mavlink_dialect import mavlink as ml

STREAM_HZ = 50.0
LEAD_IN_S = 0.5  # the reference starts this long after OFFBOARD is engaged


def body_rates(euler: tuple[float, float, float], euler_rate: tuple[float, float, float]) -> list[float]:
    """omega = W(eta)^-1 eta_dot (inverse of eq. 7)."""
    sf, cf = math.sin(euler[0]), math.cos(euler[0])
    st, ct = math.sin(euler[1]), math.cos(euler[1])
    dr, dp, dy = euler_rate
    return [dr - st * dy, cf * dp + sf * ct * dy, -sf * dp + cf * ct * dy]


def send_reference(gs: GroundStation, r: Reference) -> None:
    mask = 1024 | 2048  # yaw and yaw rate from the attitude target, not from here
    gs.conn.mav.set_position_target_local_ned_send(
        gs.time_boot_ms, 1, 1, 1, mask, *r.pos, *r.vel, *r.acc, 0.0, 0.0)
    w = body_rates(r.euler, r.euler_rate)
    q = euler_to_quat(*r.euler)
    gs.conn.mav.set_attitude_target_send(gs.time_boot_ms, 1, 1, 0b01000000, q, w[0], w[1], w[2], 0.0)


def send_disturbance(gs: GroundStation, on: bool, origin_sim_s: float) -> None:
    """TRI_SIM_FAULT: the profile's t = 0 is the scenario start, so eq. (40) runs on paper time."""
    for _ in range(3):  # UDP: repeat; the fault is idempotent
        gs.conn.mav.tri_sim_fault_send(1, 0, ml.TRI_FAULT_DISTURBANCE_PROFILE, 0, origin_sim_s, int(on))


def fly(sc: Scenario, out: Path, speed: str = "4", seed: int = 0, estimator: str = PAPER_ESTIMATOR) -> RunResult:
    out.mkdir(parents=True, exist_ok=True)
    tlog = out / "flight.tlog"
    args = ["--ndob", "on" if sc.ndob else "off", "--controller", sc.controller, "--loop-rate", str(sc.loop_rate_hz)]
    wall0 = time.monotonic()
    with open(out / "sil.log", "w") as log, SilSession(speed=speed, seed=seed, tlog=tlog, extra_args=args,
                                                        log=log, estimator=estimator) as (sil, gs):
        ensure_airborne(gs, -ORIGIN_NED[2])
        r0 = sc.reference(0.0)._replace(vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), euler_rate=(0.0, 0.0, 0.0))
        lead_in = SetpointStream(gs, lambda t: send_reference(gs, r0), STREAM_HZ)
        gs.wait_sim_time(0.2, lead_in)
        lead_in.send()  # one just before the switch, and the lead-in kept up while the ACK is awaited
        gs.set_mode(6, 0, each=lead_in)
        t0 = gs.t + LEAD_IN_S
        gs.wait_until(lambda: gs.t >= t0, 5.0, "the scenario start", lead_in)
        state = {"dist_on": False, "dist_off": False}
        reference = SetpointStream(gs, lambda t_gs: send_reference(gs, sc.reference(max(t_gs - t0, 0.0))), STREAM_HZ)

        def stream() -> None:
            t = gs.t - t0
            reference()
            if sc.disturbance and not state["dist_on"] and t >= DISTURBANCE_WINDOW_S[0]:
                state["dist_on"] = True
                send_disturbance(gs, True, t0)
            if sc.disturbance and not state["dist_off"] and t >= DISTURBANCE_WINDOW_S[1]:
                state["dist_off"] = True
                send_disturbance(gs, False, t0)

        gs.wait_until(lambda: gs.t - t0 >= sc.duration_s, sc.duration_s + 10.0, f"{sc.name} to finish", stream)
        gs.set_mode(4, 3)  # hold, then land
        land(gs, timeout_s=60.0)
        sim_s = gs.t
    wall_s = time.monotonic() - wall0
    m = evaluate(sc, tlog, t0)
    m.update({"scenario": sc.name, "title": sc.title, "controller": sc.controller, "ndob": sc.ndob,
              "loop_rate_hz": sc.loop_rate_hz, "seed": seed, "speed": speed, "t0_sim_s": t0,
              "origin_ned_m": list(ORIGIN_NED), "disturbance_window_s": list(DISTURBANCE_WINDOW_S) if sc.disturbance
              else None, "sim_seconds": sim_s, "wall_seconds": wall_s, "paper_claim": sc.paper_claim})
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    samples = read_tlog(tlog)
    figures.draw_all(samples, out, sc.title, t0, sc.reference, DISTURBANCE_WINDOW_S if sc.disturbance else None,
                     sc.duration_s)
    return RunResult(sc.name, out, m)


def evaluate(sc: Scenario, tlog: Path, t0: float) -> dict[str, Any]:
    samples = read_tlog(tlog)
    pos = [(t - t0, (m.x, m.y, m.z)) for t, m in samples["LOCAL_POSITION_NED"]]
    att = [(t - t0, (m.roll, m.pitch, m.yaw)) for t, m in samples["ATTITUDE"]]
    sat = [(t - t0, int(m.saturated)) for t, m in samples["TRI_ALLOCATION_STATUS"]]
    window = DISTURBANCE_WINDOW_S if sc.disturbance else None
    return dict(metrics.compute(sc.reference, sc.duration_s, window, pos, att, sat))
