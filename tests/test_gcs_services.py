"""Ground-station services, in process over an in-memory transport: parameter protocol, FTP
refusal, identity (AUTOPILOT_VERSION, PROTOCOL_VERSION), standard modes, TIMESYNC, health bits."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest

from airframes import load_airframe
from autopilot.app import Autopilot
from autopilot.gcs import ftp
from autopilot.gcs.handlers import HANDLERS
from autopilot.gcs.identity import encode_version
from autopilot.gcs.link import GcsLink
from autopilot.gcs.telemetry import STREAMS
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav

GCS_PEER = ("127.0.0.1", 14550)


class MemoryTransport:
    name = "memory"

    def __init__(self) -> None:
        self.inbox: list[tuple[bytes, tuple[str, int]]] = []
        self.sent: list[bytes] = []

    def receive(self) -> list[tuple[bytes, tuple[str, int]]]:
        out, self.inbox = self.inbox, []
        return out

    def send(self, data: bytes) -> None:
        self.sent.append(bytes(data))

    def close(self) -> None:
        pass


class Bench:
    """An autopilot, disconnected from any simulator, ticked by hand."""

    def __init__(self, params_file=None, airframe: str = "tilt_tri_2dof") -> None:
        self.t = MemoryTransport()
        af = load_airframe(airframe)
        # the ground-truth estimator: no sensor stream here for an EKF to align on
        self.ap = Autopilot(af, GcsLink([self.t]), params_file=params_file, estimator_name="ground_truth")
        # the truth of a vehicle at rest on its gear, once, as a simulator would send it: a state
        # estimate exists (arming needs one)
        self.ap.on_sim_message(ml.MAVLink_tri_local_truth_message(0, 0.0, 0.0, -af.vehicle.gear_height_m,
                                                                  0.0, 0.0, 0.0, 1, [1.0, 0.0, 0.0, 0.0]))
        self.ap.on_sim_message(ml.MAVLink_hil_state_quaternion_message(0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0, 0, 0,
                                                                       0, 0, 0, 0, 0, 0, 0, -1000))
        self.gcs = new_mav(255, 190)
        self.rx = new_mav(255, 190)
        self.time_us = 0

    def send(self, msg: Any, peer=GCS_PEER, mav: Any = None) -> None:
        self.t.inbox.append((msg.pack(mav or self.gcs), peer))

    def tick(self, n: int = 1) -> list[Any]:
        """Run n ticks; every message the autopilot sent meanwhile, in order."""
        for _ in range(n):
            self.time_us += 4000
            self.ap.tick(self.time_us)
        out = []
        for data in self.t.sent:
            out += self.rx.parse_buffer(data) or []
        self.t.sent.clear()
        return out

    def command(self, cmd: int, *params: float) -> list[Any]:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(ml.MAVLink_command_long_message(1, 1, cmd, 0, *p))
        return self.tick()


def of(msgs: list[Any], kind: str) -> list[Any]:
    return [m for m in msgs if m.get_type() == kind]


def ack_result(msgs: list[Any], cmd: int) -> int:
    acks = [m for m in of(msgs, "COMMAND_ACK") if m.command == cmd]
    assert len(acks) == 1, msgs
    return int(acks[0].result)


# --- parameter protocol ---------------------------------------------------------------------


def test_param_request_list_streams_every_index_paced():
    b = Bench()
    b.send(ml.MAVLink_param_request_list_message(1, 1))
    first = of(b.tick(), "PARAM_VALUE")
    assert 0 < len(first) <= 4  # a few per tick, never the whole table at once
    values = first + of(b.tick(100), "PARAM_VALUE")
    count = values[0].param_count
    assert sorted(m.param_index for m in values) == list(range(count))
    assert all(m.param_type == ml.MAV_PARAM_TYPE_REAL32 and m.param_count == count for m in values)
    assert count == len(b.ap.params.store)


def test_param_request_read_by_index_and_by_name():
    b = Bench()
    b.send(ml.MAVLink_param_request_read_message(1, 1, b"", 0))
    b.send(ml.MAVLink_param_request_read_message(1, 1, b"FL_SIG2_X", -1))
    b.send(ml.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1))
    msgs = b.tick()
    values = of(msgs, "PARAM_VALUE")
    assert [v.param_id for v in values] == ["SYS_LOOP_HZ", "FL_SIG2_X"]
    assert values[1].param_value == 12.0 and values[1].param_index == b.ap.params.store.index("FL_SIG2_X")
    assert any("no parameter NO_SUCH" in m.text for m in of(msgs, "STATUSTEXT"))


def test_param_set_accepted_and_refused(tmp_path):
    b = Bench(tmp_path / "p.yaml")
    b.send(ml.MAVLink_param_set_message(1, 1, b"FL_SIG2_X", 9.5, ml.MAV_PARAM_TYPE_REAL32))
    (ok,) = of(b.tick(), "PARAM_VALUE")
    assert ok.param_id == "FL_SIG2_X" and ok.param_value == 9.5 and b.ap.controller.sigma2[0] == 9.5
    assert "FL_SIG2_X: 9.5" in (tmp_path / "p.yaml").read_text()
    b.send(ml.MAVLink_param_set_message(1, 1, b"FL_SIG2_X", float("nan"), ml.MAV_PARAM_TYPE_REAL32))
    b.send(ml.MAVLink_param_set_message(1, 1, b"FL_SIG2_X", 1e4, ml.MAV_PARAM_TYPE_REAL32))
    msgs = b.tick()
    assert [v.param_value for v in of(msgs, "PARAM_VALUE")] == [9.5, 9.5]  # unchanged, twice
    texts = [m.text for m in of(msgs, "STATUSTEXT")]
    assert any("finite" in t for t in texts) and any("outside" in t for t in texts)
    b.send(ml.MAVLink_param_set_message(2, 1, b"FL_SIG2_X", 3.0, ml.MAV_PARAM_TYPE_REAL32))  # another vehicle's
    assert not of(b.tick(), "PARAM_VALUE") and b.ap.controller.sigma2[0] == 9.5


# --- FTP ----------------------------------------------------------------------------------------


def ftp_request(seq: int, session: int, opcode: int, path: bytes = b"") -> Any:
    payload = ftp.HEADER.pack(seq, session, opcode, len(path), 0, 0, 0, 0) + path
    return ml.MAVLink_file_transfer_protocol_message(0, 1, 1, list(payload.ljust(251, b"\x00")))


@pytest.mark.parametrize("opcode,reply,error", [
    (4, ftp.OP_NAK, ftp.ERR_FILE_NOT_FOUND),  # OpenFileRO @PARAM/param.pck, MAVProxy's first move
    (3, ftp.OP_NAK, ftp.ERR_FILE_NOT_FOUND),  # ListDirectory
    (15, ftp.OP_NAK, ftp.ERR_INVALID_SESSION),  # BurstReadFile without an open session
    (1, ftp.OP_ACK, None),  # TerminateSession
    (99, ftp.OP_NAK, ftp.ERR_UNKNOWN_COMMAND),
])
def test_ftp_is_refused_at_once_in_the_spec_format(opcode, reply, error):
    b = Bench()
    b.send(ftp_request(41, 7, opcode, b"@PARAM/param.pck?withdefaults=1"))
    (m,) = of(b.tick(), "FILE_TRANSFER_PROTOCOL")
    assert (m.target_system, m.target_component) == (255, 190)
    seq, session, op, size, req_op, *_ = struct.unpack("<HBBBBBBI", bytes(m.payload[:12]))
    assert (seq, session, op, req_op) == (42, 7, reply, opcode)
    assert (size, bytes(m.payload[12:13])) == ((1, bytes([error])) if error is not None else (0, b"\x00"))


# --- identity and the QGC handshake ---------------------------------------------------------------


def test_request_message_answers_after_the_ack():
    b = Bench()
    msgs = b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    kinds = [m.get_type() for m in msgs if m.get_type() in ("COMMAND_ACK", "AUTOPILOT_VERSION")]
    assert kinds == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    av = of(msgs, "AUTOPILOT_VERSION")[0]
    must = (ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | ml.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | ml.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | ml.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)
    never = (ml.MAV_PROTOCOL_CAPABILITY_FTP | ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
             | ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST | ml.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT)
    assert av.capabilities & must == must and not av.capabilities & never
    assert av.flight_sw_version >> 8 != 0 and av.uid != 0
    missions = all(m in HANDLERS for m in ("MISSION_REQUEST_LIST", "MISSION_COUNT", "MISSION_ITEM_INT"))
    assert bool(av.capabilities & ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT) == missions
    assert bool(av.capabilities & ml.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE) == missions  # (mission/fence.py)
    assert bool(av.capabilities & ml.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY) == missions  # (mission/rally.py)


def test_version_encoding():
    assert encode_version("0.1.0") == (1 << 16) | ml.FIRMWARE_VERSION_TYPE_OFFICIAL
    assert encode_version("1.2.3rc1") == 0x01020300 | ml.FIRMWARE_VERSION_TYPE_RC
    assert encode_version("1.2.3.dev4") & 0xFF == ml.FIRMWARE_VERSION_TYPE_DEV


def test_protocol_version_and_the_deprecated_requests():
    b = Bench()
    msgs = b.command(ml.MAV_CMD_REQUEST_MESSAGE, 300)
    (pv,) = of(msgs, "PROTOCOL_VERSION")
    assert (pv.version, pv.min_version, pv.max_version) == (200, 100, 200)
    assert ml.MAVLink_protocol_version_message.crc_extra == 217  # as mavlink/mavlink defines it
    msgs = b.command(ml.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)
    assert ack_result(msgs, ml.MAV_CMD_REQUEST_PROTOCOL_VERSION) == 0 and of(msgs, "PROTOCOL_VERSION")
    msgs = b.command(ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack_result(msgs, ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES) == 0 and of(msgs, "AUTOPILOT_VERSION")
    msgs = b.command(ml.MAV_CMD_GET_HOME_POSITION)
    assert ack_result(msgs, ml.MAV_CMD_GET_HOME_POSITION) == 0 and of(msgs, "HOME_POSITION")
    msgs = b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack_result(msgs, ml.MAV_CMD_REQUEST_MESSAGE) == 0 and of(msgs, "HOME_POSITION")


@pytest.mark.parametrize("msg_id", [395, 397])  # COMPONENT_INFORMATION, COMPONENT_METADATA
def test_component_metadata_is_refused_quietly(msg_id):
    msgs = Bench().command(ml.MAV_CMD_REQUEST_MESSAGE, msg_id)
    assert ack_result(msgs, ml.MAV_CMD_REQUEST_MESSAGE) == ml.MAV_RESULT_UNSUPPORTED
    assert not of(msgs, "STATUSTEXT")


@pytest.mark.parametrize("cmd", [ml.MAV_CMD_DO_MOTOR_TEST, ml.MAV_CMD_PREFLIGHT_CALIBRATION,
                                 ml.MAV_CMD_REQUEST_CAMERA_INFORMATION, 31999])
def test_every_unsupported_command_gets_unsupported(cmd):
    assert ack_result(Bench().command(cmd, 1), cmd) == ml.MAV_RESULT_UNSUPPORTED


def test_available_modes_current_mode_and_standard_mode_commands():
    b = Bench()
    msgs = b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AVAILABLE_MODES, 0)
    modes = of(msgs, "AVAILABLE_MODES")
    n = modes[0].number_modes
    assert [m.mode_index for m in modes] == list(range(1, n + 1))
    names = {m.mode_name: m for m in modes}
    assert {"POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND"} <= set(names)
    assert names["AUTO.LAND"].standard_mode == ml.MAV_STANDARD_MODE_LAND
    assert names["AUTO.LOITER"].custom_mode == (4 << 16) | (3 << 24)
    assert len({m.standard_mode for m in modes if m.standard_mode}) == sum(1 for m in modes if m.standard_mode)
    (one,) = of(b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AVAILABLE_MODES, 2), "AVAILABLE_MODES")
    assert one.mode_index == 2
    assert ack_result(b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AVAILABLE_MODES, n + 1),
                      ml.MAV_CMD_REQUEST_MESSAGE) == ml.MAV_RESULT_DENIED
    # CURRENT_MODE: streamed, and sent at once when the mode changes
    assert "CURRENT_MODE" in STREAMS and STREAMS["CURRENT_MODE"][0] == 1.0
    b.tick(300)
    b.ap.commander.state = b.ap.state
    msgs = b.command(ml.MAV_CMD_DO_SET_STANDARD_MODE, ml.MAV_STANDARD_MODE_LAND)
    assert ack_result(msgs, ml.MAV_CMD_DO_SET_STANDARD_MODE) == ml.MAV_RESULT_ACCEPTED
    assert of(msgs, "CURRENT_MODE")[-1].standard_mode == ml.MAV_STANDARD_MODE_LAND
    msgs = b.command(ml.MAV_CMD_DO_SET_STANDARD_MODE, ml.MAV_STANDARD_MODE_CRUISE)
    assert ack_result(msgs, ml.MAV_CMD_DO_SET_STANDARD_MODE) == ml.MAV_RESULT_FAILED


def test_arm_and_disarm_as_mavsdk_sends_them_and_forced_arming():
    """MAVSDK's arm and disarm send param2 as NaN ("not forced"): the disarm was refused ("cannot convert float
    NaN to integer"), so MAVSDK could not disarm on the ground. A forced arm (PX4's 21196, ArduPilot's 2989)
    skips the pre-arm checks: tilted on the ground, a plain arm is refused and a forced one accepted. A
    REQUEST_MESSAGE for AVAILABLE_MODES with param2 NaN asks for every mode."""
    b = Bench()
    b.tick(10)
    arm = ml.MAV_CMD_COMPONENT_ARM_DISARM
    assert ack_result(b.command(arm, 1, math.nan, math.nan), arm) == ml.MAV_RESULT_ACCEPTED
    assert b.ap.commander.status.armed
    assert ack_result(b.command(arm, 0, math.nan, math.nan), arm) == ml.MAV_RESULT_ACCEPTED
    assert not b.ap.commander.status.armed
    modes = of(b.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AVAILABLE_MODES, math.nan), "AVAILABLE_MODES")
    assert modes and len(modes) == modes[0].number_modes

    gear = load_airframe("tilt_tri_2dof").vehicle.gear_height_m
    roll = math.radians(70.0)  # on its side, beyond FD_FAIL_R
    b.ap.on_sim_message(ml.MAVLink_tri_local_truth_message(0, 0.0, 0.0, -gear, 0.0, 0.0, 0.0, 1,
                                                           [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]))
    b.tick(2)
    msgs = b.command(arm, 1, math.nan)
    assert ack_result(msgs, arm) == ml.MAV_RESULT_DENIED and not b.ap.commander.status.armed
    assert any("tilted" in m.text for m in of(msgs, "STATUSTEXT"))
    for magic in (21196, 2989):
        msgs = b.command(arm, 1, magic)
        assert ack_result(msgs, arm) == ml.MAV_RESULT_ACCEPTED and b.ap.commander.status.armed, magic
        assert any("forced" in m.text for m in of(msgs, "STATUSTEXT"))
        assert ack_result(b.command(arm, 0, 21196), arm) == ml.MAV_RESULT_ACCEPTED


def test_no_onboard_logs_is_said_at_once_and_termination_latches():
    """LOG_REQUEST_LIST gets the one LOG_ENTRY of "no logs" (id 0, num_logs 0; QGC and MAVSDK retried into a
    time-out); LOG_REQUEST_DATA an empty LOG_DATA. MAV_CMD_DO_FLIGHTTERMINATION stops the motors and arming is
    refused until a restart, forced or not; param1 0 terminates nothing."""
    b = Bench()
    b.send(ml.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    (entry,) = of(b.tick(), "LOG_ENTRY")
    assert (entry.id, entry.num_logs, entry.size) == (0, 0, 0)
    b.send(ml.MAVLink_log_request_data_message(1, 1, 3, 0, 90))
    (data,) = of(b.tick(), "LOG_DATA")
    assert data.id == 3 and data.count == 0
    b.tick(10)
    arm, term = ml.MAV_CMD_COMPONENT_ARM_DISARM, ml.MAV_CMD_DO_FLIGHTTERMINATION
    assert ack_result(b.command(arm, 1), arm) == ml.MAV_RESULT_ACCEPTED
    assert ack_result(b.command(term, 0), term) == ml.MAV_RESULT_ACCEPTED and b.ap.commander.status.armed
    msgs = b.command(term, 1)
    assert ack_result(msgs, term) == ml.MAV_RESULT_ACCEPTED and not b.ap.commander.status.armed
    assert any("flight terminated" in m.text for m in of(msgs, "STATUSTEXT"))
    for magic in (0, 21196):
        assert ack_result(b.command(arm, 1, magic), arm) == ml.MAV_RESULT_DENIED
    assert not b.ap.commander.status.armed


def test_gps_raw_int_reports_the_receivers_fix_and_its_loss():
    """GPS_RAW_INT (QGC's GPS indicator, MAVSDK's gps_info, MAVProxy's status line) mirrors the simulator's
    HIL_GPS: none was sent, and MAVSDK read no fix and 0 satellites all flight. A receiver silent for over
    1 s of vehicle time is reported as NO_FIX; before its first fix nothing is sent."""
    b = Bench()
    assert not of(b.tick(130), "GPS_RAW_INT")  # 2 Hz, but no GPS yet
    fix = ml.MAVLink_hil_gps_message(b.time_us, 3, 473977420, 85455940, 12345, 50, 80, 120, 100, -50, 10, 33450,
                                     11, 0, 0)
    b.ap.on_sim_message(fix)
    (gps,) = of(b.tick(130), "GPS_RAW_INT")[-1:]
    assert (gps.fix_type, gps.lat, gps.lon, gps.alt, gps.eph, gps.epv, gps.vel, gps.cog, gps.satellites_visible) == (
        3, 473977420, 85455940, 12345, 50, 80, 120, 33450, 11)
    assert (gps.h_acc, gps.v_acc) == (500, 800)  # eph / epv cm as mm
    gps = of(b.tick(260), "GPS_RAW_INT")[-1]  # 1.56 s after the fix, nothing new from the receiver
    assert gps.fix_type == ml.GPS_FIX_TYPE_NO_FIX and gps.satellites_visible == 0 and gps.lat == 0


def test_timesync_answers_with_our_clock_and_echoes_ts1():
    b = Bench()
    b.tick(10)
    b.send(ml.MAVLink_timesync_message(0, 123456789))
    b.send(ml.MAVLink_timesync_message(55, 66))  # somebody's answer: not for us to answer
    (ts,) = of(b.tick(), "TIMESYNC")
    assert ts.ts1 == 123456789 and ts.tc1 == b.ap.time_usec * 1000


def test_sys_status_health_bits_mavsdk_reads():
    b = Bench()
    ap = b.ap
    ap.estimator.valid = True
    st = STREAMS["SYS_STATUS"][1](ap)
    gps = ml.MAV_SYS_STATUS_SENSOR_GPS
    assert st.onboard_control_sensors_present & gps and st.onboard_control_sensors_health & gps  # global pos ok
    assert st.onboard_control_sensors_health & ml.MAV_SYS_STATUS_PREARM_CHECK  # armable
    for bit in (ml.MAV_SYS_STATUS_SENSOR_3D_GYRO, ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL, ml.MAV_SYS_STATUS_SENSOR_3D_MAG):
        assert st.onboard_control_sensors_present & bit and st.onboard_control_sensors_health & bit
    ap.estimator.valid = False
    st = STREAMS["SYS_STATUS"][1](ap)
    assert not st.onboard_control_sensors_health & (gps | ml.MAV_SYS_STATUS_PREARM_CHECK)
    # no geofence: not present, never breached (as ArduPilot reports it; MAVProxy said "fence breach")
    fence = ml.MAV_SYS_STATUS_GEOFENCE
    assert st.onboard_control_sensors_health & fence and not st.onboard_control_sensors_present & fence


def test_ardupilot_guided_needs_no_stream_and_keeps_its_target():
    b = Bench()
    b.tick(5)
    assert ack_result(b.command(ml.MAV_CMD_DO_SET_MODE, 1, 6, 0), ml.MAV_CMD_DO_SET_MODE) == ml.MAV_RESULT_DENIED
    assert ack_result(b.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1), ml.MAV_CMD_COMPONENT_ARM_DISARM) == 0
    assert ack_result(b.command(ml.MAV_CMD_DO_SET_MODE, 1, 4, 0), ml.MAV_CMD_DO_SET_MODE) == 0  # MAVProxy GUIDED
    st = b.ap.commander.status
    assert st.mode.label == "OFFBOARD" and not st.flying  # armed in GUIDED on the ground is no take-off
    st.flying = True  # as if airborne: one target, then silence
    b.send(ml.MAVLink_set_position_target_local_ned_message(0, 1, 1, 8, 3576, 1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    b.tick(500)  # 2 s, twice the offboard-loss timeout
    assert st.mode.label == "OFFBOARD" and b.ap.navigator.position_goal.pos_ned[0] == pytest.approx(1.0)


def test_a_refused_mode_is_named_as_the_stations_autopilot_names_it():
    """The vehicle that cannot hover refuses a hold, and says so in the asking station's words: ArduCopter's
    GUIDED and CIRCLE to one that speaks ArduPilot's modes (MAVProxy's `mode GUIDED`, DroneKit's SET_MODE),
    PX4's OFFBOARD and ORBIT to the others (MAVSDK, QGC)."""
    b = Bench(airframe="skew_tri_3in")
    b.tick(5)

    def refusal(msg: Any, mav: Any) -> str:
        b.send(msg, mav=mav)
        out = b.tick()
        return "".join(m.text for m in of(out, "STATUSTEXT"))

    mavproxy, mavsdk, dronekit = new_mav(255, 190), new_mav(245, 190), new_mav(250, 0)
    guided = refusal(ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0), mavproxy)
    assert guided.startswith("GUIDED refused: no hover equilibrium") and guided.endswith("(DO_ORBIT, CIRCLE)")
    offboard = refusal(ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0), mavsdk)
    assert offboard.startswith("OFFBOARD refused: no hover equilibrium") and offboard.endswith("(DO_ORBIT, ORBIT)")
    loiter = refusal(ml.MAVLink_set_mode_message(1, 1, 5), dronekit)  # SET_MODE LOITER, as DroneKit sends it
    assert loiter.startswith("LOITER refused: no hover equilibrium") and loiter.endswith("(DO_ORBIT, CIRCLE)")
    # a command that is no mode number names modes in the style the station has shown (MAVProxy: ArduPilot's)
    hold = ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_DO_SET_STANDARD_MODE, 0,
                                           ml.MAV_STANDARD_MODE_POSITION_HOLD, 0, 0, 0, 0, 0, 0)
    text = refusal(hold, mavproxy)
    assert text.endswith("(DO_ORBIT, CIRCLE)") and "POS" in text[:8]
    assert refusal(hold, mavsdk).endswith("(DO_ORBIT, ORBIT)")
    assert b.ap.commander.status.mode.label == "AUTO.LOITER"  # refused: nothing changed (on the ground, disarmed)
    assert not b.ap.commander.ardupilot_names()  # only while the station's message is handled


