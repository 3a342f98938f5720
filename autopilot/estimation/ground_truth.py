"""Ground-truth estimator: the simulator's truth, optionally with seeded noise.

Everything comes from the dialect's float TRI_LOCAL_TRUTH, which our simulator sends every period:
position, velocity, attitude and body rates. HIL_STATE_QUATERNION is the fallback of a simulator
that sends only the standard message: attitude and rates from its floats, position and velocity
from its integers (1e-7 deg ~ 1.1 cm, 1 cm/s) while no TRI_LOCAL_TRUTH has come. Rotor speeds come
from the simulator's actuator feedback (TRI_ACTUATOR_STATE), measured as an ESC reports them.
"""

from __future__ import annotations

import math
import random
from typing import Any

from airframes import Airframe
from autopilot.mathutil import euler_to_quat, quat_to_euler
from autopilot.registry import ESTIMATORS
from autopilot.types import Quat, Vec3, VehicleState

EARTH_RADIUS_M = 6378137.0


@ESTIMATORS.register("ground_truth")
class GroundTruthEstimator:
    type_id = 0  # EST_TYPE

    def __init__(self, airframe: Airframe, config: dict[str, Any], seed: int = 0,
                 home_lat_lon: tuple[float, ...] = (47.397742, 8.545594)) -> None:
        self.pos_noise = float(config.get("position_noise_m", 0.0))
        self.att_noise = float(config.get("attitude_noise_rad", 0.0))
        self._rng = random.Random(seed + 7919)
        self._home = home_lat_lon
        self._pos: Vec3 = (0.0, 0.0, -airframe.vehicle.gear_height_m)
        self._vel: Vec3 = (0.0, 0.0, 0.0)
        self._quat: Quat = (1.0, 0.0, 0.0, 0.0)
        self._omega: Vec3 = (0.0, 0.0, 0.0)
        self._on_ground = True
        self._n_rotors = len(airframe.rotors)
        self._rotor_speed: tuple[float, ...] = (0.0,) * self._n_rotors
        self._have_local = False
        self._have_local_attitude = False
        self.valid = False

    def _attitude(self, q_field: Any, rates: tuple[Any, Any, Any]) -> bool:
        """Take a quaternion (normalised) and body rates; False for an absent or broken quaternion."""
        q = tuple(float(x) for x in q_field)
        n = math.sqrt(sum(x * x for x in q))
        if not all(math.isfinite(x) for x in q) or n < 0.5:
            return False
        self._quat = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
        self._omega = (float(rates[0]), float(rates[1]), float(rates[2]))
        return True

    def on_hil_state_quaternion(self, msg: Any) -> None:
        if self._have_local_attitude:
            return  # TRI_LOCAL_TRUTH carries the same truth, every period and in floats
        if not self._attitude(msg.attitude_quaternion, (msg.rollspeed, msg.pitchspeed, msg.yawspeed)):
            return
        if not self._have_local:
            lat0, lon0 = self._home[0], self._home[1]
            north = math.radians(msg.lat * 1e-7 - lat0) * EARTH_RADIUS_M
            east = math.radians(msg.lon * 1e-7 - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
            self._pos = (north, east, -msg.alt * 1e-3)
            self._vel = (msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01)
        self.valid = True

    def on_local_truth(self, msg: Any) -> None:
        vals = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
        if not all(math.isfinite(v) for v in vals):
            return
        self._have_local = True
        self._pos = (float(msg.x), float(msg.y), float(msg.z))
        self._vel = (float(msg.vx), float(msg.vy), float(msg.vz))
        self._on_ground = bool(msg.on_ground)
        q = getattr(msg, "q", None)  # an extension field: zeros from a simulator that does not send it
        if q is not None and self._attitude(q, (msg.rollspeed, msg.pitchspeed, msg.yawspeed)):
            self._have_local_attitude = True
            self.valid = True

    def on_hil_sensor(self, msg: Any) -> None:
        """The sensors: not used (the truth is)."""

    def on_hil_gps(self, msg: Any) -> None:
        """The sensors: not used (the truth is)."""

    @property
    def healthy(self) -> bool:
        return self.valid

    @property
    def unhealthy_reason(self) -> str:
        return "" if self.valid else "no state from the simulator yet"

    def on_actuator_state(self, msg: Any) -> None:
        speeds = tuple(float(w) for w in msg.rotor_speed[: self._n_rotors])
        if all(math.isfinite(w) for w in speeds):
            self._rotor_speed = speeds

    def estimate(self, t: float) -> VehicleState:
        pos, quat = self._pos, self._quat
        if self.pos_noise > 0.0:
            g = self._rng.gauss
            pos = (pos[0] + g(0, self.pos_noise), pos[1] + g(0, self.pos_noise), pos[2] + g(0, self.pos_noise))
        euler = quat_to_euler(quat)
        if self.att_noise > 0.0:
            g = self._rng.gauss
            euler = (euler[0] + g(0, self.att_noise), euler[1] + g(0, self.att_noise),
                     euler[2] + g(0, self.att_noise))
            quat = euler_to_quat(*euler)
        return VehicleState(t, pos, self._vel, quat, euler, self._omega, self._on_ground, self._rotor_speed)
