"""Acceptance with a real third-party client: MAVProxy (PyPI), driven non-interactively with
pexpect as ArduPilot's autotest drives it.

MAVProxy listens on its own UDP port (the autopilot gets an extra `--mavlink udpout:`); a
pymavlink GroundStation on another port reads the vehicle clock and the truth estimate, so
every wait is in vehicle seconds. MAVProxy sees a generic tricopter and so uses ArduPilot's
copter mode table (DESIGN §5): `mode GUIDED` is DO_SET_MODE(1, 4, 0), `position 1 0 0` is
SET_POSITION_TARGET_LOCAL_NED in BODY_NED (frame 8, type_mask 3576). It first asks for the
parameters by MAVLink FTP; the autopilot refuses at once and it falls back to PARAM_REQUEST_LIST.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pexpect  # noqa: E402  (a dev dependency, like MAVProxy: a missing install must fail, not skip)
import pytest
from airframe_sets import HOVER_AIRFRAMES

from airframes import load_airframe
from autopilot.app import Autopilot
from autopilot.gcs.link import GcsLink
from gcs_tools.client import PX4_HOLD, PX4_OFFBOARD
from gcs_tools.params_client import param_get, real32
from gcs_tools.sil_session import SilSession, free_udp_port
from mavlink_dialect import mavlink as ml
from mavlink_dialect import mavutil_connection

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"
assert MAVPROXY.exists(), f"MAVProxy is a dev dependency but {MAVPROXY} is missing: run make venv"
# Vehicle-time rates: at --speed 4 the default 50 Hz streams reach MAVProxy at 200 Hz each, more than a
# Python ground station drains on a loaded 2-core machine (its UDP buffer overflows and drops ACKs).
GCS_RATES = {"ATTITUDE": 10, "ATTITUDE_QUATERNION": 2, "LOCAL_POSITION_NED": 20, "GLOBAL_POSITION_INT": 5,
             "SERVO_OUTPUT_RAW": 2, "TRI_ACTUATOR_STATE": 2, "TRI_ALLOCATION_STATUS": 2,
             "TRI_DISTURBANCE_ESTIMATE": 2, "TRI_CONTROLLER_STATUS": 2}


def ftp_replies_in(tlog: Path) -> list[int]:
    """Opcodes of the FILE_TRANSFER_PROTOCOL replies the autopilot sent (from its tlog)."""
    conn = mavutil_connection(str(tlog), source_system=255, source_component=0)
    out = []
    while (m := conn.recv_match(type="FILE_TRANSFER_PROTOCOL")) is not None:
        if m.get_srcSystem() == 1:
            out.append(m.payload[3])  # seq (2 bytes), session, opcode, ...
    conn.close()
    return out


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mavproxy_params_modes_arm_takeoff_and_position(tmp_path, airframe):
    mp_port = free_udp_port()
    param_count = len(Autopilot(load_airframe(airframe), GcsLink([])).params.store)
    tlog = tmp_path / "gcs.tlog"
    extra = ["--mavlink", f"udpout:127.0.0.1:{mp_port}"]
    with SilSession(speed="4", seed=41, airframe=airframe, tlog=tlog, extra_args=extra) \
            as (sil, gs):
        gs.wait_heartbeat()
        for name, hz in GCS_RATES.items():
            msg_id = getattr(ml, f"MAVLINK_MSG_ID_{name}")
            assert gs.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz) == ml.MAV_RESULT_ACCEPTED
        log = (tmp_path / "mavproxy.log").open("w")
        mp = pexpect.spawn(str(MAVPROXY), ["--master", f"udpin:127.0.0.1:{mp_port}", "--no-state"],
                           cwd=str(tmp_path), encoding="utf-8", timeout=30, logfile=log)
        try:
            mp.expect(r"Received (\d+) parameters", timeout=60)  # after FTP was refused
            assert int(mp.match.group(1)) == param_count

            mp.sendline("param set MPC_LAND_SPEED 0.6")  # MAVProxy prints nothing when a set succeeds: ask the
            # vehicle (MAVProxy's idle task sends the set, again 1 s of wall time later: 40 s of vehicle time at
            # --speed 4 leaves a loaded machine room for its retries)
            gs.wait_until(lambda: param_get(gs, "MPC_LAND_SPEED") == real32(0.6), 40.0, "the set")
            mp.sendline("param fetch MPC_LAND_SPEED")  # and MAVProxy reads the new value back
            mp.expect(r"MPC_LAND_SPEED = 0\.6")

            # the ArduPilot way, as MAVProxy's users and ArduPilot's autotest fly: GUIDED, arm, take off,
            # go to a position, land; the vehicle stays in GUIDED through the take-off
            mp.sendline("mode GUIDED")
            mp.expect("DO_SET_MODE: ACCEPTED")
            mp.expect("Mode GUIDED")  # MAVProxy names the mode: its HEARTBEAT carries ArduCopter's number now
            mp.sendline("arm throttle")
            mp.expect("COMPONENT_ARM_DISARM: ACCEPTED")
            mp.sendline("takeoff 3")
            mp.expect("NAV_TAKEOFF: ACCEPTED")
            gs.wait_until(lambda: gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
                          and abs(gs.position()[2] + 3.0) < 0.02 and abs(gs.latest["LOCAL_POSITION_NED"].vz) < 0.05,
                          20.0, "take-off to 3 m")  # settled: BODY_NED offsets start where the vehicle is
            assert gs.px4_mode == PX4_OFFBOARD  # still GUIDED (PX4's OFFBOARD number in the HEARTBEAT)
            start = gs.position()
            mp.sendline("position 2 0 -1")  # BODY_NED: 2 m forward (heading north), 1 m up
            target = (start[0] + 2.0, start[1], start[2] - 1.0)

            def there() -> bool:
                return math.dist(gs.position(), target) < 0.05

            gs.wait_until(there, 15.0, f"the position {target}")
            # one target, no stream: GUIDED keeps it (no stream-loss failsafe). Held on the EKF's estimate,
            # which a GPS correction moves by up to ~10 cm on paper 001's softer loop: the worst over 2 s
            held = [0.0]

            def watch() -> None:
                held[0] = max(held[0], math.dist(gs.position(), target))

            gs.wait_sim_time(2.0, watch)
            assert held[0] < 0.2 and gs.px4_mode == PX4_OFFBOARD, held
            mp.sendline("mode LAND")
            mp.expect("DO_SET_MODE: ACCEPTED")
            mp.expect("Mode LAND")
            gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 30.0,
                          "landing")
            # landed where it was, on the EKF's estimate (a 0.5 m GPS: it wanders about 8 cm)
            assert math.dist(gs.position()[:2], target[:2]) < 0.25
            mp.sendline("reboot")  # was UNSUPPORTED; the parameter set above survives it (autopilot/reboot.py)
            mp.expect("PREFLIGHT_REBOOT_SHUTDOWN: ACCEPTED")
            mp.expect("autopilot rebooted")
            mp.sendline("param fetch MPC_LAND_SPEED")
            mp.expect(r"MPC_LAND_SPEED = 0\.6")
            assert sil.alive()
        finally:
            mp.terminate(force=True)
            log.close()
    replies = ftp_replies_in(tlog)
    assert replies and all(op in (128, 129) for op in replies)  # ACK / NAK only: FTP refused


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES[:1])
def test_mavproxy_rc_overrides_fly_loiter(tmp_path, airframe):
    """MAVProxy's `rc` the ArduCopter SITL way (RC_CHANNELS_OVERRIDE was not read at all): `mode LOITER`,
    `arm throttle`, throttle above mid takes off, mid holds, channel 2 low flies forward, mid again stops, throttle
    low lands and disarms. --speed 2: MAVProxy repeats its overrides once a second of wall time, 2 s of vehicle
    time, within RC_OVERRIDE_TIME (3 s). One airframe: this is MAVProxy's rc module on the wire; the same
    overrides fly every airframe that hovers in tests/test_manual_control.py (17 s of make test saved)."""
    mp_port = free_udp_port()
    extra = ["--mavlink", f"udpout:127.0.0.1:{mp_port}"]
    with SilSession(speed="2", seed=42, airframe=airframe, extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        log = (tmp_path / "mavproxy.log").open("w")
        mp = pexpect.spawn(str(MAVPROXY), ["--master", f"udpin:127.0.0.1:{mp_port}", "--no-state"],
                           cwd=str(tmp_path), encoding="utf-8", timeout=30, logfile=log)
        try:
            mp.expect("online system 1", timeout=60)
            gs.wait_until(lambda: gs.ready_to_arm, 30.0, "ready to arm")
            mp.sendline("rc 3 1500")
            mp.sendline("mode LOITER")
            mp.expect("DO_SET_MODE: ACCEPTED")
            mp.expect("Mode LOITER")
            mp.sendline("arm throttle")
            mp.expect("COMPONENT_ARM_DISARM: ACCEPTED")
            gs.wait_sim_time(1.0)
            assert gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND  # throttle at mid: no take-off
            mp.sendline("rc 3 1800")
            gs.wait_until(lambda: gs.position()[2] < -2.0, 15.0, "the climb on `rc 3 1800`")
            mp.sendline("rc 3 1500")
            gs.wait_sim_time(3.0)
            z = gs.position()[2]
            gs.wait_sim_time(3.0)
            assert abs(gs.position()[2] - z) < 0.15  # holds its height across the repeats
            x0 = gs.position()[0]
            mp.sendline("rc 2 1300")  # pitch forward: north, the heading
            gs.wait_until(lambda: gs.position()[0] > x0 + 1.5, 15.0, "forward on `rc 2 1300`")
            mp.sendline("rc 2 1500")
            gs.wait_sim_time(3.0)
            stop = gs.position()
            gs.wait_sim_time(3.0)
            assert math.dist(gs.position(), stop) < 0.15
            mp.sendline("rc 3 1100")
            gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 40.0,
                          "landing on `rc 3 1100`")
            assert gs.px4_mode == PX4_HOLD  # LOITER all along (PX4's number of it to this PX4-speaking station)
            assert sil.alive()
        finally:
            mp.terminate(force=True)
            log.close()


FENCE_WPL = """QGC WPL 110
0\t0\t0\t5001\t4\t0\t0\t0\t47.397715\t8.545554\t0\t1
1\t0\t0\t5001\t4\t0\t0\t0\t47.397769\t8.545554\t0\t1
2\t0\t0\t5001\t4\t0\t0\t0\t47.397769\t8.545634\t0\t1
3\t0\t0\t5001\t4\t0\t0\t0\t47.397715\t8.545634\t0\t1
"""  # a 6 x 6 m inclusion square about home, as MAVProxy's `fence save` writes it
RALLY_WPL = """QGC WPL 110
0\t0\t3\t5100\t0\t0\t0\t0\t47.397760\t8.545600\t10\t0
1\t0\t3\t5100\t0\t0\t0\t0\t47.397730\t8.545580\t10\t0
"""  # two rally points inside it, as MAVProxy's `rally save` writes them


def test_mavproxy_fence_load_list_disable_enable_clear(tmp_path):
    """MAVProxy's fence module (it got "mission type 1 unsupported"): `fence load` uploads a polygon over the
    mission protocol, `fence list` downloads it, `fence disable` / `enable` (DO_FENCE_ENABLE) and `fence clear`;
    its rally module's `rally load` and `rally list` likewise.
    The protocol is the same on every airframe (tests/test_geofence.py flies the breaches on each): one here."""
    mp_port = free_udp_port()
    fence_file = tmp_path / "fence.txt"
    fence_file.write_text(FENCE_WPL)
    extra = ["--mavlink", f"udpout:127.0.0.1:{mp_port}"]
    with SilSession(speed="1", seed=43, airframe="tilt_tri_2dof", extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        log = (tmp_path / "mavproxy.log").open("w")
        mp = pexpect.spawn(str(MAVPROXY), ["--master", f"udpin:127.0.0.1:{mp_port}", "--no-state"],
                           cwd=str(tmp_path), encoding="utf-8", timeout=30, logfile=log)
        fence_bit = ml.MAV_SYS_STATUS_GEOFENCE
        try:
            mp.expect("online system 1", timeout=60)
            mp.sendline(f"fence load {fence_file}")
            mp.expect("Got MISSION_ACK: TYPE_FENCE: ACCEPTED")
            gs.wait_until(lambda: gs.latest["SYS_STATUS"].onboard_control_sensors_enabled & fence_bit, 3.0,
                          "the geofence enabled in SYS_STATUS")
            mp.sendline("fence list")
            mp.expect("Requesting 4 fence items")
            mp.expect(r"5001 0 47\.3977689000 8\.5456340000 0\.000000 p1=4\.0")  # the items it got back
            mp.sendline("fence disable")
            mp.expect("DO_FENCE_ENABLE: ACCEPTED")
            gs.wait_until(lambda: not gs.latest["SYS_STATUS"].onboard_control_sensors_enabled & fence_bit, 3.0,
                          "the geofence disabled")
            mp.sendline("fence enable")
            mp.expect("DO_FENCE_ENABLE: ACCEPTED")
            rally_file = tmp_path / "rally.txt"
            rally_file.write_text(RALLY_WPL)
            mp.sendline(f"rally load {rally_file}")  # (rally points were refused; tests/test_rally.py flies them)
            mp.expect("Got MISSION_ACK: TYPE_RALLY: ACCEPTED")
            mp.sendline("rally list")
            mp.expect("Requesting 2 rally items")
            mp.sendline("fence clear")
            mp.expect("Got MISSION_ACK: TYPE_FENCE: ACCEPTED")
            gs.wait_until(lambda: not gs.latest["SYS_STATUS"].onboard_control_sensors_present & fence_bit, 3.0,
                          "no geofence")
            assert sil.alive()
        finally:
            mp.terminate(force=True)
            log.close()