def test_rc_channels_report_the_sticks_flown_from_either_input():
    """RC_CHANNELS (DroneKit's vehicle.channels, MAVProxy's status, QGC's RC indicator) was never sent. It shows
    the input the sticks come from: an override's channels as sent (a channel given back at its centre), a
    joystick's axes as ArduCopter's channel pulses; with no fresh input there are no channels."""
    b = Bench()
    b.ap.commander.failsafes.wall_clock = lambda: b.ap.t  # the station's clock runs with the vehicle's here
    (rc,) = of(b.tick(63), "RC_CHANNELS")[-1:]  # 4 Hz
    assert rc.chancount == 0 and rc.chan1_raw == rc.chan18_raw == 65535 and rc.rssi == 255
    override = [1600, 65535, 1700, 0] + [65535] * 4  # roll, (pitch as it is), throttle, yaw given back
    b.send(ml.MAVLink_rc_channels_override_message(1, 1, *override))
    rc = of(b.tick(63), "RC_CHANNELS")[-1]
    assert rc.chancount == 4
    assert [rc.chan1_raw, rc.chan2_raw, rc.chan3_raw, rc.chan4_raw, rc.chan5_raw] == [1600, 1500, 1700, 1500, 65535]
    b.send(ml.MAVLink_rc_channels_override_message(1, 1, *[65535] * 5, 1900, 65535, 65535))  # channel 6 alone
    rc = of(b.tick(63), "RC_CHANNELS")[-1]
    assert rc.chancount == 8 and [rc.chan1_raw, rc.chan5_raw, rc.chan6_raw, rc.chan9_raw] == [1600, 65535, 1900, 65535]
    # MANUAL_CONTROL: x forward, y right, z throttle 0..1000 about 500, r yaw; forward is a low channel 2
    b.send(ml.MAVLink_manual_control_message(1, 500, -1000, 750, 200, 0))
    rc = of(b.tick(63), "RC_CHANNELS")[-1]
    assert [rc.chan1_raw, rc.chan2_raw, rc.chan3_raw, rc.chan4_raw] == [1000, 1250, 1750, 1600]
    rc = of(b.tick(250), "RC_CHANNELS")[-1]  # 1 s: past COM_RC_LOSS_T (0.5 s) on both clocks
    assert rc.chancount == 0 and rc.chan1_raw == 65535
    # an override of channels 5-8 alone (DroneKit's vehicle.channels.overrides = {'5': 1800}): reported, 1-4 at
    # their centre; it was not reported at all (no stick fresh). Gone after RC_OVERRIDE_TIME (3 s).
    b.send(ml.MAVLink_rc_channels_override_message(1, 1, *[65535] * 4, 1800, 65535, 65535, 65535))
    rc = of(b.tick(63), "RC_CHANNELS")[-1]
    assert rc.chancount == 8 and [rc.chan1_raw, rc.chan3_raw, rc.chan5_raw, rc.chan6_raw] == [1500, 1500, 1800, 65535]
    rc = of(b.tick(750), "RC_CHANNELS")[-1]
    assert rc.chancount == 0 and rc.chan5_raw == 65535


