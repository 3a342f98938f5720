"""The lean sim-link encoder gives pymavlink's bytes, frame for frame and sequence number for sequence number."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav
from mavlink_dialect.fast_packer import FramePacker
from tests.test_fast_parser import random_message

f32 = st.floats(-1e6, 1e6, width=32)


def pymavlink_frames(msgs, src_system, src_component, seq0):
    mav = new_mav(src_system, src_component)
    out = []
    for k, m in enumerate(msgs):
        mav.seq = (seq0 + k) % 256
        out.append(bytes(m.pack(mav)))
    return out


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_same_bytes_as_pymavlink(data):
    """Every hot type (arrays, NaN, trailing zero fields trimmed down to one byte) and a char type."""
    msgs = [random_message(data.draw) for _ in range(data.draw(st.integers(1, 12)))]
    ids = (data.draw(st.integers(1, 255)), data.draw(st.integers(0, 255)))
    packer = FramePacker(*ids)
    packer.seq = data.draw(st.integers(0, 255))
    expected = pymavlink_frames(msgs, *ids, packer.seq)
    assert [packer.pack(m) for m in msgs] == expected


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_packing_the_constructor_arguments_gives_the_messages_bytes(data):
    """pack_fields(cls, *args) == pack(cls(*args)) for every hot type and a char type (which it packs through
    the message), sequence numbers counted alike."""
    msgs = [random_message(data.draw) for _ in range(data.draw(st.integers(1, 12)))]
    ids = (data.draw(st.integers(1, 255)), data.draw(st.integers(0, 255)))
    by_message, by_fields = FramePacker(*ids), FramePacker(*ids)
    by_message.seq = by_fields.seq = data.draw(st.integers(0, 255))
    expected = [by_message.pack(m) for m in msgs]
    got = [by_fields.pack_fields(type(m), *constructor_arguments(m)) for m in msgs]
    assert got == expected == pymavlink_frames(msgs, *ids, (by_message.seq - len(msgs)) % 256)
    assert by_fields.seq == by_message.seq


def test_packing_the_fields_takes_the_constructors_defaults():
    """The extension fields a constructor defaults (HIL_SENSOR.id, HIL_GPS.id and yaw, TRI_LOCAL_TRUTH's q and
    rates) may be left out of pack_fields as of the constructor."""
    cases = [(ml.MAVLink_hil_sensor_message, (7, *[0.5] * 13, 0x1FFF)),
             (ml.MAVLink_hil_gps_message, (7, 3, 473977420, 85455940, 488000, 100, 100, 50, 10, -20, 5, 9000, 10)),
             (ml.MAVLink_tri_local_truth_message, (7, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3, 0))]
    by_message, by_fields = FramePacker(1, 1), FramePacker(1, 1)
    for cls, args in cases:
        assert by_fields.pack_fields(cls, *args) == by_message.pack(cls(*args))


def constructor_arguments(m):
    if isinstance(m, ml.MAVLink_statustext_message):  # the constructor takes bytes, the message holds a str
        return (m.severity, m.text.encode(), m.id, m.chunk_seq)
    return [getattr(m, name) for name in type(m).fieldnames]


def test_all_zero_payload_keeps_one_byte_and_the_sequence_wraps():
    packer = FramePacker(1, 25)
    packer.seq = 255
    zero = ml.MAVLink_hil_actuator_controls_message(0, [0.0] * 16, 0, 0)
    nan = ml.MAVLink_hil_actuator_controls_message(0, [math.nan] * 16, 0, 0)
    frames = [packer.pack(zero), packer.pack(nan)]
    assert frames == pymavlink_frames([zero, nan], 1, 25, 255)
    assert frames[0][1] == 1 and frames[1][4] == 0  # payload length 1; seq 255 then 0
    assert packer.seq == 1


def test_frames_decode_back_to_the_same_fields():
    msg = ml.MAVLink_tri_actuator_state_message(123, *([[1.5, math.nan, -2.0]] * 9))
    (back,) = new_mav(1, 1).parse_buffer(FramePacker(1, 25).pack(msg))
    assert back.get_type() == "TRI_ACTUATOR_STATE" and back.time_usec == 123
    assert back.rotor_speed[0] == 1.5 and math.isnan(back.rotor_speed[1]) and back.tilt_b[2] == -2.0
