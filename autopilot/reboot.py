"""MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: the autopilot reboots (QGC's "Reboot Vehicle", MAVProxy's `reboot`,
MAVSDK's ``action.reboot()``, DroneKit's ``vehicle.reboot()``). It was answered UNSUPPORTED.

param1 (the autopilot's part; params 2-4 address an onboard computer, a camera, a gimbal: none here):

* 1, reboot: disarmed only (PX4 and ArduPilot refuse it armed), answered ACCEPTED, then done between two
  periods, after the answer has left;
* 0: nothing for the autopilot (ACCEPTED, as the spec says);
* 2, shutdown, and 3, reboot into the bootloader: UNSUPPORTED, with the reason (a SIL autopilot has no power
  to cut and no bootloader: stop tri-sil instead); so are 4 and 5 (power on, mass storage).

An arm accepted after the reboot in the same period cancels it (announced): a reboot never disarms. A station
that did not get the ACK and asks again reboots the new autopilot again, as a real one would.

What a reboot keeps is what PX4 and ArduPilot keep in flash: the parameters (the overlay file, written at
every PARAM_SET, which the new autopilot reads as one started by tri-sil does), the mission, the geofence and
the rally points (PX4's dataman, ArduPilot's storage: carried over; the mission from its first item, not started, as
ArduPilot's restarts after a reboot). Everything else starts
again as at power-on, from a new Autopilot built as the first was: the estimator (it settles on GPS again
before arming is allowed), controllers, navigator, commander (disarmed, its start-up mode), failsafes, the
actuator-health monitor, and a flight termination, the reason PX4 asks for a reboot. The simulator is not
rebooted: the vehicle stays where it stands and its clock goes on. The reboot takes 10-20 ms (this machine:
the new autopilot built in 3-7 ms, the old one's objects collected in ~10, main.py's refreeze): in --realtime a few
periods, on the controls the simulator holds (disarmed: motors off).

What the ground stations told the link is theirs, not the vehicle's, and is kept: the mode numbers each
station speaks (autopilot/gcs/mode_style.py; DroneKit asks for its streams once, on connecting, and would
read PX4's numbers after the reboot) and the stream rates they set. The link itself is not closed: the
stations see one HEARTBEAT after another, as after a fast boot, and need not connect again.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.commander import ACCEPTED, DENIED, UNSUPPORTED
from autopilot.gcs.commands import Params, command
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

KEEP_AUTOPILOT, REBOOT_AUTOPILOT, SHUTDOWN_AUTOPILOT, REBOOT_TO_BOOTLOADER = 0.0, 1.0, 2.0, 3.0
OTHER_ACTIONS = (4.0, 5.0)  # REBOOT_SHUTDOWN_ACTION's POWER_ON and REBOOT_TO_MASS_STORAGE


@command(ml.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
def preflight_reboot_shutdown(ap: Autopilot, p: Params) -> tuple[int, str]:
    what = p[0]
    if what == KEEP_AUTOPILOT:
        return ACCEPTED, ""
    if what == SHUTDOWN_AUTOPILOT:
        return UNSUPPORTED, "shutdown refused: a SIL autopilot has no power to cut (stop tri-sil instead)"
    if what == REBOOT_TO_BOOTLOADER:
        return UNSUPPORTED, "reboot to bootloader refused: there is no bootloader in the SIL"
    if what in OTHER_ACTIONS:
        return UNSUPPORTED, f"reboot action {what:g} refused: only 1 (reboot) is emulated"
    if what != REBOOT_AUTOPILOT:
        return DENIED, f"reboot refused: param1 must be 0-5, got {what}"
    if ap.commander.status.armed:
        return DENIED, "reboot refused: disarm first"
    ap.reboot_requested = True
    ap.gcs.statustext(ml.MAV_SEVERITY_NOTICE, "rebooting: parameters and mission items kept")
    return ACCEPTED, ""


def rebooted(old: Autopilot, build: Callable[[], Autopilot]) -> Autopilot:
    """A new autopilot from ``build`` (as the first was built) with what a reboot keeps (module text)."""
    new = build()
    new.mission.store.replace(old.mission.store.items, old.mission.store.steps)
    new.fence.store.replace(old.fence.store.items, old.fence.store.steps)
    new.rally.store.replace(old.rally.store.items, old.rally.store.steps)
    new.mode_styles = old.mode_styles
    new.telemetry = old.telemetry
    new.sim_outbox.extend(old.sim_outbox)  # (queued in the reboot's period, after that period's answer left)
    # (within one STATUSTEXT's 50 characters: a longer one goes as chunks that pymavlink scripts print apart)
    new.gcs.statustext(ml.MAV_SEVERITY_INFO, f"autopilot rebooted: {len(new.mission.store)} mission items kept")
    return new