def test_a_stream_request_the_ardupilot_way_makes_the_station_an_ardupilot_one():
    """REQUEST_DATA_STREAM (MAVProxy and DroneKit send it on connecting, PX4's stations never) marks the station
    as speaking ArduPilot's numbers before it sends any: its DO_SET_MODE 6 is ArduCopter's RTL, not PX4's
    OFFBOARD. A number neither table flies teaches nothing: ALT_HOLD (2, PX4's ALTCTL too), refused, turned
    MAVProxy into a PX4 station. A stream request for another system changes nothing."""
    b = Bench()
    b.tick(5)
    mavproxy, other = new_mav(255, 190), new_mav(255, 191)

    def texts(msg: Any, mav: Any) -> str:
        b.send(msg, mav=mav)
        return "".join(m.text for m in of(b.tick(), "STATUSTEXT"))

    def set_mode(main: int) -> Any:
        return ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_DO_SET_MODE, 0, 1, main, 0, 0, 0, 0, 0)

    assert texts(ml.MAVLink_request_data_stream_message(7, 1, 0, 4, 1), other) == ""  # for system 7
    assert texts(ml.MAVLink_request_data_stream_message(0, 0, 0, 4, 1), mavproxy) == ""  # DroneKit's (0, 0)
    assert texts(set_mode(2), mavproxy) == "mode refused: unknown mode 2/0"
    assert texts(set_mode(6), mavproxy) == "RTL refused: not flying"  # ArduCopter's 6, on the ground
    assert b.ap.commander.status.mode.label == "AUTO.LOITER"
    # the other station (no stream request, no number yet) is PX4's: its 6 is OFFBOARD (no setpoints streamed)
    assert texts(set_mode(6), other) == "offboard refused: stream setpoints first"


