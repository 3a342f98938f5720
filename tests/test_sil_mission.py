"""SIL, real processes and UDP: the mission protocol with pymavlink, and missions, RTL, reposition
and orbit flown. Every wait is in vehicle seconds (GroundStation.wait_until / wait_sim_time).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from airframe_sets import HOVER_AIRFRAMES

from autopilot.geo import local_to_global
from gcs_tools import cli, mission_client
from gcs_tools.client import GcsError, GroundStation
from gcs_tools.flight import ensure_airborne
from gcs_tools.mission_client import MissionInbox
from gcs_tools.mission_file import PlanItem, load_mission, parse_yaml
from gcs_tools.sil_session import SilSession, free_udp_port
from mavlink_dialect import mavlink as ml

HOME = (47.397742, 8.545594, 0.0)
MISSIONS = Path(__file__).resolve().parents[1] / "gcs_tools" / "missions"
NAN = math.nan


def f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


def same_item(a: PlanItem, b: PlanItem) -> bool:
    """Equal as the wire carries them: params and z are float32, NaN equals NaN."""
    def eq(x: float, y: float) -> bool:
        return (math.isnan(x) and math.isnan(y)) or f32(x) == f32(y) or abs(x - y) < 1e-7
    return (a.frame, a.command, a.autocontinue) == (b.frame, b.command, b.autocontinue) and all(
        eq(x, y) for x, y in zip((*a.params, a.x, a.y, a.z), (*b.params, b.x, b.y, b.z), strict=True))


def wp(n: float, e: float, d: float, hold: float = 0.0) -> PlanItem:
    return PlanItem(ml.MAV_FRAME_LOCAL_NED, ml.MAV_CMD_NAV_WAYPOINT, (hold, 0.0, 0.0, NAN), n, e, d)


TAKEOFF = PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, NAN), 0, 0, 3.0)


def expect(inbox: MissionInbox, kind: str, **fields: int) -> object:
    msg = inbox.next(5.0, lambda m: m.get_type() == kind)
    assert msg is not None, f"no {kind}"
    for k, v in fields.items():
        assert getattr(msg, k) == v, (kind, k, getattr(msg, k), v)
    return msg


def send_item(gs: GroundStation, seq: int, item: PlanItem) -> None:
    gs.conn.mav.send(mission_client.item_message(gs, seq, item, as_int=True))


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mission_protocol_upload_download_clear_and_refusals(tmp_path, airframe):
    cli_port = free_udp_port()
    extra = ["--mavlink", f"udpout:127.0.0.1:{cli_port}"]
    with SilSession(speed="1", seed=31, airframe=airframe, extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "MISSION_CURRENT" in gs.latest, 5.0, "MISSION_CURRENT")
        assert gs.latest["MISSION_CURRENT"].mission_state == ml.MISSION_STATE_NO_MISSION
        items = [TAKEOFF, wp(2, 0, -3, hold=1.0), wp(2, 2, -3)]

        # upload by hand: an out-of-order item is re-requested at once, a missing one after the time-out
        inbox = MissionInbox(gs)
        gs.conn.mav.mission_count_send(1, 1, len(items), ml.MAV_MISSION_TYPE_MISSION)
        expect(inbox, "MISSION_REQUEST_INT", seq=0)
        send_item(gs, 1, items[1])  # out of order
        expect(inbox, "MISSION_REQUEST_INT", seq=0)
        send_item(gs, 0, items[0])
        first = expect(inbox, "MISSION_REQUEST_INT", seq=1)
        t_first = gs.t
        again = expect(inbox, "MISSION_REQUEST_INT", seq=1)  # we stayed silent: the vehicle asks again
        assert first is not again and gs.t - t_first >= 0.1
        send_item(gs, 1, items[1])
        expect(inbox, "MISSION_REQUEST_INT", seq=2)
        send_item(gs, 2, items[2])
        expect(inbox, "MISSION_ACK", type=ml.MAV_MISSION_ACCEPTED)
        inbox.close()
        gs.wait_until(lambda: gs.latest["MISSION_CURRENT"].total == 3, 5.0, "MISSION_CURRENT total 3")

        # download equals upload
        got = mission_client.download(gs)
        assert len(got) == len(items) and all(same_item(a, b) for a, b in zip(items, got, strict=True)), got

        # an old client: MISSION_ITEM is accepted, and answered with MISSION_REQUEST
        old_items = [PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN), 0, 0, 2.5),
                     PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, NAN),
                              *local_to_global(HOME, (1.0, 1.0, 0.0))[:2], 2.5)]
        seen: list[str] = []
        gs.listeners.append(lambda m: seen.append(m.get_type()) if m.get_type().startswith("MISSION_REQ") else None)
        mission_client.upload(gs, old_items, force_item_messages=True)
        assert seen[-1] == "MISSION_REQUEST", seen
        inbox = MissionInbox(gs)
        gs.conn.mav.mission_request_send(1, 1, 1, ml.MAV_MISSION_TYPE_MISSION)
        item = expect(inbox, "MISSION_ITEM", seq=1, command=ml.MAV_CMD_NAV_WAYPOINT)
        lat, lon, _ = local_to_global(HOME, (1.0, 1.0, 0.0))
        assert abs(item.x - lat) < 1e-5 and abs(item.y - lon) < 1e-5 and item.z == 2.5
        inbox.close()

        # refusals: the old mission stays
        unsupported = [TAKEOFF, PlanItem(ml.MAV_FRAME_MISSION, ml.MAV_CMD_CONDITION_YAW, (90, 0, 1, 0), 0, 0, 0)]
        with pytest.raises(GcsError, match="UNSUPPORTED"):
            mission_client.upload(gs, unsupported)
        assert any("CONDITION_YAW not supported" in s for s in gs.statustexts), gs.statustexts
        with pytest.raises(GcsError, match="INVALID_PARAM1"):
            mission_client.upload(gs, [TAKEOFF, wp(1, 0, -3, hold=-1.0)])
        with pytest.raises(GcsError, match="INVALID_PARAM5_X"):
            mission_client.upload(gs, [TAKEOFF, wp(20_000, 0, -3)])
        assert len(mission_client.download(gs)) == 2

        # on the ground without a take-off item: ArduCopter's AUTO refuses it, PX4's mission climbs on the
        # spot first (once armed: tests/test_mavsdk.py flies it)
        mission_client.upload(gs, [wp(1, 0, -3)])
        gs.statustexts.clear()
        gs.conn.mav.set_mode_send(1, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3)  # ArduPilot's AUTO (MAVProxy's)
        gs.wait_until(lambda: any("takeoff" in s for s in gs.statustexts), 3.0, "ArduPilot's AUTO refused")
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 4, 4) == ml.MAV_RESULT_ACCEPTED  # PX4's AUTO.MISSION
        gs.wait_until(lambda: gs.px4_mode == (4, 4), 3.0, "AUTO.MISSION in HEARTBEAT")
        assert not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND

        # set current, by message and by command
        mission_client.upload(gs, items)
        gs.conn.mav.mission_set_current_send(1, 1, 2)
        gs.wait_until(lambda: gs.latest["MISSION_CURRENT"].seq == 2, 5.0, "MISSION_CURRENT seq 2")
        assert gs.command(ml.MAV_CMD_DO_SET_MISSION_CURRENT, 1) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: gs.latest["MISSION_CURRENT"].seq == 1, 5.0, "MISSION_CURRENT seq 1")
        assert gs.command(ml.MAV_CMD_DO_SET_MISSION_CURRENT, 7) == ml.MAV_RESULT_DENIED

        # fence and rally points: empty on download; another type unsupported on upload
        inbox = MissionInbox(gs)
        for kind in (ml.MAV_MISSION_TYPE_FENCE, ml.MAV_MISSION_TYPE_RALLY):
            gs.conn.mav.mission_request_list_send(1, 1, kind)
            expect(inbox, "MISSION_COUNT", count=0, mission_type=kind)
        gs.conn.mav.mission_count_send(1, 1, 2, 7)
        expect(inbox, "MISSION_ACK", type=ml.MAV_MISSION_UNSUPPORTED, mission_type=7)
        # count 0 clears
        gs.conn.mav.mission_count_send(1, 1, 0, ml.MAV_MISSION_TYPE_MISSION)
        expect(inbox, "MISSION_ACK", type=ml.MAV_MISSION_ACCEPTED)
        inbox.close()
        assert mission_client.download(gs) == []

        # tri-gcs on its own port: upload a file, download it, clear
        connect = ["--connect", f"udpin:127.0.0.1:{cli_port}"]
        assert cli.main([*connect, "mission", "upload", str(MISSIONS / "tilted_square.yaml")]) == 0
        n = len(load_mission(MISSIONS / "tilted_square.yaml"))
        gs.wait_until(lambda: gs.latest["MISSION_CURRENT"].total == n, 5.0, "the CLI's mission")
        plan = tmp_path / "down.plan"
        assert cli.main([*connect, "mission", "download", "--out", str(plan)]) == 0
        assert all(same_item(a, b) for a, b in zip(load_mission(plan), load_mission(MISSIONS / "tilted_square.yaml"),
                                                    strict=True))
        assert cli.main([*connect, "mission", "clear"]) == 0
        gs.wait_until(lambda: gs.latest["MISSION_CURRENT"].total == 0, 5.0, "cleared mission")
        assert sil.alive()


ATTITUDE_MISSION = """
items:
  - takeoff: 3
  - speed: 1.0
  - waypoint: [3, 0, -3]
  - attitude: [12, 0]
  - waypoint: [3, 3, -3]
  - waypoint: [0, 3, -3]
  - attitude: [0, 0]
  - rtl
