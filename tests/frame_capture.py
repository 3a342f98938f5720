"""A ground-station transport for in-process tests: it decodes what the autopilot's GcsLink sends, as a
station would receive it. The link and the autopilot are compiled classes (native/build.py), which a test
cannot subclass or patch, so a test watches them from the wire's side instead."""

from __future__ import annotations

from typing import Any

from mavlink_dialect import new_mav


class FrameCapture:
    name = "capture"
    datagrams = True

    def __init__(self) -> None:
        self.sent: list[Any] = []  # every frame sent, decoded, in order
        self._mav = new_mav(255, 190)

    def receive(self) -> list[tuple[bytes, Any]]:
        return []  # a station that only listens: the tests feed the autopilot through its handlers

    def wait(self, timeout_s: float) -> bool:
        return False

    def send(self, data: bytes, exclude: set[Any] | None = None) -> None:
        msgs = self._mav.parse_buffer(bytes(data)) or []
        assert not [m for m in msgs if m.get_type() == "BAD_DATA"], msgs
        self.sent.extend(msgs)

    def close(self) -> None:
        """The Transport protocol's close: no socket here, nothing to release."""

    def take(self, kind: str) -> list[Any]:
        """The frames of this type sent since the last take; every frame kept so far is dropped."""
        out = [m for m in self.sent if m.get_type() == kind]
        self.sent.clear()
        return out

    def texts(self) -> list[str]:
        """Every STATUSTEXT sent, a chunked one (MAVLink 2: same id, chunk_seq 0, 1, ...) joined again."""
        out: list[str] = []
        last_id = 0
        for m in self.sent:
            if m.get_type() != "STATUSTEXT":
                continue
            text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            if m.id and m.id == last_id and m.chunk_seq > 0:
                out[-1] += text
            else:
                out.append(text)
            last_id = m.id
        return out
