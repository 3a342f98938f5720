"""The ground-station API a user's SIL test calls: small, documented, stable.

A ``Vehicle`` is one running simulator + autopilot pair (``gcs_tools.sil_session.SilSession``) seen
through a pymavlink ground station. Conventions, for every method:

* positions local NED around home, metres (z down: ``(0, 0, -3)`` is 3 m up); attitudes ZYX Euler
  (roll, pitch, yaw) in radians; times in seconds of **vehicle time** (sim time in lockstep), so a
  test reads the same at ``--speed 1`` and ``max``;
* a refusal raises ``VehicleError`` with the vehicle's own reason (its STATUSTEXT); a link that goes
  silent raises it too; nothing returns an error code a test could forget to check, except
  ``command``, which returns the MAV_RESULT as a ground station sees it;
* ``samples()`` gives everything recorded since the start as numpy arrays (``Samples``).

The methods fly a vehicle that can hover (papers 000 and 001); on one that cannot (paper 002) the
vehicle refuses them with its reason, and ``orbit`` / ``takeoff`` / ``land`` are its way to fly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from airframes import Capabilities, load_airframe
from gcs_tools import mission_client
from gcs_tools.client import PX4_OFFBOARD, GcsError, GroundStation
from gcs_tools.flight import ensure_airborne, errors, goto, land
from gcs_tools.mission_file import PlanItem, load_mission
from gcs_tools.params_client import param_get, param_set
from gcs_tools.recorder import FlightRecord
from mavlink_dialect import mavlink as ml

Vec3 = tuple[float, float, float]
FAULTS = {"disturbance": ml.TRI_FAULT_DISTURBANCE_PROFILE, "motor_efficiency": ml.TRI_FAULT_MOTOR_EFFICIENCY,
          "servo_stuck": ml.TRI_FAULT_SERVO_STUCK, "wind": ml.TRI_FAULT_WIND, "gps_loss": ml.TRI_FAULT_GPS_LOSS,
          "mag_disturbance": ml.TRI_FAULT_MAG_DISTURBANCE, "baro_step": ml.TRI_FAULT_BARO_STEP,
          "clear": ml.TRI_FAULT_CLEAR_ALL}
MODE_NAMES = {(3, 0): "POSCTL", (3, 1): "ORBIT", (6, 0): "OFFBOARD", (4, 2): "AUTO.TAKEOFF", (4, 3): "AUTO.LOITER",
              (4, 4): "AUTO.MISSION", (4, 5): "AUTO.RTL", (4, 6): "AUTO.LAND"}


class VehicleError(AssertionError):
    """The vehicle refused a request (the message holds its reason), or the link went silent.

    An AssertionError, so pytest reports it as a failed check of the vehicle, not a crash of the test."""


@dataclass
class Samples:
    """Telemetry since the session started, as numpy arrays (vehicle time in s).

    ``t_pos`` / ``pos`` (N x 3, NED m), ``t_att`` / ``att`` (N x 3, rad), ``t_err`` / ``pos_err``
    (N x 3, m) / ``att_err`` (N x 3, rad): the autopilot's own tracking error against its smoothed
    reference (TRI_CONTROLLER_STATUS), ``saturated`` (N,) the allocation's saturation bitmask."""

    t_pos: np.ndarray
    pos: np.ndarray
    t_att: np.ndarray
    att: np.ndarray
    t_err: np.ndarray
    pos_err: np.ndarray
    att_err: np.ndarray
    saturated: np.ndarray

    def between(self, t0: float, t1: float) -> Samples:
        """The samples with t0 <= t <= t1."""
        def cut(t: np.ndarray, *xs: np.ndarray) -> list[np.ndarray]:
            keep = (t >= t0) & (t <= t1)
            return [t[keep], *(x[keep] for x in xs)]

        t_pos, pos = cut(self.t_pos, self.pos)
        t_att, att = cut(self.t_att, self.att)
        t_err, pos_err, att_err = cut(self.t_err, self.pos_err, self.att_err)
        return Samples(t_pos, pos, t_att, att, t_err, pos_err, att_err, self.saturated)


def _array(rows: list[Any], width: int) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(-1, width) if rows else np.zeros((0, width))