def test_vfr_hud_speed_heading_altitude_climb_and_throttle():
    """VFR_HUD (MAVProxy's console, QGC's values, DroneKit's groundspeed) was never sent. Its numbers from the
    estimate: the horizontal speed, the heading in whole degrees 0..359, the altitude above mean sea level (home
    at 488 m AMSL), the climb upwards; the throttle 0 disarmed, and on the torque-driven rotors of paper 002's
    vehicle their measured speed over max_speed_rad_s (their commands are torques, braking ones included)."""
    from autopilot.gcs.hud_telemetry import throttle_percent

    for airframe in ("tilt_tri_2dof", "skew_tri_3in"):
        af = load_airframe(airframe)
        ap = Autopilot(af, GcsLink([MemoryTransport()]), home=(47.397742, 8.545594, 488.0),
                       estimator_name="ground_truth")
        yaw = -0.01  # just west of north: 359 deg
        q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        ap.on_sim_message(ml.MAVLink_tri_local_truth_message(0, 1.0, 2.0, -3.0, 3.0, 4.0, -1.0, 1, q))
        ap.tick(4000)
        hud = STREAMS["VFR_HUD"][1](ap)
        assert (hud.groundspeed, hud.airspeed, hud.heading, hud.throttle) == (5.0, 5.0, 359, 0)
        assert hud.alt == pytest.approx(491.0) and hud.climb == pytest.approx(1.0)
        if af.motor.torque_driven:
            nan3 = [math.nan] * 3
            ap.on_sim_message(ml.MAVLink_tri_actuator_state_message(4000, nan3, [1000.0, -1200.0, 800.0], nan3, nan3,
                                                                    nan3, nan3, nan3, nan3, nan3))
            assert ap.commander.arm(ap.t, force=True)[0] == ml.MAV_RESULT_ACCEPTED
            assert throttle_percent(ap) == 50  # mean |speed| 1000 rad/s of 2000
