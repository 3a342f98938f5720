"""Rally points (autopilot/mission/rally.py; they were refused): the RALLY mission type's upload, checks, download
and clear in process; in SIL (real processes and UDP) a return lands at the nearest of home and the rally points,
on every airframe (the one that cannot hover on its circle about the point)."""

from __future__ import annotations

import math

import pytest
from airframe_sets import CIRCLE_AIRFRAMES, HOVER_AIRFRAMES
from test_gcs_services import Bench, of

from autopilot.geo import local_to_global
from autopilot.mission.rally import MAX_RALLY_POINTS
from gcs_tools import mission_client
from gcs_tools.flight import ensure_airborne
from gcs_tools.mission_file import PlanItem
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

HOME = (47.397742, 8.545594, 0.0)
RALLY = ml.MAV_MISSION_TYPE_RALLY
NAN = math.nan


def rally_point(n: float, e: float, frame: int = ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                command: int = ml.MAV_CMD_NAV_RALLY_POINT) -> PlanItem:
    lat, lon, _ = local_to_global(HOME, (n, e, 0.0))
    return PlanItem(frame, command, (0.0, 0.0, 0.0, 0.0), lat, lon, 10.0)


def upload(b: Bench, items: list[PlanItem]) -> tuple[int, list[str]]:
    """The RALLY upload handshake in process: the final MISSION_ACK's type and the STATUSTEXTs meanwhile."""
    b.send(ml.MAVLink_mission_count_message(1, 1, len(items), RALLY))
    texts: list[str] = []
    for _ in range(len(items) + 1):
        msgs = b.tick()
        texts += [m.text for m in of(msgs, "STATUSTEXT")]
        acks = [m for m in of(msgs, "MISSION_ACK") if m.mission_type == RALLY]
        if acks:
            return acks[0].type, texts
        (req,) = of(msgs, "MISSION_REQUEST_INT")
        assert req.mission_type == RALLY
        item = items[req.seq]
        b.send(ml.MAVLink_mission_item_int_message(1, 1, req.seq, item.frame, item.command, 0, 1, *item.params,
                                                   round(item.x * 1e7), round(item.y * 1e7), item.z, RALLY))
    raise AssertionError("no MISSION_ACK")


def test_rally_upload_checks_download_nearest_and_clear():
    b = Bench()
    b.tick(10)
    points = [rally_point(6.0, 0.0), rally_point(-20.0, 5.0)]
    result, _ = upload(b, points)
    assert result == ml.MAV_MISSION_ACCEPTED and len(b.ap.rally.store) == 2
    (n, e), (n2, e2) = b.ap.rally.store.steps
    # (degE7 on the wire: 1 cm)
    assert (n, e) == pytest.approx((6.0, 0.0), abs=0.02) and (n2, e2) == pytest.approx((-20.0, 5.0), abs=0.02)
    # the nearest of home and the points, from where the return starts
    for pos, expected in (((5.0, 1.0), ((n, e), "rally point 1")), ((1.0, 0.0), ((0.0, 0.0), "home")),
                          ((-12.0, 4.0), ((n2, e2), "rally point 2"))):
        state = b.ap.state._replace(pos_ned=(*pos, -3.0))
        assert b.ap.rally.destination(state) == expected, pos
    # download: the points as uploaded
    b.send(ml.MAVLink_mission_request_list_message(1, 1, RALLY))
    (count,) = of(b.tick(), "MISSION_COUNT")
    assert count.count == 2 and count.mission_type == RALLY
    b.send(ml.MAVLink_mission_request_int_message(1, 1, 1, RALLY))
    (item,) = of(b.tick(), "MISSION_ITEM_INT")
    assert item.command == ml.MAV_CMD_NAV_RALLY_POINT and item.x == round(points[1].x * 1e7)
    # refusals, with the reason; the points stay
    for bad, code, reason in ((rally_point(1, 1, command=ml.MAV_CMD_NAV_WAYPOINT), ml.MAV_MISSION_UNSUPPORTED,
                               "not a rally point"),
                              (rally_point(1, 1, frame=ml.MAV_FRAME_LOCAL_NED), ml.MAV_MISSION_UNSUPPORTED_FRAME,
                               "global"),
                              (rally_point(20_000.0, 0.0), ml.MAV_MISSION_INVALID_PARAM5_X, "km from home"),
                              (rally_point(1, 1)._replace(z=NAN), ml.MAV_MISSION_INVALID_PARAM7, "no altitude")):
        result, texts = upload(b, [bad])
        assert result == code and any(reason in t for t in texts), (reason, texts)
        assert len(b.ap.rally.store) == 2
    result, texts = upload(b, [rally_point(1, 1)] * (MAX_RALLY_POINTS + 1))
    assert result == ml.MAV_MISSION_NO_SPACE and len(b.ap.rally.store) == 2
    # clear RALLY: answered once; clear ALL clears them too
    b.send(ml.MAVLink_mission_clear_all_message(1, 1, RALLY))
    acks = of(b.tick(), "MISSION_ACK")
    assert [a.type for a in acks] == [ml.MAV_MISSION_ACCEPTED] and len(b.ap.rally.store) == 0
    assert upload(b, points)[0] == ml.MAV_MISSION_ACCEPTED
    b.send(ml.MAVLink_mission_clear_all_message(1, 1, ml.MAV_MISSION_TYPE_ALL))
    assert len(of(b.tick(), "MISSION_ACK")) == 1 and len(b.ap.rally.store) == 0


