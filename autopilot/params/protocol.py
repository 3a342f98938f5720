"""The MAVLink parameter protocol (https://mavlink.io/en/services/parameter.html), REAL32 only.

* PARAM_REQUEST_LIST: every PARAM_VALUE (param_count, param_index 0..count-1), paced a few per
  tick so a download never stalls the control loop; a new request restarts it.
* PARAM_REQUEST_READ: by index, or by name when param_index is -1.
* PARAM_SET: accepted -> applied to the live stage, persisted, answered with the new value;
  refused -> answered with the unchanged value and a STATUSTEXT that says why. A name the
  vehicle does not have gets only the STATUSTEXT (there is no value to report).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.handlers import for_us, handles
from autopilot.gcs.tick_hooks import tick_hook
from autopilot.params.store import ParamStore
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

PARAMS_PER_TICK = 2  # 500 PARAM_VALUE per second at 250 Hz: a full download in well under a second


class ParamService:
    def __init__(self, store: ParamStore) -> None:
        self.store = store
        self._next: int | None = None  # next index of a running PARAM_REQUEST_LIST download

    def value_message(self, i: int) -> Any:
        s = self.store
        return ml.MAVLink_param_value_message(s.specs[i].name.encode(), s.wire_value(i),
                                              ml.MAV_PARAM_TYPE_REAL32, len(s), i)

    def start_list(self) -> None:
        self._next = 0

    def next_batch(self, n: int = PARAMS_PER_TICK) -> list[Any]:
        if self._next is None:
            return []
        end = min(self._next + n, len(self.store))
        out = [self.value_message(i) for i in range(self._next, end)]
        self._next = None if end >= len(self.store) else end
        return out


def _name(raw: Any) -> str:
    text = raw.decode("ascii", errors="replace") if isinstance(raw, bytes | bytearray) else str(raw)
    return text.split("\x00", 1)[0].strip()


@handles("PARAM_REQUEST_LIST")
def param_request_list(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.params.start_list()


@handles("PARAM_REQUEST_READ")
def param_request_read(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    store = ap.params.store
    idx = int(msg.param_index)
    i = (idx if idx < len(store) else None) if idx >= 0 else store.index(_name(msg.param_id))
    if i is None:
        what = _name(msg.param_id) if idx < 0 else f"index {idx}"
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, f"no parameter {what}")
        return
    ap.gcs.send(ap.params.value_message(i))


@handles("PARAM_SET")
def param_set(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    store = ap.params.store
    name = _name(msg.param_id)
    i = store.index(name)
    if i is None:
        ap.counters["param_set_refused"] += 1
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, f"no parameter {name}")
        return
    outcome = store.set(name, float(msg.param_value))
    ap.gcs.send(ap.params.value_message(i))  # the value in force, new or unchanged
    if outcome.accepted:
        ap.counters["param_set"] += 1
    else:
        ap.counters["param_set_refused"] += 1
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, outcome.reason)


@tick_hook
def stream_param_list(ap: Autopilot) -> None:
    for m in ap.params.next_batch():
        ap.gcs.send(m)
