"""Tests for mavlink_dialect: id/name clashes, reproducible generation, round trips, mavutil over UDP."""

from __future__ import annotations

import math
import os
import socket
import struct
import subprocess
import sys
from pathlib import Path

import pytest

import mavlink_dialect
from mavlink_dialect import DIALECT_MESSAGE_IDS, mavlink, mavutil_connection, new_mav
from mavlink_dialect.generate import DEFAULT_OUTPUT, DIALECT_XML, generate, pymavlink_v20_dir

NAN = float("nan")

EXPECTED_MESSAGES = {
    "TRI_LOCAL_TRUTH",
    "TRI_CIRCLE_STATUS",
    "TRI_ACTUATOR_STATE",
    "TRI_ALLOCATION_STATUS",
    "TRI_DISTURBANCE_ESTIMATE",
    "TRI_CONTROLLER_STATUS",
    "TRI_SIM_FAULT",
    "TRI_SIM_STATUS",
    "TRI_ACTUATOR_HEALTH",
    "PROTOCOL_VERSION",  # a standard message missing from the pymavlink copy of the XML, carried here
    "EKF_STATUS_REPORT",  # ArduPilot's, for the ground stations that speak ArduPilot's (ARDUPILOT_COPIES)
}


# --------------------------------------------------------------------------------------------------
# helpers


def _parse_tree(root_xml: Path):
    """Parse root_xml and, transitively, everything it includes. Returns list of MAVXML."""
    from pymavlink.generator import mavparse

    seen: dict[str, object] = {}
    todo = [root_xml.resolve()]
    while todo:
        path = todo.pop()
        if str(path) in seen:
            continue
        x = mavparse.MAVXML(str(path), mavparse.PROTOCOL_2_0)
        seen[str(path)] = x
        todo.extend((path.parent / inc).resolve() for inc in x.include)
    return list(seen.values())


