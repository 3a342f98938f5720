"""Messages sent on request only (MAV_CMD_REQUEST_MESSAGE param1 = message id), one answer per id.

An answer returns (MAV_RESULT, reason, messages); the messages go out after the COMMAND_ACK,
as the command protocol says. Streams (telemetry.STREAMS) are requestable without an entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from autopilot.app import Autopilot

Answer = Callable[["Autopilot", tuple[float, ...]], tuple[int, str, list[Any]]]
ON_REQUEST: dict[int, Answer] = {}


def on_request(msg_id: int) -> Callable[[Answer], Answer]:
    def deco(fn: Answer) -> Answer:
        ON_REQUEST[msg_id] = fn
        return fn

    return deco
