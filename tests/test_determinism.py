"""The same seeded flight twice, commands keyed to vehicle time: the tlogs are equal byte for byte.

The ground station is a script (``--mavlink script:FILE``, autopilot/transports/script.py): arm,
take off, an offboard stream with a tilted target where the airframe can do it, land; the run ends
at a fixed simulated time (``--duration``). ``--reproducible`` replaces the two wall-clock inputs a
tlog would otherwise carry (SYS_STATUS.load and the link-loss check's ground-station clock) by the
vehicle's. Every airframe: its own controller, allocator and physics must be deterministic too.
"""

from __future__ import annotations

import hashlib
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from airframe_sets import ALL_AIRFRAMES

from airframes import load_airframe
from autopilot.transports.script import load_script
from gcs_tools.tlog import read_tlog
from mavlink_dialect import mavlink as ml
from mavlink_dialect import mavutil_connection

ARM_S = 6.0


def duration_s(airframe: str) -> float:
    """Landing starts at 21 s; circle motion lands on a shrinking circle, which takes longer."""
    return 29.0 if load_airframe(airframe).capabilities.hover else 41.0


def script(airframe: str) -> list[dict]:
    caps = load_airframe(airframe).capabilities
    items: list[dict] = []
    for k in range(int(duration_s(airframe))):  # a ground station's 1 Hz heartbeat
        items.append({"at": k + 0.25, "send": "HEARTBEAT",
                      "fields": {"type": "MAV_TYPE_GCS", "autopilot": "MAV_AUTOPILOT_INVALID"}})
    # armed once the EKF is healthy (aligned 1 s, then 3 s on GPS): an arm sent earlier is refused,
    # and a script does not retry
    items.append({"at": ARM_S, "send": "COMMAND_LONG", "fields": {"command": "MAV_CMD_COMPONENT_ARM_DISARM",
                                                               "param1": 1}})
    items.append({"at": ARM_S + 0.5, "send": "COMMAND_LONG", "fields": {"command": "MAV_CMD_NAV_TAKEOFF", "param7": 2.5,
                                                               "param4": float("nan")}})
    for k in range(60):  # 10 Hz from 13 s: the setpoint first, then OFFBOARD (PX4's rule)
        items.append({"at": 13.0 + 0.1 * k, "send": "SET_POSITION_TARGET_LOCAL_NED",
                      "fields": {"coordinate_frame": "MAV_FRAME_LOCAL_NED", "type_mask": 0x0DF8,
                                 "x": 1.0, "y": 0.5, "z": -2.5}})
        if caps.independent_attitude:
            items.append({"at": 13.0 + 0.1 * k + 0.01, "send": "SET_ATTITUDE_TARGET",
                          "fields": {"type_mask": 0x47, "q": [0.9950042, 0.0998334, 0.0, 0.0]}})  # 0.2 rad roll
    items.append({"at": 13.5, "send": "COMMAND_LONG", "fields": {"command": "MAV_CMD_DO_SET_MODE", "param1": 1,
                                                               "param2": 6, "param3": 0}})  # PX4 OFFBOARD
    items.append({"at": 21.0, "send": "COMMAND_LONG", "fields": {"command": "MAV_CMD_NAV_LAND",
                                                                "param4": float("nan")}})
    return sorted(items, key=lambda i: i["at"])


def fly(tmp: Path, airframe: str, run: int) -> Path:
    path = tmp / "script.yaml"
    path.write_text(yaml.safe_dump(script(airframe)))
    tlog = tmp / f"run{run}.tlog"
    cmd = [sys.executable, "-m", "autopilot.sil", "--airframe", airframe, "--speed", "max", "--seed", "5",
           "--duration", str(duration_s(airframe)), "--reproducible", "--quiet", "--mavlink", f"script:{path}",
           "--params-file", str(tmp / "params.yaml"), "--tlog", str(tlog)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    return tlog


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_same_seed_same_script_same_tlog(tmp_path, airframe):
    first, second = fly(tmp_path, airframe, 1), fly(tmp_path, airframe, 2)
    a, b = first.read_bytes(), second.read_bytes()
    assert len(a) > 100_000
    assert hashlib.sha256(a).hexdigest() == hashlib.sha256(b).hexdigest(), (
        f"tlogs differ from byte {next(i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y)} "
        f"(lengths {len(a)}, {len(b)})")
    # and it was a flight: the script's commands reached the vehicle, it climbed and landed
    acks = [(m.command, m.result) for m in frames(first, "COMMAND_ACK")]
    assert (ml.MAV_CMD_COMPONENT_ARM_DISARM, ml.MAV_RESULT_ACCEPTED) in acks
    assert (ml.MAV_CMD_NAV_TAKEOFF, ml.MAV_RESULT_ACCEPTED) in acks
    assert (ml.MAV_CMD_NAV_LAND, ml.MAV_RESULT_ACCEPTED) in acks
    samples = read_tlog(first)
    assert min(m.z for _, m in samples["LOCAL_POSITION_NED"]) < -2.0
    assert frames(first, "HEARTBEAT")[-1].base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED == 0  # landed, disarmed
    caps = load_airframe(airframe).capabilities
    if caps.hover:  # the offboard target was flown to (the skew airframe refuses it and circles on)
        at_target = [m for t, m in samples["LOCAL_POSITION_NED"] if 19.0 <= t <= 21.0]
        assert at_target and all(math.hypot(m.x - 1.0, m.y - 0.5) < 0.1 for m in at_target)
    if caps.independent_attitude:
        rolled = [m.roll for t, m in samples["ATTITUDE"] if 19.0 <= t <= 21.0]
        assert rolled and all(abs(r - 0.2) < 0.02 for r in rolled)


def frames(tlog: Path, kind: str) -> list:
    """Every `kind` frame the vehicle (1/1) sent."""
    conn = mavutil_connection(str(tlog), source_system=255, source_component=190)
    out = []
    try:
        while (m := conn.recv_match(type=kind)) is not None:
            if m.get_srcSystem() == 1:
                out.append(m)
    finally:
        conn.close()
    return out


@pytest.mark.parametrize("text, says", [
    ("- {at: 1.0, send: NO_SUCH_MESSAGE}", "no message 'NO_SUCH_MESSAGE'"),
    ("- {at: 1.0, send: COMMAND_LONG, fields: {bogus: 1}}", "COMMAND_LONG has no field bogus"),
    ("- {at: 1.0, send: COMMAND_LONG, fields: {command: MAV_CMD_NOT_THERE}}", "no enum entry"),
    ("- {at: 2.0, send: HEARTBEAT}\n- {at: 1.0, send: HEARTBEAT}", "comes before the previous item's"),
    ("- {at: -1, send: HEARTBEAT}", "expected seconds >= 0"),
    ("- {at: 1.0, send: HEARTBEAT, fields: {type: 300}}", "item 0"),  # out of the field's range
    ("{at: 1.0}", "expected a list"),
])
def test_a_bad_script_stops_the_autopilot_before_it_starts(tmp_path, text, says):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(says)):
        load_script(path)
    done = subprocess.run([sys.executable, "-m", "autopilot.main", "--mavlink", f"script:{path}"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and says in done.stderr  # EXIT_BAD_CONFIG, the reason on stderr
