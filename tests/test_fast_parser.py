"""The lean sim-link decoder gives what pymavlink gives, whatever the chunking and garbage."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav
from mavlink_dialect.fast_parser import FastParser, plannable

HOT = [ml.MAVLink_hil_sensor_message, ml.MAVLink_hil_state_quaternion_message, ml.MAVLink_tri_local_truth_message,
       ml.MAVLink_tri_actuator_state_message, ml.MAVLink_hil_actuator_controls_message]
f32 = st.floats(-1e6, 1e6, width=32)


def random_message(draw):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return ml.MAVLink_hil_sensor_message(draw(st.integers(0, 2**60)), *[draw(f32) for _ in range(13)],
                                             draw(st.integers(0, 2**31)), draw(st.integers(0, 255)))
    if kind == 1:
        return ml.MAVLink_hil_state_quaternion_message(
            draw(st.integers(0, 2**60)), [draw(f32) for _ in range(4)], *[draw(f32) for _ in range(3)],
            *[draw(st.integers(-2**31, 2**31 - 1)) for _ in range(3)],
            *[draw(st.integers(-32768, 32767)) for _ in range(3)], *[draw(st.integers(0, 65535)) for _ in range(2)],
            *[draw(st.integers(-32768, 32767)) for _ in range(3)])
    if kind == 2:
        return ml.MAVLink_tri_local_truth_message(draw(st.integers(0, 2**60)), *[draw(f32) for _ in range(6)],
                                                  draw(st.integers(0, 1)))
    if kind == 3:
        arr = [[draw(st.one_of(f32, st.just(math.nan))) for _ in range(3)] for _ in range(9)]
        return ml.MAVLink_tri_actuator_state_message(draw(st.integers(0, 2**60)), *arr)
    if kind == 4:
        return ml.MAVLink_hil_actuator_controls_message(draw(st.integers(0, 2**60)), [draw(f32) for _ in range(16)],
                                                        draw(st.integers(0, 255)), draw(st.integers(0, 2**60)))
    return ml.MAVLink_statustext_message(4, b"not hot", 0, 0)


def fields(m):
    out = []
    for k in m.get_fieldnames():
        v = getattr(m, k)
        vals = v if isinstance(v, list) else [v]
        out.append(tuple("nan" if isinstance(x, float) and math.isnan(x) else x for x in vals))
    return (m.get_type(), m.get_srcSystem(), m.get_srcComponent(), tuple(out))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_same_messages_as_pymavlink(data):
    mav = new_mav(1, 25)
    msgs = [random_message(data.draw) for _ in range(data.draw(st.integers(1, 8)))]
    frames = [bytes(m.pack(mav)) for m in msgs]
    stream = b""
    for f in frames:
        stream += data.draw(st.sampled_from([b"", b"\x00\x13", b"\xfd\x03xyz", b"\xfd"])) + f
    # a lone marker in the garbage reads as a header claiming up to 280 bytes: as with pymavlink,
    # the frames behind it come out once later traffic has shown its CRC to be false
    stream += bytes(300)
    fast = FastParser(HOT, new_mav(1, 1))
    got = []
    k = 0
    while k < len(stream):
        n = data.draw(st.integers(1, 64))
        got += fast.parse_buffer(stream[k:k + n])
        k += n
    good = [fields(m) for m in got if m.get_type() != "BAD_DATA"]
    expected = [fields(m) for m in new_mav(1, 1).parse_buffer(b"".join(frames))]
    assert good == expected


NUMERIC_TYPES = sorted((cls for cls in ml.mavlink_map.values() if plannable(cls)), key=lambda c: c.id)


def raw_frame(cls, payload: bytes, seq: int) -> bytes:
    """pymavlink's own framing of a raw payload (trailing zeros trimmed, CRC_EXTRA in the checksum)."""
    msg = cls.__new__(cls)
    ml.MAVLink_message.__init__(msg, cls.id, cls.msgname)
    mav = new_mav(7, 42)
    mav.seq = seq
    return bytes(msg._pack(mav, cls.crc_extra, payload))


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_every_numeric_type_decodes_as_pymavlink_does(data):
    """The ground station's mode (FastParser(None, ...)): any type without char fields, planned when first
    seen, gives pymavlink's fields, ids and sequence; a type with char fields goes to pymavlink itself."""
    picks = [data.draw(st.sampled_from(NUMERIC_TYPES + [ml.MAVLink_statustext_message])) for _ in range(6)]
    frames = []
    for k, cls in enumerate(picks):
        size = cls.unpacker.size
        payload = data.draw(st.binary(min_size=size, max_size=size))
        if cls is ml.MAVLink_statustext_message:
            payload = bytes([4]) + b"char fields".ljust(50, b"\0") + bytes(size - 51)
        frames.append(raw_frame(cls, payload, k * 51 % 256))
    fast = FastParser(None, new_mav(1, 1))
    got = [m for f in frames for m in fast.parse_buffer(f)]
    expected = [m for f in frames for m in new_mav(1, 1).parse_buffer(f) or []]
    assert [fields(m) for m in got] == [fields(m) for m in expected]
    assert [m.get_seq() for m in got] == [m.get_seq() for m in expected]
    assert [bytes(m.get_msgbuf()) for m in got] == frames
    # the instance field mavutil files by, and the rest of what pymavlink's decode sets, read as mavutil reads it
    assert [private(m, e) for m, e in zip(got, expected, strict=True)] == [private(e, e) for e in expected]
    assert all(isinstance(m, type(e)) and m.get_type() == e.get_type() for m, e in zip(got, expected, strict=True))


def private(m, like):
    """What pymavlink's decode sets on ``like`` besides its fields, header and frame (and _payload and _crc, which
    the lean parser leaves None: nothing in mavutil reads them), as attributes of m (the lean parser's message
    holds the ones common to every frame of its type on a subclass of the type)."""
    skip = ("_header", "_msgbuf", "_payload", "_crc")
    return {k: getattr(m, k) for k in vars(like) if k.startswith("_") and k not in skip}


def test_lean_messages_pickle_as_pymavlinks_and_share_one_type_per_message_type():
    """A decoded message is an instance of one subclass of its type, the same for every parser, and pickles
    (multiprocessing, a user's cache) as the pymavlink message it stands for."""
    import pickle

    msg = ml.MAVLink_hil_sensor_message(123, *[0.25] * 13, 0x1FFF, 0)
    frame = bytes(msg.pack(new_mav(1, 1)))
    a, b = (FastParser(None, new_mav(1, 1)).parse_buffer(frame)[0] for _ in range(2))
    assert type(a) is type(b) and isinstance(a, ml.MAVLink_hil_sensor_message)
    back = pickle.loads(pickle.dumps(a))
    assert type(back) is ml.MAVLink_hil_sensor_message
    assert back == a and fields(back) == fields(a) and back.get_type() == "HIL_SENSOR"
    assert back._instance_field == a._instance_field and bytes(back.get_msgbuf()) == frame
