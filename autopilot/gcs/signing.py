"""MAVLink 2 message signing for the ground-station link (https://mavlink.io/en/guide/message_signing.html).

Off until a key is given: `--signing-key-file PATH` (32 bytes raw, or 64 hex digits), or a
SETUP_SIGNING message on a trusted link. When on:

* every outgoing frame is signed (link id 0, timestamp in 10 us units since 2015-01-01, never
  behind the wall clock, so a ground station that connects late accepts the stream);
* an incoming frame is admitted only with a valid signature from the current key and a
  timestamp newer than the last one of its (link id, system, component) stream; a new stream
  may start at most one minute in the past. Unsigned and wrongly signed frames are dropped and
  counted (SYS_STATUS.errors_count2), except the allow-list ALLOW_UNSIGNED.

The signature is checked here rather than by pymavlink's parser, because pymavlink advances a
stream's timestamp before it compares the signature, so one forged frame with a far-future
timestamp would lock the genuine ground station out.

SETUP_SIGNING is trusted when signing is on and it is signed with the current key, or, while
signing is off, when it comes from a loopback peer (the same host, like PX4's USB rule). An
all-zero key with timestamp 0 turns signing off. A key set this way lasts until the process
stops; use --signing-key-file to keep one.
"""

from __future__ import annotations

import hashlib
import ipaddress
import time
from typing import Any

from mavlink_dialect import mavlink as ml
from mavlink_dialect.signing_key import KEY_LEN, SigningKeyError, load_key

EPOCH_2015 = 1420070400
NEW_STREAM_WINDOW = 6_000_000  # one minute in 10 us units
SIGNATURE_LEN = 13  # link id (1) + timestamp (6) + signature (6)
MAVLINK2_MARKER = 0xFD
# Unsigned frames admitted even when signing is on: a radio's link status carries no command.
ALLOW_UNSIGNED = frozenset({"RADIO_STATUS"})

__all__ = ["ALLOW_UNSIGNED", "LinkSigning", "SigningKeyError", "load_key"]


def now_timestamp() -> int:
    return int((time.time() - EPOCH_2015) * 100_000)


def _is_loopback(peer: Any) -> bool:
    try:
        return ipaddress.ip_address(peer[0]).is_loopback
    except (TypeError, ValueError, IndexError):
        return False


class LinkSigning:
    def __init__(self, key: bytes | None = None) -> None:
        self.key: bytes | None = None
        self.timestamp = 0  # highest accepted incoming timestamp, and the floor for new streams
        self._streams: dict[tuple[int, int, int], int] = {}
        self._sender: Any = None
        self.rejected_unsigned = 0
        self.rejected_bad_signature = 0
        self.accepted_signed = 0
        self.set_key(key)

    @property
    def enabled(self) -> bool:
        return self.key is not None

    @property
    def rejected(self) -> int:
        return self.rejected_unsigned + self.rejected_bad_signature

    def attach(self, sender: Any) -> None:
        """The pymavlink MAVLink object that packs our outgoing frames."""
        self._sender = sender
        self._configure_sender()

    def set_key(self, key: bytes | None, initial_timestamp: int = 0) -> None:
        if key is not None and len(key) != KEY_LEN:
            raise SigningKeyError(f"a signing key has {KEY_LEN} bytes, got {len(key)}")
        self.key = key
        self._streams.clear()
        self.timestamp = max(now_timestamp(), initial_timestamp)
        self._configure_sender(initial_timestamp)

    def _configure_sender(self, initial_timestamp: int = 0) -> None:
        s = self._sender
        if s is None:
            return
        s.signing.secret_key = self.key
        s.signing.sign_outgoing = self.key is not None
        s.signing.link_id = 0
        s.signing.timestamp = max(s.signing.timestamp, now_timestamp(), initial_timestamp)

    def before_send(self) -> None:
        """Keep the outgoing timestamp at or after the wall clock (pymavlink only adds 1 per frame)."""
        if self.key is not None and self._sender is not None:
            sig = self._sender.signing
            sig.timestamp = max(sig.timestamp, now_timestamp())

    # --- incoming ------------------------------------------------------------------------

    def admit(self, msg: Any) -> bool:
        """True if the frame may be handled (always, while signing is off)."""
        if self.key is None:
            return True
        buf = msg.get_msgbuf()
        signed = len(buf) > SIGNATURE_LEN + 12 and buf[0] == MAVLINK2_MARKER and buf[2] & ml.MAVLINK_IFLAG_SIGNED
        if not signed:
            if msg.get_type() in ALLOW_UNSIGNED:
                return True
            self.rejected_unsigned += 1
            return False
        if self._verify(buf):
            self.accepted_signed += 1
            return True
        return False

    def _verify(self, buf: bytes | bytearray) -> bool:
        """A signed frame: right key, and a timestamp that moves its stream forward."""
        assert self.key is not None
        if hashlib.sha256(self.key + bytes(buf[:-6])).digest()[:6] != bytes(buf[-6:]):
            self.rejected_bad_signature += 1
            return False
        stream = (buf[-SIGNATURE_LEN], buf[5], buf[6])  # link id, system, component
        stamp = int.from_bytes(buf[-12:-6], "little")
        last = self._streams.get(stream)
        if (last is not None and stamp <= last) or (last is None and stamp + NEW_STREAM_WINDOW < self.timestamp):
            self.rejected_bad_signature += 1  # a replay, or a stream that starts too far in the past
            return False
        self._streams[stream] = stamp
        self.timestamp = max(self.timestamp, stamp)
        return True

    def setup(self, msg: Any, peer: Any, sysid: int) -> tuple[int, str]:
        """Handle an (already admitted) SETUP_SIGNING; returns the STATUSTEXT (severity, text)."""
        if int(msg.target_system) not in (0, sysid):
            return ml.MAV_SEVERITY_DEBUG, ""
        if self.key is None and not _is_loopback(peer):
            return ml.MAV_SEVERITY_WARNING, "SETUP_SIGNING refused: not from this host"
        key = bytes(msg.secret_key)
        if not any(key) and int(msg.initial_timestamp) == 0:
            self.set_key(None)
            return ml.MAV_SEVERITY_NOTICE, "signing off"
        self.set_key(key, int(msg.initial_timestamp))
        return ml.MAV_SEVERITY_NOTICE, "signing on: unsigned messages are ignored"