class Vehicle:
    """One SIL vehicle through its ground-station link. Made by the ``ground_station`` fixture."""

    def __init__(self, gs: GroundStation, airframe: str, tlog: Path | None) -> None:
        self.gs = gs
        self.airframe = airframe
        self.capabilities: Capabilities = load_airframe(airframe).capabilities
        self.tlog = tlog
        self._rec = FlightRecord()
        gs.listeners.append(self._from_vehicle)

    def _from_vehicle(self, msg: Any) -> None:
        # Only the autopilot's own component: a second vehicle or the simulator on the same
        # link must not mix into this vehicle's samples.
        if msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
            self._rec.on_message(msg)

    # --- state --------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """Vehicle time, s."""
        return self.gs.t

    def position(self) -> Vec3:
        return self.gs.position()

    def attitude(self) -> Vec3:
        return self.gs.attitude()

    @property
    def armed(self) -> bool:
        return self.gs.armed

    @property
    def mode(self) -> str:
        """The flight mode's name ("AUTO.LOITER", "OFFBOARD", "ORBIT", ...; PX4's names)."""
        return MODE_NAMES.get(self.gs.px4_mode, str(self.gs.px4_mode))

    @property
    def in_air(self) -> bool:
        return self.gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR

    def samples(self) -> Samples:
        r = self._rec
        return Samples(np.array(r.t_pos), _array(r.pos, 3), np.array(r.t_att), _array(r.att, 3),
                       np.array(r.t_err), _array(r.pos_err, 3), _array(r.att_err, 3), np.array(r.saturated, dtype=int))

    def metrics(self) -> dict[str, float]:
        """Max position / attitude error against the autopilot's reference while in the air, and the
        fraction of allocation samples with an actuator at a limit (what the plugin writes per test)."""
        s = self.samples()
        pe = np.linalg.norm(s.pos_err, axis=1) if len(s.pos_err) else np.zeros(0)
        ae = np.nanmax(np.abs(s.att_err), axis=1) if len(s.att_err) else np.zeros(0)
        return {"max_pos_err_m": float(pe.max()) if pe.size else math.nan,
                "max_att_err_rad": float(np.nanmax(ae)) if ae.size else math.nan,
                "saturated_fraction": float(np.mean(s.saturated != 0)) if s.saturated.size else math.nan,
                "sim_seconds": self.t}

    # --- actions --------------------------------------------------------------------------------

    def _do(self, label: str, fn: Any, /, *args: Any, **kw: Any) -> Any:
        try:
            return fn(*args, **kw)
        except GcsError as e:
            raise VehicleError(f"{label}: {e}") from None

    def wait(self, seconds: float) -> None:
        """Let `seconds` of vehicle time pass (telemetry keeps being recorded)."""
        self._do("wait", self.gs.wait_sim_time, seconds)

    def arm(self) -> None:
        self._do("arm", self.gs.arm)

    def takeoff(self, altitude_m: float = 2.5) -> None:
        """Arm if needed, take off to `altitude_m` above home and wait until the take-off is done."""
        self._do("takeoff", ensure_airborne, self.gs, altitude_m)

    def goto(self, pos_ned: Vec3, attitude: Vec3 | None = None, tol_m: float = 0.05, tol_rad: float = 0.02,
             timeout_s: float = 40.0) -> tuple[float, float]:
        """Fly offboard to pos_ned holding attitude (None: level, keep yaw); returns the errors (m, rad)
        once within the tolerances for a second."""
        return self._do(f"goto {pos_ned}", goto, self.gs, pos_ned, attitude, tol_m, tol_rad, 1.0, timeout_s)

    def hold(self, seconds: float, pos_ned: Vec3, attitude: Vec3 | None = None) -> tuple[float, float]:
        """Hold the target offboard for `seconds` (switching to OFFBOARD first if needed); returns the
        worst (position m, attitude rad) error over them: fly there with ``goto`` first."""
        target = lambda t: (pos_ned, attitude)  # noqa: E731
        stream = (self.gs.offboard_stream(target) if self.gs.px4_mode == PX4_OFFBOARD
                  else self._do("offboard", self.gs.start_offboard, target))
        worst = [0.0, 0.0]

        def each() -> None:
            stream()
            e = errors(self.gs, pos_ned, attitude)
            worst[0], worst[1] = max(worst[0], e[0]), max(worst[1], e[1])

        self._do("hold", self.gs.wait_sim_time, seconds, each)
        return worst[0], worst[1]

    def upload_mission(self, mission: str | Path | Sequence[PlanItem]) -> None:
        """A mission file (YAML or QGC .plan, gcs_tools/mission_file.py) or a list of PlanItem."""
        items = load_mission(mission) if isinstance(mission, str | Path) else list(mission)
        self._do("mission upload", mission_client.upload, self.gs, items)

    def fly_mission(self, timeout_s: float = 300.0) -> None:
        """Arm, start the uploaded mission and follow it to its end."""
        self._do("mission", mission_client.fly, self.gs, timeout_s, lambda s: None)

    def orbit(self, radius_m: float, velocity_m_s: float = math.nan) -> None:
        """MAV_CMD_DO_ORBIT about the current position (the way to fly an airframe that cannot hover)."""
        self._do("orbit", self.gs.require, ml.MAV_CMD_DO_ORBIT, radius_m, velocity_m_s, 0, 0, math.nan, math.nan,
                 math.nan, what="orbit")

    def land(self, timeout_s: float = 90.0) -> None:
        """Land and wait for the disarm."""
        self._do("land", land, self.gs, timeout_s)

    def command(self, cmd: int, *params: float) -> int:
        """A COMMAND_LONG; returns the MAV_RESULT of its COMMAND_ACK."""
        return int(self._do("command", self.gs.command, cmd, *params))

    def param_get(self, name: str) -> float:
        return float(self._do(f"param {name}", param_get, self.gs, name))

    def param_set(self, name: str, value: float) -> float:
        return float(self._do(f"param {name}", param_set, self.gs, name, value))

    def inject_fault(self, fault: str, index: int = 0, value: float = 0.0, enable: bool = True) -> None:
        """A simulator fault (TRI_SIM_FAULT): "motor_efficiency" (index rotor, value 0..1), "servo_stuck"
        (index output channel), "wind" (value m/s from north), "disturbance", "gps_loss", "mag_disturbance"
        (value gauss along body axis index), "baro_step" (value m), "clear"."""
        if fault not in FAULTS:
            raise ValueError(f"fault {fault!r}: one of {', '.join(FAULTS)}")
        for _ in range(3):  # UDP: repeated; the fault is idempotent
            self.gs.conn.mav.tri_sim_fault_send(1, 0, FAULTS[fault], index, value, int(enable))
