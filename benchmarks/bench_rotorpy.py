"""RotorPy (PyPI ``rotorpy``), the peer the lockstep factor is stated against (issue 13).

Its quadrotor (hummingbird parameters) with its SE3 controller hovers for the same simulated
duration at our physics rate (1 kHz): sim seconds over wall seconds. Measured in the same run as
our factor, so a slow day moves both and the ratio stays meaningful.
"""

from __future__ import annotations

import time

PHYSICS_RATE_HZ = 1000.0


def real_time_factor(sim_s: float = 10.0, rate_hz: float = PHYSICS_RATE_HZ) -> float | None:
    """RotorPy's real-time factor; None when rotorpy is not installed (``make bench`` installs it)."""
    try:
        import numpy as np
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.hover_traj import HoverTraj
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        return None
    env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                      trajectory=HoverTraj(x0=np.array([0.0, 0.0, 1.0])), sim_rate=rate_hz)
    w0 = time.perf_counter()
    env.run(t_final=sim_s, use_mocap=False, terminate=False, plot=False)
    return sim_s / (time.perf_counter() - w0)


def main() -> None:
    rtf = real_time_factor()
    if rtf is None:
        print("RotorPy: not installed (pip install rotorpy; `make bench` does)")
    else:
        print(f"RotorPy quadrotor + SE3 control at {PHYSICS_RATE_HZ:.0f} Hz: {rtf:.2f}x real time")


if __name__ == "__main__":
    main()