def test_a_stalled_rally_upload_is_asked_again_then_cancelled_and_frees_the_other_types():
    """A lost item is asked for again, a silent station's upload cancelled after its retries (vehicle time): the
    one-transfer-at-a-time rule blocked every mission and geofence upload for as long as it lasted."""
    b = Bench()
    b.tick(10)
    b.send(ml.MAVLink_mission_count_message(1, 1, 2, RALLY))
    msgs = b.tick(400)  # 1.6 s, and no item sent
    requests = [m for m in of(msgs, "MISSION_REQUEST_INT") if m.mission_type == RALLY]
    assert len(requests) >= 3 and {r.seq for r in requests} == {0}
    acks = [m for m in of(msgs, "MISSION_ACK") if m.mission_type == RALLY]
    assert [a.type for a in acks] == [ml.MAV_MISSION_OPERATION_CANCELLED]
    b.send(ml.MAVLink_mission_count_message(1, 1, 0, ml.MAV_MISSION_TYPE_MISSION))
    (ack,) = of(b.tick(), "MISSION_ACK")
    assert ack.type == ml.MAV_MISSION_ACCEPTED  # not DENIED "a rally points upload is under way"


def test_a_return_passes_over_rally_points_the_geofence_guards_against():
    """ArduPilot's AP_Rally drops points outside the fence: a return there would breach it (with GF_ACTION 4 the
    motors would stop in the air)."""
    b = Bench()
    b.tick(10)
    assert upload(b, [rally_point(5.0, 0.0), rally_point(2.5, 1.0)])[0] == ml.MAV_MISSION_ACCEPTED
    state = b.ap.state._replace(pos_ned=(4.0, 0.0, -2.0))
    assert b.ap.rally.destination(state)[1] == "rally point 1"
    b.ap.fence.max_hor_dist_m = 3.0  # GF_MAX_HOR_DIST: rally point 1 is 5 m from home
    assert b.ap.fence.guards()
    assert b.ap.rally.destination(state)[1] == "rally point 2"  # the nearest one inside
    b.ap.fence.max_hor_dist_m = 1.5
    assert b.ap.rally.destination(state) == ((0.0, 0.0), "home")


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_rtl_lands_at_the_nearest_rally_point(airframe):
    """Flown to (3, 1): rally point 1 at (4, 2) is nearer than home and rally point 2; RTL climbs, goes there,
    lands on it and disarms. HOME_POSITION stays home. Then a mission's RETURN_TO_LAUNCH item, from near rally
    point 2, lands there."""
    with SilSession(speed="max", seed=71, airframe=airframe, estimator="ground_truth") as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        mission_client.upload(gs, [rally_point(4.0, 2.0), rally_point(-15.0, 0.0)], mission_type=RALLY)
        assert len(mission_client.download(gs, RALLY)) == 2
        ensure_airborne(gs, 2.5)
        lat, lon, _ = local_to_global(HOME, (3.0, 1.0, 0.0))
        assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, NAN,
                              round(lat * 1e7), round(lon * 1e7), 2.5) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: math.dist(gs.position(), (3.0, 1.0, -2.5)) < 0.15, 30.0, "the reposition")
        gs.statustexts.clear()
        assert gs.command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: any("returning to rally point 1" in s for s in gs.statustexts), 3.0, "the choice")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 60.0, "RTL")
        x, y, _ = gs.position()
        assert math.hypot(x - 4.0, y - 2.0) < 0.4, (x, y)
        home = gs.latest["HOME_POSITION"]
        assert (home.x, home.y) == pytest.approx((0.0, 0.0), abs=1e-3)
        # a mission's RETURN_TO_LAUNCH item from near rally point 2: it lands there
        takeoff = PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, NAN), 0, 0,
                           2.5)
        waypoint = PlanItem(ml.MAV_FRAME_LOCAL_NED, ml.MAV_CMD_NAV_WAYPOINT, (0.0, 0.0, 0.0, NAN), -11.0, 1.0, -2.5)
        rtl = PlanItem(ml.MAV_FRAME_MISSION, ml.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0), 0, 0, 0)
        mission_client.upload(gs, [takeoff, waypoint, rtl])
        gs.statustexts.clear()
        mission_client.fly(gs, 120.0, progress=lambda s: None)
        assert any("returning to rally point 2" in s for s in gs.statustexts), gs.statustexts
        x, y, _ = gs.position()
        assert math.hypot(x + 15.0, y) < 0.4, (x, y)
        assert sil.alive()