"""


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_mission_flown_tilted_then_rtl(airframe):
    import yaml

    items = parse_yaml(yaml.safe_load(ATTITUDE_MISSION))
    roll = math.radians(12.0)
    with SilSession(speed="max", seed=32, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        mission_client.upload(gs, items)
        rolls_on_leg: list[float] = []
        leg_start: list[float] = []

        def sample(msg: object) -> None:
            cur = gs.latest.get("MISSION_CURRENT")
            if cur is None or cur.seq not in (4, 5):  # flying to (3, 3) and (0, 3), tilted
                return
            if not leg_start:
                leg_start.append(gs.t)
            if getattr(msg, "get_type", lambda: "")() == "ATTITUDE" and gs.t - leg_start[0] > 3.0:  # roll settled
                rolls_on_leg.append(msg.roll)  # type: ignore[attr-defined]

        gs.listeners.append(sample)
        mission_client.fly(gs, 200.0, progress=lambda s: None)
        assert len(rolls_on_leg) > 100  # two seconds of 50 Hz samples at least
        assert max(abs(r - roll) for r in rolls_on_leg) < 0.02, (min(rolls_on_leg), max(rolls_on_leg))
        assert not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND
        x, y, _ = gs.position()
        assert math.hypot(x, y) < 0.4  # RTL landed at home
        assert gs.latest["MISSION_CURRENT"].mission_state == ml.MISSION_STATE_COMPLETE
        assert abs(gs.attitude()[0]) < 0.02  # landed level


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_reposition_orbit_and_rtl_commands(airframe):
    # the orbit's radius to 8 cm is the guidance's precision: on the truth (the EKF's GPS-limited
    # estimate wanders about as much)
    with SilSession(speed="max", seed=33, airframe=airframe, estimator="ground_truth") as (sil, gs):
        ensure_airborne(gs, 2.5)
        # DO_REPOSITION by COMMAND_INT in a global frame: x/y are degE7, z above home, yaw (param4) in rad
        lat, lon, _ = local_to_global(HOME, (2.0, 1.0, 0.0))
        assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, 1.2,
                              round(lat * 1e7), round(lon * 1e7), 3.0) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: math.dist(gs.position(), (2.0, 1.0, -3.0)) < 0.1, 30.0, "reposition")
        gs.wait_until(lambda: abs(gs.attitude()[2] - 1.2) < 0.02, 10.0, "the reposition's yaw")
        assert gs.px4_mode == (4, 3)
        # DO_ORBIT round (2, 1) at the current altitude, radius 1.5, facing the centre, one turn
        assert gs.command_int(ml.MAV_CMD_DO_ORBIT, ml.MAV_FRAME_GLOBAL_INT, 1.5, 0.8, 0, 2 * math.pi,
                              round(lat * 1e7), round(lon * 1e7), NAN) == ml.MAV_RESULT_ACCEPTED
        radii: list[float] = []
        facing: list[float] = []

        def watch() -> None:
            x, y, z = gs.position()
            r = math.hypot(x - 2.0, y - 1.0)
            if radii or abs(r - 1.5) < 0.05:  # on the circle: from here on it must stay there
                radii.append(r)
                to_centre = math.atan2(1.0 - y, 2.0 - x)
                facing.append(abs((gs.attitude()[2] - to_centre + math.pi) % (2 * math.pi) - math.pi))

        gs.statustexts.clear()
        gs.wait_until(lambda: any("orbit complete" in s for s in gs.statustexts), 60.0, "one orbit", watch)
        assert len(radii) > 200 and max(abs(r - 1.5) for r in radii) < 0.08
        assert sorted(facing)[len(facing) // 2] < 0.05  # the nose points at the centre
        assert abs(gs.position()[2] + 3.0) < 0.1
        # out of range: refused with a reason
        assert gs.command(ml.MAV_CMD_DO_ORBIT, 0.1, 1.0) == ml.MAV_RESULT_DENIED
        # RTL: back above home at the current altitude (above the minimum), then land and disarm
        assert gs.command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: gs.px4_mode == (4, 5), 3.0, "AUTO.RTL in HEARTBEAT")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 60.0, "RTL")
        x, y, _ = gs.position()
        assert math.hypot(x, y) < 0.4
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_a_mission_that_landed_starts_again_from_the_ground(airframe):
    """A PX4 station's mission of a waypoint and a landing, flown twice: after the landing the vehicle is
    still in AUTO.MISSION, and arm + MISSION_START (QGC's start) flies it again with the climb first. Without
    a fresh start it stopped at "item 0 is no takeoff", and the auto-disarm came 10 s later."""
    land = PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_CMD_NAV_LAND, (0.0, 0.0, 0.0, NAN), 0, 0, 0.0)
    with SilSession(speed="max", seed=35, airframe=airframe, estimator="ground_truth") as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        mission_client.upload(gs, [wp(1.0, 0.0, -2.0), land])
        for flight in range(2):
            gs.arm()
            assert gs.command(ml.MAV_CMD_MISSION_START, 0, 0) == ml.MAV_RESULT_ACCEPTED
            gs.wait_until(lambda: gs.position()[2] < -1.9, 20.0, f"flight {flight}: the climb")
            gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 40.0,
                          f"flight {flight}: the mission's landing")
            assert math.hypot(gs.position()[0] - 1.0, gs.position()[1]) < 0.35  # landed where it reached it
            assert gs.px4_mode == (4, 4)
