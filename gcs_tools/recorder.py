"""Collects telemetry samples (vehicle time) from a GroundStation for metrics and plots."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass
class FlightRecord:
    t_pos: list[float] = field(default_factory=list)
    pos: list[tuple[float, float, float]] = field(default_factory=list)
    t_att: list[float] = field(default_factory=list)
    att: list[tuple[float, float, float]] = field(default_factory=list)
    t_err: list[float] = field(default_factory=list)
    pos_err: list[tuple[float, float, float]] = field(default_factory=list)
    att_err: list[tuple[float, float, float]] = field(default_factory=list)
    t_sp: list[float] = field(default_factory=list)
    sp_pos: list[tuple[float, float, float]] = field(default_factory=list)
    sp_att: list[tuple[float, float, float]] = field(default_factory=list)
    saturated: list[int] = field(default_factory=list)
    in_air: bool = False  # from EXTENDED_SYS_STATE: errors are only counted in the air

    def on_message(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "LOCAL_POSITION_NED":
            self.t_pos.append(msg.time_boot_ms * 1e-3)
            self.pos.append((msg.x, msg.y, msg.z))
        elif kind == "ATTITUDE":
            self.t_att.append(msg.time_boot_ms * 1e-3)
            self.att.append((msg.roll, msg.pitch, msg.yaw))
        elif kind == "EXTENDED_SYS_STATE":
            self.in_air = msg.landed_state == 2  # MAV_LANDED_STATE_IN_AIR
        elif kind == "TRI_CONTROLLER_STATUS" and self.in_air:
            self.t_err.append(msg.time_usec * 1e-6)
            self.pos_err.append(tuple(msg.pos_err))
            self.att_err.append(tuple(msg.att_err))
        elif kind == "TRI_ALLOCATION_STATUS" and self.in_air:
            self.saturated.append(int(msg.saturated))

    def note_setpoint(self, t: float, pos: tuple[float, float, float], att: tuple[float, float, float]) -> None:
        self.t_sp.append(t)
        self.sp_pos.append(pos)
        self.sp_att.append(att)

    def tracking_stats(self) -> dict[str, float]:
        """RMS and max of the error against the autopilot's smoothed reference, in the air
        (take-off and landing excluded: there the ground, not the controller, holds the vehicle)."""
        pe = [math.sqrt(sum(c * c for c in e)) for e in self.pos_err]
        ae = [max(abs(c) for c in e) for e in self.att_err]
        if not pe:
            return {}
        return {
            "rms_pos_err_m": math.sqrt(sum(x * x for x in pe) / len(pe)),
            "max_pos_err_m": max(pe),
            "rms_att_err_rad": math.sqrt(sum(x * x for x in ae) / len(ae)),
            "max_att_err_rad": max(ae),
            "saturated_fraction": sum(1 for s in self.saturated if s) / max(len(self.saturated), 1),
        }
