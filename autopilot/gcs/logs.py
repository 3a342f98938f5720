"""The log-download microservice, answered honestly: there are no onboard logs (the flight record is the
tlog a ground station or `tri-sil --tlog` writes). LOG_REQUEST_LIST gets the one LOG_ENTRY the protocol
prescribes for none (id 0, num_logs 0), so QGroundControl's log page and MAVSDK's ``log_files.get_entries``
show an empty list at once instead of retrying into a time-out; LOG_REQUEST_DATA for a log that does not
exist gets an empty LOG_DATA (count 0: the end); LOG_ERASE has nothing to erase; LOG_REQUEST_END nothing to end.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.handlers import for_us, handles
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

EMPTY = bytes(90)


@handles("LOG_REQUEST_LIST")
def log_request_list(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.gcs.send(ml.MAVLink_log_entry_message(0, 0, 0, 0, 0))


@handles("LOG_REQUEST_DATA")
def log_request_data(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.gcs.send(ml.MAVLink_log_data_message(int(msg.id), int(msg.ofs), 0, EMPTY))


@handles("LOG_ERASE")
def log_erase(ap: Autopilot, msg: Any) -> None:
    """Nothing to erase (and no answer in the protocol)."""


@handles("LOG_REQUEST_END")
def log_request_end(ap: Autopilot, msg: Any) -> None:
    """No download to end."""
