"""Paper 002's simulation (Table IV, Figs. 8-15) through the SIL stack: circle motion, r = 0.5 m.

Table IV's centre (0, 0) and z_r = 0 are mapped to the take-off point and 3 m above the ground
(NED z = -3). The run, as a ground station flies it:

1. tri-sil with the paper-002 airframe and a tlog;
2. arm and NAV_TAKEOFF to 3 m: the vehicle climbs (the body spinning at its natural rate), holds
   for 5 s while the spin settles, then circles about the take-off point (its ORBIT);
3. scenario t = 0 is the circle's start, as the paper's t = 0 (first TRI_CIRCLE_STATUS with a
   circle): the 1st step alone for 5 s, then the 2nd step (Table IV); DURATION_S of circle motion;
4. land (a shrinking circle); metrics.json and the figures come from the tlog.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from airframes import load_airframe
from gcs_tools.flight import land
from gcs_tools.scenarios.result import PAPER_ESTIMATOR, RunResult
from gcs_tools.sil_session import SilSession
from gcs_tools.tlog import read_tlog

AIRFRAME = "skew_tri_3in"
ALTITUDE_M = 3.0
DURATION_S = 90.0
FIRST_STEP_S = 5.0
TITLE = "Paper 002: circle motion by discrete output zeroing, r = 0.5 m (Table IV)"
PAPER_CLAIM = "linear subsystem settled within 5 s (h -> 0), then e = Psi - Theta -> 0"


def _circle(gs: Any) -> bool:
    c = gs.latest.get("TRI_CIRCLE_STATUS")
    return c is not None and c.step >= 1 and math.isfinite(c.radius)


def evaluate(tlog: Path, t0: float) -> dict[str, Any]:
    af = load_airframe(AIRFRAME)
    s = read_tlog(tlog)
    circle = [(t - t0, m) for t, m in s["TRI_CIRCLE_STATUS"] if 0.0 <= t - t0 <= DURATION_S]
    att = [(t - t0, m) for t, m in s["ATTITUDE"] if 0.0 <= t - t0 <= DURATION_S]
    act = [(t - t0, m) for t, m in s["TRI_ACTUATOR_STATE"] if 0.0 <= t - t0 <= DURATION_S]
    h_after = [max(abs(x) for x in m.h) for t, m in circle if t >= FIRST_STEP_S]
    e_last = [abs(m.e) for t, m in circle if t >= DURATION_S - 10.0]
    late_bad = [t for t, m in circle if abs(m.e) >= 0.05]
    rates = [m.theta_d_dot for t, m in circle if t >= FIRST_STEP_S]
    return {
        "h_max_after_5s_m": max(h_after, default=math.nan),
        "e_abs_last10s_rad": max(e_last, default=math.nan),
        "e_below_0.05_from_s": max(late_bad, default=0.0),
        "max_abs_torque_Nm": max((abs(u) for _, m in act for u in m.motor_torque_cmd), default=math.nan),
        "torque_limit_Nm": af.motor.max_torque_nm,
        "max_tilt_deviation_rad": max((max(abs(m.roll), abs(m.pitch)) for _, m in att), default=math.nan),
        "mean_revolution_rate_rad_s": sum(rates) / len(rates) if rates else math.nan,
        "min_rotor_speed_rad_s": min((abs(w) for _, m in act for w in m.rotor_speed), default=math.nan),
    }


def fly(out: Path, speed: str = "max", seed: int = 0, estimator: str = PAPER_ESTIMATOR) -> RunResult:
    out.mkdir(parents=True, exist_ok=True)
    tlog = out / "flight.tlog"
    wall0 = time.monotonic()
    with open(out / "sil.log", "w") as log, SilSession(speed=speed, seed=seed, airframe=AIRFRAME, tlog=tlog,
                                                        log=log, estimator=estimator) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        gs.arm()
        gs.takeoff(ALTITUDE_M)
        gs.wait_until(lambda: _circle(gs), 40.0, "the circle to start")
        t0 = gs.latest["TRI_CIRCLE_STATUS"].time_usec * 1e-6
        gs.wait_until(lambda: gs.t - t0 >= DURATION_S, DURATION_S + 10.0, "the circle motion")
        land(gs, timeout_s=90.0)
        sim_s = gs.t
    m = evaluate(tlog, t0)
    m.update({"scenario": "p002-circle", "title": TITLE, "airframe": AIRFRAME, "t0_sim_s": t0,
              "radius_m": 0.5, "centre_ned_m": [0.0, 0.0, -ALTITUDE_M], "seed": seed, "speed": speed,
              "sim_seconds": sim_s, "wall_seconds": time.monotonic() - wall0, "paper_claim": PAPER_CLAIM})
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    draw(out, t0)
    return RunResult("p002-circle", out, m)


def draw(out: Path, t0: float) -> list[Path]:
    from gcs_tools.scenarios import p002_figures

    return p002_figures.draw_all(read_tlog(out / "flight.tlog"), out, t0)