@pytest.mark.parametrize("airframe", CIRCLE_AIRFRAMES)
def test_circle_rtl_lands_on_its_circle_about_the_nearest_rally_point(airframe):
    """The vehicle that cannot hover circles 3 m north; RTL takes its circle to rally point 1 at (4, 0), nearer than
    home, and lands on the small circle about it."""
    with SilSession(speed="max", seed=72, airframe=airframe, estimator="ground_truth") as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
        mission_client.upload(gs, [rally_point(4.0, 0.0), rally_point(-15.0, 0.0)], mission_type=RALLY)
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: -gs.position()[2] > 2.5, 30.0, "the climb")
        lat, lon, _ = local_to_global(HOME, (3.0, 0.0, 0.0))
        assert gs.command_int(ml.MAV_CMD_DO_ORBIT, ml.MAV_FRAME_GLOBAL_INT, 0.5, NAN, 0, 0, round(lat * 1e7),
                              round(lon * 1e7), NAN) == ml.MAV_RESULT_ACCEPTED
        # on the small circle about (3, 0): its centre moves there at about 0.3 m/s
        gs.wait_until(lambda: math.hypot(gs.position()[0] - 3.0, gs.position()[1]) < 0.8, 60.0, "the orbit")
        gs.statustexts.clear()
        assert gs.command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: any("returning to rally point 1" in s for s in gs.statustexts), 3.0, "the choice")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 90.0, "RTL")
        x, y, _ = gs.position()
        assert math.hypot(x - 4.0, y) < 0.6, (x, y)  # on the 0.5 m circle about the point (paper 002 Table IV)
        assert sil.alive()
