"""The five runs of paper 000's section IV, as the scenario runner flies them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gcs_tools.scenarios import references as refs

DISTURBANCE_WINDOW_S = (25.0, 35.0)  # eq. (40) on, in scenario time, as in Exp1 and Exp2


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    reference: Callable[[float], refs.Reference]
    duration_s: float
    controller: str
    ndob: bool
    disturbance: bool
    loop_rate_hz: float
    paper_claim: str


# exp3 runs both controllers at a 1 kHz loop: the paper's PID gains (s_13 = 1000 N s/m on 1.5 kg,
# a 667 rad/s velocity pole) diverge at 250 Hz even with ideal actuators (forward-Euler limit
# 2/dt = 500 rad/s); at 500 Hz they fly but ring and sometimes diverge, kicked by setpoint
# updates through the D term; at 1 kHz they track. The comparison is made where the baseline flies.
SCENARIOS: dict[str, Scenario] = {s.name: s for s in [
    Scenario("exp1", "Exp1: hover at (1, 1, 1) with changing attitude, eq. (40) at 25-35 s", refs.exp1, 40.0,
             "feedback_linearization", True, True, 250.0,
             "position and attitude both converge to the target; disturbance suppressed by the NDOB"),
    Scenario("exp2", "Exp2: zigzag with level attitude, NDOB on, eq. (40) at 25-35 s", refs.exp2, 40.0,
             "feedback_linearization", True, True, 250.0,
             "with the NDOB the disturbance is effectively suppressed"),
    Scenario("exp2-no-ndob", "Exp2: zigzag with level attitude, NDOB off, eq. (40) at 25-35 s", refs.exp2, 40.0,
             "feedback_linearization", False, True, 250.0,
             "without the NDOB the position diverges under the disturbance"),
    Scenario("exp3-fl", "Exp3: spatial ellipse, feedback linearization", refs.exp3, 40.0,
             "feedback_linearization", True, False, 1000.0,
             "integrated error E smaller than the PID's; far smaller overshoot in z"),
    Scenario("exp3-pid", "Exp3: spatial ellipse, PID of eq. (42) with the paper's gains", refs.exp3, 40.0,
             "pid", False, False, 1000.0,
             "similar in x, larger overshoot in y and much larger in z than feedback linearization"),
]}