def _f32(v: float) -> float:
    """v as it survives a float32 field."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


def _same(a, b) -> bool:
    if isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) if math.isnan(b) else a == _f32(b)
    return a == b


def _roundtrip(msg):
    """Pack msg as system 42/component 1, parse with a second MAVLink object; returns (bytes, decoded)."""
    tx = new_mav(42, 1)
    buf = msg.pack(tx)
    rx = new_mav(255, 190)
    decoded = rx.parse_buffer(buf)
    assert decoded is not None and len(decoded) == 1, f"{msg.get_type()} did not parse back"
    assert rx.total_receive_errors == 0
    return buf, decoded[0]


@pytest.fixture(scope="module")
def pymavlink_all_tree():
    return _parse_tree(pymavlink_v20_dir() / "all.xml")


@pytest.fixture(scope="module")
def dialect_xml():
    from pymavlink.generator import mavparse

    return mavparse.MAVXML(str(DIALECT_XML), mavparse.PROTOCOL_2_0)


# --------------------------------------------------------------------------------------------------
# (a) no clashes with pymavlink's all.xml (and everything it includes)


def test_all_xml_tree_really_parsed(pymavlink_all_tree):
    names = {os.path.basename(x.filename) for x in pymavlink_all_tree}
    # sanity: the include walk reached the dialects we claim to check against
    assert {"all.xml", "common.xml", "standard.xml", "minimal.xml", "ardupilotmega.xml"} <= names
    assert sum(len(x.message) for x in pymavlink_all_tree) > 300


# ArduPilot's messages the dialect carries a copy of (for ground stations that speak ArduPilot's), field for field:
# the one id and name the dialect may share with all.xml, checked to be the same message on the wire below
ARDUPILOT_COPIES = {"EKF_STATUS_REPORT"}


def test_message_ids_do_not_clash(pymavlink_all_tree, dialect_xml):
    taken = {}
    for x in pymavlink_all_tree:
        for m in x.message:
            taken.setdefault(m.id, []).append(f"{m.name} ({os.path.basename(x.filename)})")
    clashes = {m.name: taken[m.id] for m in dialect_xml.message if m.id in taken and m.name not in ARDUPILOT_COPIES}
    assert not clashes, f"dialect message ids already used: {clashes}"


def test_message_names_do_not_clash(pymavlink_all_tree, dialect_xml):
    taken = {m.name for x in pymavlink_all_tree for m in x.message}
    assert not ({m.name for m in dialect_xml.message} & taken) - ARDUPILOT_COPIES


@pytest.mark.parametrize("name", sorted(ARDUPILOT_COPIES))
def test_ardupilot_copies_are_ardupilots_message_on_the_wire(name):
    """Same id, fields, wire order and CRC extra as pymavlink's ardupilotmega module: ArduPilot's ground
    stations decode our frame as theirs, byte for byte."""
    from pymavlink.dialects.v20 import ardupilotmega as apm

    ours = getattr(mavlink, f"MAVLink_{name.lower()}_message")
    theirs = getattr(apm, f"MAVLink_{name.lower()}_message")
    assert (ours.id, ours.crc_extra, ours.fieldnames, ours.ordered_fieldnames, ours.fieldtypes) == (
        theirs.id, theirs.crc_extra, theirs.fieldnames, theirs.ordered_fieldnames, theirs.fieldtypes)
    args = [7] + [0.25 * (k + 1) for k in range(len(ours.fieldnames) - 1)]
    frame = bytes(ours(*args).pack(new_mav(1, 1)))
    assert frame == bytes(theirs(*args).pack(apm.MAVLink(None, srcSystem=1, srcComponent=1)))
    decoded = apm.MAVLink(None).parse_buffer(frame)
    assert decoded is not None and decoded[0].get_type() == name and decoded[0].flags == 7


EXTENDED_ENUMS = {"MAV_CMD"}  # standard enums the dialect adds entries to, as ardupilotmega.xml does


def test_enum_names_do_not_clash(pymavlink_all_tree, dialect_xml):
    taken_enums = {e.name for x in pymavlink_all_tree for e in x.enum}
    taken_entries = {en.name for x in pymavlink_all_tree for e in x.enum for en in e.entry}
    ours = {e.name for e in dialect_xml.enum} - EXTENDED_ENUMS
    our_entries = {en.name for e in dialect_xml.enum for en in e.entry if not en.end_marker}
    assert ours == {"TRI_FAULT_TYPE", "TRI_CONTROLLER_TYPE"}
    assert not (ours & taken_enums), f"enum names clash: {ours & taken_enums}"
    assert not (our_entries & taken_entries), f"enum entry names clash: {our_entries & taken_entries}"


def test_extended_enum_values_do_not_clash(pymavlink_all_tree, dialect_xml):
    for name in EXTENDED_ENUMS:
        taken = {en.value: en.name for x in pymavlink_all_tree for e in x.enum if e.name == name
                 for en in e.entry if not en.end_marker}
        ours = [en for e in dialect_xml.enum if e.name == name for en in e.entry if not en.end_marker]
        assert ours, f"the dialect no longer extends {name}"
        clashes = {en.name: taken[en.value] for en in ours if en.value in taken}
        assert not clashes, f"{name} values already used: {clashes}"
    assert mavlink.MAV_CMD_TRI_DO_SET_ATTITUDE == 47000


def test_dialect_message_ids_export(dialect_xml):
    assert set(DIALECT_MESSAGE_IDS) == EXPECTED_MESSAGES
    assert {m.name: m.id for m in dialect_xml.message} == DIALECT_MESSAGE_IDS
    ids = sorted(i for n, i in DIALECT_MESSAGE_IDS.items() if n.startswith("TRI_"))
    assert ids == list(range(ids[0], ids[0] + len(ids))), "ids should be one contiguous block"
    for name, msgid in DIALECT_MESSAGE_IDS.items():
        assert getattr(mavlink, f"MAVLINK_MSG_ID_{name}") == msgid
        assert mavlink.mavlink_map[msgid].msgname == name


def test_every_field_documented(dialect_xml):
    for m in dialect_xml.message:
        assert m.description.strip(), m.name
        for f in m.fields:
            assert f.description.strip(), f"{m.name}.{f.name} has no description"


def test_enum_values():
    faults = ["CLEAR_ALL", "DISTURBANCE_PROFILE", "MOTOR_EFFICIENCY", "SERVO_STUCK", "WIND", "GPS_LOSS",
              "MAG_DISTURBANCE", "BARO_STEP"]
    assert [getattr(mavlink, "TRI_FAULT_" + n) for n in faults] == [0, 1, 2, 3, 4, 5, 6, 7]
    controllers = ["FEEDBACK_LINEARIZATION", "PID", "HINF_LOOP_SHAPING", "OUTPUT_ZEROING"]
    assert [getattr(mavlink, "TRI_CONTROLLER_" + n) for n in controllers] == [1, 2, 3, 4]


# --------------------------------------------------------------------------------------------------
# (b) reproducible generation


def test_regeneration_is_byte_identical(tmp_path):
    committed = DEFAULT_OUTPUT.read_bytes()
    out = generate(tmp_path / "trirotor.py")
    assert out.read_bytes() == committed, (
        "mavlink_dialect/trirotor.py is stale or generation is not reproducible; "
        "run `python -m mavlink_dialect.generate`"
    )
    # the output file's name must not leak into the module (DIALECT comes from mavgen's output name)
    other = generate(tmp_path / "sub" / "other_name.py")
    assert other.read_bytes() == committed
    text = committed.decode("utf-8")
    assert 'DIALECT = "trirotor"' in text
    assert str(tmp_path) not in text


# --------------------------------------------------------------------------------------------------
# (c) every dialect message round-trips with MAVLink 2 framing

SAMPLES = {
    "TRI_LOCAL_TRUTH": dict(time_usec=1_234_567_890_123, x=1.5, y=-2.25, z=-10.125,
                            vx=0.1, vy=-0.2, vz=0.3, on_ground=1, q=[0.5, -0.5, 0.5, 0.5],
                            rollspeed=0.25, pitchspeed=-0.5, yawspeed=1.0),
    "TRI_ACTUATOR_STATE": dict(
        time_usec=2**40 + 7,
        rotor_speed_cmd=[700.0, 710.5, 720.25], rotor_speed=[699.9, 710.0, 721.0],
        thrust_cmd=[4.5, 4.75, 5.0], thrust=[4.4, 4.8, 5.1],
        tilt_a_cmd=[0.1, -0.2, 0.3], tilt_a=[0.11, -0.19, 0.29],
        tilt_b_cmd=[NAN, NAN, 0.05], tilt_b=[NAN, NAN, 0.049],
        motor_torque_cmd=[NAN, NAN, NAN],
    ),
    "TRI_ALLOCATION_STATUS": dict(
        time_usec=99, wrench_requested=[0.0, 0.5, -19.6, 0.01, -0.02, 0.003],
        wrench_achieved=[0.0, 0.4, -19.5, 0.01, -0.02, 0.0], saturated=0b100000101,
        active=0xFFFF, iterations=17, feasible=0,
    ),
    "TRI_DISTURBANCE_ESTIMATE": dict(time_usec=5, d=[0.5, -0.25, 1.0, 0.1, -0.1, 0.05], enabled=1),
    "TRI_CONTROLLER_STATUS": dict(
        time_usec=6, pos_err=[0.1, 0.2, -0.3], vel_err=[-0.01, 0.0, 0.02], att_err=[0.001, -0.002, 3.1],
        robust_margin=NAN, controller=mavlink.TRI_CONTROLLER_HINF_LOOP_SHAPING,
    ),
    "TRI_SIM_FAULT": dict(target_system=1, target_component=200, fault=mavlink.TRI_FAULT_MOTOR_EFFICIENCY,
                          index=2, value=0.35, enable=1),
    "EKF_STATUS_REPORT": dict(flags=0x3FF, velocity_variance=0.125, pos_horiz_variance=0.25, pos_vert_variance=0.5,
                              compass_variance=0.0625, terrain_alt_variance=0.0, airspeed_variance=0.0),
    "PROTOCOL_VERSION": dict(version=200, min_version=100, max_version=200, spec_version_hash=[1, 2, 3, 4, 5, 6, 7, 8],
                             library_version_hash=[0] * 8),
    "TRI_CIRCLE_STATUS": dict(time_usec=7, h=[0.001, -0.002, 0.0005], e=0.01, e_dot=-0.002, theta_d_dot=0.87,
                              u_v=0.871, radius=0.5, step=2),
    "TRI_SIM_STATUS": dict(time_usec=2**63 + 1, faults_active=(1 << 2) | (1 << 4), disturbance_active=1,
                           disturbance=[0.5, -0.25, 1.0, NAN, -0.1, 0.05], real_time_factor=0.98),
    "TRI_ACTUATOR_HEALTH": dict(time_usec=8_000_000, changed_usec=7_512_000,
                                efficiency=[0.0, 1.0, 0.6] + [NAN] * 13,
                                stuck_angle=[NAN] * 6 + [0.2] + [NAN] * 9, stuck=1 << 6, dead=1 << 0,
                                axes_given_up=0b010100, axes_lost=0b010100, uncontrollable=1),
}


def test_samples_cover_every_dialect_message():
    assert set(SAMPLES) == set(DIALECT_MESSAGE_IDS)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_dialect_message_roundtrip(name):
    cls = mavlink.mavlink_map[DIALECT_MESSAGE_IDS[name]]
    values = SAMPLES[name]
    assert list(values) == cls.fieldnames  # sample written in the XML's field order
    buf, got = _roundtrip(cls(**values))
    assert buf[0] == 0xFD  # MAVLink 2 magic
    assert int.from_bytes(buf[7:10], "little") == DIALECT_MESSAGE_IDS[name]  # 24-bit v2 msgid
    assert type(got) is cls and got.get_type() == name
    assert (got.get_srcSystem(), got.get_srcComponent()) == (42, 1)
    for field, want in values.items():
        assert _same(getattr(got, field), want), f"{name}.{field}: sent {want!r}, got {getattr(got, field)!r}"
    # the *_encode helper built from the same arguments packs to the same bytes
    encoded = getattr(new_mav(42, 1), name.lower() + "_encode")(**values)
    assert encoded.pack(new_mav(42, 1)) == buf


# --------------------------------------------------------------------------------------------------
# (d) a common.xml message through the dialect module


def test_common_message_roundtrip_and_matches_pymavlink_common():
    controls = [i / 16 - 0.5 for i in range(16)]
    args = dict(time_usec=123_456_789, controls=controls, mode=mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                flags=mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)
    buf, got = _roundtrip(mavlink.MAVLink_hil_actuator_controls_message(**args))
    assert buf[0] == 0xFD
    assert got.get_type() == "HIL_ACTUATOR_CONTROLS"
    for field, want in args.items():
        assert _same(getattr(got, field), want)
    # byte-identical to pymavlink's own common dialect (same CRC extra, same field order)
    from pymavlink.dialects.v20 import common

    ref = common.MAVLink_hil_actuator_controls_message(**args).pack(common.MAVLink(None, 42, 1))
    assert ref == buf


# --------------------------------------------------------------------------------------------------
# (e) mavutil over a real UDP pair


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_mavutil_udp_pair_receives_dialect_and_common_messages():
    port = _free_udp_port()
    conns = []
    try:
        rx = mavutil_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        conns.append(rx)
        tx = mavutil_connection(f"udpout:127.0.0.1:{port}", source_system=7, source_component=1)
        conns.append(tx)
        for c in conns:
            assert isinstance(c.mav, mavlink.MAVLink)
            assert c.WIRE_PROTOCOL_VERSION == "2.0"

        tx.mav.heartbeat_send(mavlink.MAV_TYPE_TRICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                              mavlink.MAV_STATE_ACTIVE)
        tx.mav.tri_local_truth_send(1_000_000, 1.0, 2.0, -3.0, 0.5, -0.5, 0.25, 0)

        hb = rx.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert hb is not None and hb.type == mavlink.MAV_TYPE_TRICOPTER
        msg = rx.recv_match(type="TRI_LOCAL_TRUTH", blocking=True, timeout=5)
        assert msg is not None, "TRI_LOCAL_TRUTH not received"
        assert isinstance(msg, mavlink.MAVLink_tri_local_truth_message)
        assert (msg.get_srcSystem(), msg.get_srcComponent()) == (7, 1)
        assert (msg.time_usec, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.on_ground) == (
            1_000_000, 1.0, 2.0, -3.0, 0.5, -0.5, 0.25, 0)
        assert rx.messages["TRI_LOCAL_TRUTH"] is not None
        assert rx.mav.total_receive_errors == 0
    finally:
        for c in conns:
            c.close()


def test_mavutil_dialect_resolution():
    from pymavlink import mavutil

    with pytest.raises(ValueError):
        mavutil_connection("udpout:127.0.0.1:9", 1, 1, dialect="ardupilotmega")
    # mavutil's own machinery (set_dialect(current_dialect), as auto_mavlink_version does) resolves
    # "trirotor" to our module instead of trying to regenerate it inside site-packages
    mavutil.set_dialect(mavlink_dialect.DIALECT)
    assert mavutil.mavlink is mavlink
    assert mavutil.current_dialect == "trirotor"
    assert os.environ.get("MAVLINK20") == "1"


_MAVUTIL_FIRST = """
import os, socket
from pymavlink import mavutil  # imported before mavlink_dialect and without MAVLINK20: MAVLink 1 'all'
assert mavutil.mavlink.WIRE_PROTOCOL_VERSION == "1.0"
import mavlink_dialect as md
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
port = s.getsockname()[1]
s.close()
rx = md.mavutil_connection(f"udpin:127.0.0.1:{port}", 255, 190)
tx = md.mavutil_connection(f"udpout:127.0.0.1:{port}", 7, 1)
try:
    tx.mav.tri_local_truth_send(5, 1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1)
    m = rx.recv_match(type="TRI_LOCAL_TRUTH", blocking=True, timeout=5)
    assert isinstance(m, md.mavlink.MAVLink_tri_local_truth_message), m
    assert m.time_usec == 5 and m.on_ground == 1
finally:
    rx.close()
    tx.close()
print("OK")
"""


def test_mavutil_imported_first_without_mavlink20():
    """The pitfall the package guards against: mavutil already imported in MAVLink 1 mode."""
    repo = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK20", "MAVLINK_DIALECT")}
    env["PYTHONPATH"] = os.pathsep.join([str(repo), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    proc = subprocess.run([sys.executable, "-c", _MAVUTIL_FIRST], env=env, capture_output=True,
                          text=True, timeout=60, cwd=repo)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("OK"), proc.stdout + proc.stderr
