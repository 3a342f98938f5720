"""Paper 001's Fig. 7-8 case through the SIL stack: hover at 5 m, level, from an offset pose.

The paper starts its simulation at "a non-zero initial position and attitude" it does not give;
ours is INITIAL_POS_NED / INITIAL_EULER below (1.1 m and 0.2 rad from the target). The run:

1. tri-sil with the paper-001 airframe (feedback linearization + H-infinity loop shaping, no disturbance
   observer, as in the paper), a tlog;
2. arm, take off, fly offboard to the initial pose and hold it for HOLD_S (the vehicle holds an
   attitude at a position: it is fully actuated);
3. at scenario t = 0 command the target, (0, 0, -5) NED level, by SET_POSITION_TARGET_LOCAL_NED and
   SET_ATTITUDE_TARGET streamed at 20 Hz as any ground station would, for DURATION_S;
4. land; metrics.json and the figures come from the tlog (and HINF_EPS_MAX / HINF_MARGIN read over
   the parameter protocol).
Settling: from t = 0 until the position error stays below 5 cm and the attitude error (largest Euler
angle error) below 0.02 rad. The step passes through the autopilot's reference model, as every step
setpoint does; the loop's own step response (without it) is in the README beside it.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from airframes import load_airframe
from gcs_tools.flight import angle_error, ensure_airborne, goto, land
from gcs_tools.params_client import param_get
from gcs_tools.scenarios.result import PAPER_ESTIMATOR, RunResult
from gcs_tools.sil_session import SilSession
from gcs_tools.tlog import read_tlog

AIRFRAME = "tilt_tri_1dof"
INITIAL_POS_NED = (0.6, -0.5, -4.2)
INITIAL_EULER = (0.15, -0.1, 0.2)
TARGET_POS_NED = (0.0, 0.0, -5.0)
TARGET_EULER = (0.0, 0.0, 0.0)
HOLD_S = 2.0
DURATION_S = 10.0
POS_TOL_M = 0.05
ATT_TOL_RAD = 0.02
TITLE = "Paper 001: hover at 5 m, level, from an offset pose (H-infinity loop shaping)"
PAPER_CLAIM = "settles in about 3 s; motors within 12000 rpm, servos within +-90 deg; margin 0.51"


def settling_time(pos: list[tuple[float, tuple[float, float, float]]],
                  att: list[tuple[float, tuple[float, float, float]]]) -> float:
    """First t >= 0 after which every sample is inside both tolerances (nan if never)."""
    bad = [t for t, p in pos if t >= 0.0 and math.dist(p, TARGET_POS_NED) >= POS_TOL_M]
    bad += [t for t, a in att if t >= 0.0 and max(abs(angle_error(x, y)) for x, y in zip(a, TARGET_EULER,
                                                                                          strict=True)) >= ATT_TOL_RAD]
    last = max(bad, default=0.0)
    inside = [t for t, _ in pos if t > last]
    return last if inside else math.nan


def evaluate(tlog: Path, t0: float) -> dict[str, Any]:
    af = load_airframe(AIRFRAME)
    s = read_tlog(tlog)
    pos = [(t - t0, (m.x, m.y, m.z)) for t, m in s["LOCAL_POSITION_NED"]]
    att = [(t - t0, (m.roll, m.pitch, m.yaw)) for t, m in s["ATTITUDE"]]
    act = [(t - t0, m) for t, m in s["TRI_ACTUATOR_STATE"] if t - t0 >= -HOLD_S]
    sat = [int(m.saturated) for t, m in s["TRI_ALLOCATION_STATUS"] if 0.0 <= t - t0 <= DURATION_S]
    rpm = [abs(w) * 60.0 / (2 * math.pi) for _, m in act for w in m.rotor_speed if math.isfinite(w)]
    tilt = [abs(math.degrees(a)) for _, m in act for a in m.tilt_a if math.isfinite(a)]
    window = [(t, p) for t, p in pos if DURATION_S - 2.0 <= t <= DURATION_S]
    in_run = ([x for x in pos if x[0] <= DURATION_S], [x for x in att if x[0] <= DURATION_S])
    return {
        "settling_time_s": settling_time(*in_run),
        "max_motor_rpm": max(rpm, default=math.nan),
        "rpm_limit": af.motor.max_speed_rad_s * 60.0 / (2 * math.pi),
        "max_abs_tilt_deg": max(tilt, default=math.nan),
        "tilt_limit_deg": math.degrees(af.servo.max_rad) if af.servo else math.nan,
        "saturated_fraction": sum(1 for m in sat if m) / len(sat) if sat else math.nan,
        "final_pos_err_m": max((math.dist(p, TARGET_POS_NED) for _, p in window), default=math.nan),
        "initial_pos_err_m": math.dist(INITIAL_POS_NED, TARGET_POS_NED),
        "initial_att_err_rad": max(abs(a) for a in INITIAL_EULER),
    }


def fly(out: Path, speed: str = "4", seed: int = 0, estimator: str = PAPER_ESTIMATOR) -> RunResult:
    out.mkdir(parents=True, exist_ok=True)
    tlog = out / "flight.tlog"
    wall0 = time.monotonic()
    with open(out / "sil.log", "w") as log, SilSession(speed=speed, seed=seed, airframe=AIRFRAME, tlog=tlog,
                                                        extra_args=["--ndob", "off"], log=log,
                                                        estimator=estimator) as (sil, gs):
        gs.wait_heartbeat()
        eps_max = param_get(gs, "HINF_EPS_MAX")
        margin = param_get(gs, "HINF_MARGIN")
        ensure_airborne(gs, -INITIAL_POS_NED[2])
        goto(gs, INITIAL_POS_NED, INITIAL_EULER, timeout_s=40.0)
        stream = gs.offboard_stream(lambda t: (INITIAL_POS_NED, INITIAL_EULER))
        gs.wait_sim_time(HOLD_S, stream)
        t0 = gs.t
        step = gs.offboard_stream(lambda t: (TARGET_POS_NED, TARGET_EULER))
        gs.wait_until(lambda: gs.t - t0 >= DURATION_S, DURATION_S + 10.0, "the hover to finish", step)
        land(gs, timeout_s=60.0)
        sim_s = gs.t
    m = evaluate(tlog, t0)
    m.update({"scenario": "p001-hover", "title": TITLE, "airframe": AIRFRAME, "eps_max": eps_max,
              "stability_margin": margin, "t0_sim_s": t0, "initial_pos_ned_m": list(INITIAL_POS_NED),
              "initial_euler_rad": list(INITIAL_EULER), "target_pos_ned_m": list(TARGET_POS_NED),
              "seed": seed, "speed": speed, "sim_seconds": sim_s, "wall_seconds": time.monotonic() - wall0,
              "paper_claim": PAPER_CLAIM})
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    draw(out, t0)
    return RunResult("p001-hover", out, m)


def draw(out: Path, t0: float) -> list[Path]:
    from gcs_tools.scenarios import p001_figures

    return p001_figures.draw_all(read_tlog(out / "flight.tlog"), out, t0)
