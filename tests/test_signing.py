"""MAVLink 2 signing of the ground-station link, in process: what is admitted, what is counted."""

from __future__ import annotations

import pytest

from autopilot.gcs.signing import LinkSigning, now_timestamp
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav
from mavlink_dialect.signing_key import SigningKeyError, load_key

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def frame(msg, key: bytes | None, timestamp: int | None = None, src=(255, 190)):
    """msg as a ground station sends it (signed with key, or unsigned), parsed back as the link would."""
    tx = new_mav(*src)
    if key is not None:
        tx.signing.secret_key = key
        tx.signing.sign_outgoing = True
        tx.signing.timestamp = now_timestamp() if timestamp is None else timestamp
    (parsed,) = new_mav(1, 1).parse_buffer(msg.pack(tx))
    return parsed


def arm():
    return ml.MAVLink_command_long_message(1, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)


def test_off_admits_everything():
    s = LinkSigning()
    assert not s.enabled and s.admit(frame(arm(), None)) and s.admit(frame(arm(), OTHER))


def test_on_admits_only_the_right_key_and_counts_the_rest():
    s = LinkSigning(KEY)
    assert s.admit(frame(arm(), KEY))
    assert not s.admit(frame(arm(), None))
    assert not s.admit(frame(arm(), OTHER))
    assert (s.rejected_unsigned, s.rejected_bad_signature, s.rejected) == (1, 1, 2)
    assert s.admit(frame(ml.MAVLink_radio_status_message(200, 190, 0, 50, 40, 0, 0), None))  # allow-listed
    assert s.rejected == 2


def test_replays_and_stale_streams_are_refused():
    s = LinkSigning(KEY)
    t0 = now_timestamp()
    first = frame(arm(), KEY, timestamp=t0 + 10)
    assert s.admit(first)
    assert not s.admit(first)  # the same frame again
    assert not s.admit(frame(arm(), KEY, timestamp=t0 + 5))  # older than the stream's last
    assert not s.admit(frame(arm(), KEY, timestamp=t0 - 100 * 100_000, src=(250, 1)))  # new stream, 100 s old
    assert s.admit(frame(arm(), KEY, timestamp=t0 - 30 * 100_000, src=(251, 1)))  # 30 s: within the window


def test_a_forged_future_timestamp_does_not_lock_out_the_real_stream():
    s = LinkSigning(KEY)
    assert not s.admit(frame(arm(), OTHER, timestamp=now_timestamp() + 10**9))
    assert s.admit(frame(arm(), KEY))


def test_outgoing_frames_are_signed_and_verify_with_the_key():
    s = LinkSigning(KEY)
    tx = new_mav(1, 1)
    s.attach(tx)
    s.before_send()
    data = ml.MAVLink_heartbeat_message(15, 0, 0, 0, 0, 3).pack(tx)
    rx = new_mav(255, 190)
    rx.signing.secret_key = KEY
    (m,) = rx.parse_buffer(data)
    assert m.get_type() == "HEARTBEAT" and m._signed
    assert tx.signing.timestamp >= now_timestamp() - 100_000  # kept at the wall clock


def test_setup_signing_trust():
    s = LinkSigning()
    msg = ml.MAVLink_setup_signing_message(1, 1, list(KEY), now_timestamp())
    _, text = s.setup(frame(msg, None), ("10.1.2.3", 14550), sysid=1)
    assert not s.enabled and "refused" in text  # signing off: only from this host
    _, text = s.setup(frame(msg, None), ("127.0.0.1", 14550), sysid=1)
    assert s.enabled and s.key == KEY
    assert not s.admit(frame(ml.MAVLink_setup_signing_message(1, 1, [0] * 32, 0), None))  # unsigned: dropped
    off = frame(ml.MAVLink_setup_signing_message(1, 1, [0] * 32, 0), KEY)
    assert s.admit(off)
    s.setup(off, ("10.1.2.3", 14550), sysid=1)  # signed with the key: trusted from anywhere
    assert not s.enabled


def test_key_files(tmp_path):
    hexfile = tmp_path / "k.hex"
    hexfile.write_text(KEY.hex() + "\n")
    raw = tmp_path / "k.bin"
    raw.write_bytes(KEY)
    assert load_key(hexfile) == KEY and load_key(raw) == KEY
    bad = tmp_path / "bad"
    bad.write_text("not a key")
    with pytest.raises(SigningKeyError):
        load_key(bad)
    with pytest.raises(SigningKeyError):
        load_key(tmp_path / "missing")
