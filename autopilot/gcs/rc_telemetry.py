"""RC_CHANNELS: the sticks the vehicle flies on, as ArduPilot reports its RC input (overrides included) and
PX4 its receiver's: DroneKit's ``vehicle.channels`` (its channel-override example reads an override back
from it), MAVProxy's ``status RC_CHANNELS``, QGroundControl's RC indicator. None was sent: DroneKit read
``None`` on every channel, before and after an override.

There is no radio: the input is a station's RC_CHANNELS_OVERRIDE (channels 1-4 as it sent them: roll,
pitch, throttle, yaw, ArduCopter's order; a channel given back is at its centre, there being no radio to
return to) or MANUAL_CONTROL (its axes as those channels' pulses: 1500 µs centred, 500 µs full deflection;
forward is a low channel 2, as ArduCopter reads its pitch). An override's channels 5-8 are reported too
(chancount 8), though nothing flies them, also from an override of them alone (channels 1-4 then at their
centre) until RC_OVERRIDE_TIME after it. While neither is fresh (never heard, or silent
past its loss time: manual_control.py) there are no channels: chancount 0 and every channel UINT16_MAX,
the spec's "unused". The RSSI is unknown (UINT8_MAX): a link of datagrams has no signal strength to measure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.manual_control import PWM_MAX, PWM_MID, RC_OVERRIDE, UINT16_MAX
from autopilot.gcs.telemetry import stream
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

N_CHANNELS = 18  # RC_CHANNELS' fields
RSSI_UNKNOWN = 255


def pulse(deflection: float) -> int:
    """A stick in [-1, 1] as a channel's pulse (µs)."""
    return int(round(PWM_MID + (PWM_MAX - PWM_MID) * max(-1.0, min(1.0, deflection))))


def channels_flown(ap: Autopilot) -> list[int]:
    """Channels 1-4 of the input the sticks come from now, and an override's channels 5-8 where it set any
    (UINT16_MAX where it set none); [] while there is no input."""
    m = ap.manual
    wall = ap.commander.failsafes.wall_clock()
    aux = [] if all(p is None for p in m.aux_pulses) else [UINT16_MAX if p is None else p for p in m.aux_pulses]
    if not m.fresh(ap.t, wall):
        if m.aux_fresh(ap.t, wall):  # an override of channels 5-8 alone: 1-4 at their centre (no radio)
            return [PWM_MID] * 4 + aux
        return []
    if m.source == RC_OVERRIDE:
        return [PWM_MID if p is None else p for p in m.pulses] + aux
    s = m.sticks
    return [pulse(s.right), pulse(-s.forward), pulse(s.up), pulse(s.yaw)]


@stream("RC_CHANNELS", 4.0)
def rc_channels(ap: Autopilot) -> Any:
    flown = channels_flown(ap)
    chans = flown + [UINT16_MAX] * (N_CHANNELS - len(flown))
    fields = [ap.time_boot_ms, len(flown), *chans, RSSI_UNKNOWN]  # (in the constructor's order)
    return ml.MAVLink_rc_channels_message(*fields)
