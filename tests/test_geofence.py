"""The geofence (autopilot/mission/fence.py): its geometry against hand-made cases, its items' checks, the
mission protocol for mission_type FENCE in process (upload, download, clear, refusals), SYS_STATUS's
geofence bits and the arming refusal; then the breach actions flown through tri-sil on every airframe."""

from __future__ import annotations

import math

import pytest
from airframe_sets import ALL_AIRFRAMES, HOVER_AIRFRAMES
from test_gcs_services import Bench, ack_result, of
from test_manual_control import send_override, stick_stream

from airframes import load_airframe
from autopilot.app import DEFAULT_HOME
from autopilot.gcs.telemetry import STREAMS
from autopilot.geo import local_to_global
from autopilot.mission.fence import (
    CIRCLE_IN,
    CIRCLE_OUT,
    POLY_IN,
    POLY_OUT,
    RETURN_POINT,
    FencePoint,
    Geofence,
    Shape,
    compile_fence,
    hold_point,
    parse_fence_item,
)
from autopilot.mission.items import WireItem
from autopilot.mission.plan import ItemRejected
from gcs_tools.flight import ensure_airborne
from gcs_tools.mission_client import upload
from gcs_tools.mission_file import PlanItem
from gcs_tools.params_client import param_set
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

FENCE = ml.MAV_MISSION_TYPE_FENCE
GLOBAL = ml.MAV_FRAME_GLOBAL_INT


def ll(n: float, e: float) -> tuple[float, float]:
    lat, lon, _ = local_to_global(DEFAULT_HOME, (n, e, 0.0))
    return lat, lon


def polygon(command: int, corners: list[tuple[float, float]]) -> list[PlanItem]:
    return [PlanItem(GLOBAL, command, (float(len(corners)), 0.0, 0.0, 0.0), *ll(n, e), 0.0) for n, e in corners]


def circle(command: int, n: float, e: float, radius: float) -> PlanItem:
    return PlanItem(GLOBAL, command, (radius, 0.0, 0.0, 0.0), *ll(n, e), 0.0)


SQUARE = [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)]  # 6 m about home, north-east corners


def wire(items: list[PlanItem]) -> list[WireItem]:
    return [WireItem(i, it.frame, it.command, 1, it.params, it.x, it.y, it.z) for i, it in enumerate(items)]


def test_shapes_contain_what_they_should():
    square = Shape(True, tuple(SQUARE), (0.0, 0.0), 0.0)
    assert square.contains(0.0, 0.0) and square.contains(2.9, -2.9)
    assert not square.contains(3.1, 0.0) and not square.contains(0.0, -3.1) and not square.contains(10.0, 10.0)
    concave = Shape(True, ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (2.0, 1.0), (0.0, 4.0)), (0.0, 0.0), 0.0)
    assert concave.contains(1.0, 0.5) and not concave.contains(2.0, 3.0)  # the notch is outside
    ring = Shape(False, (), (5.0, 5.0), 2.0)
    assert ring.contains(6.0, 6.0) and not ring.contains(7.5, 5.0)


def test_inside_an_inclusion_group_and_outside_every_exclusion_and_the_cylinder():
    """common.xml's inclusion groups (param2): inside every shape of one group; one group (the default):
    inside all of them, as PX4 and ArduPilot decide."""
    f = Geofence.__new__(Geofence)  # the geometry alone, without an autopilot
    f.store = type("S", (), {})()
    square = [FencePoint(POLY_IN, n, e, 4.0) for n, e in SQUARE]
    f.store.shapes = compile_fence(square + [FencePoint(CIRCLE_IN, 3.0, 0.0, 2.0),
                                             FencePoint(CIRCLE_OUT, 2.0, 0.5, 0.3)])
    f.max_hor_dist_m = f.max_ver_dist_m = 0.0
    assert f.violation((2.0, -0.5, -1.0)) == ""  # in the square and the circle
    assert f.violation((-2.0, 2.0, -1.0)) == "outside the inclusion fence"  # in the square only: one group
    assert f.violation((2.0, 0.5, -1.0)) == "inside an exclusion fence"
    f.store.shapes = compile_fence(square + [FencePoint(CIRCLE_IN, 10.0, 0.0, 2.0, 1)])  # a second group
    assert f.violation((-2.0, 2.0, -1.0)) == "" and f.violation((10.5, 0.0, -1.0)) == ""
    assert f.violation((6.0, 0.0, -1.0)) == "outside the inclusion fence"
    f.max_ver_dist_m, f.max_hor_dist_m = 5.0, 2.5
    assert "GF_MAX_VER_DIST" in f.violation((2.0, 0.0, -6.0))
    assert "GF_MAX_HOR_DIST" in f.violation((2.0, 2.0, -1.0))


def test_a_polygon_must_be_simple_with_an_area():
    def pts(corners: list[tuple[float, float]]) -> list[FencePoint]:
        return [FencePoint(POLY_IN, n, e, float(len(corners))) for n, e in corners]

    for corners, why in (([(0, 0), (4, 4), (4, 0), (0, 4)], "cross"),  # a bow-tie
                         ([(0, 0), (1, 1), (2, 2)], "no area"),
                         ([(0, 0), (4, 0), (4, 0), (0, 4)], "same place"),
                         ([(0, 0), (4, 0), (4, 4), (2, -1), (0, 4)], "cross")):
        with pytest.raises(ItemRejected, match=why):
            compile_fence(pts(corners))
    assert compile_fence(pts([(0, 0), (4, 0), (4, 4), (2, 1), (0, 4)]))  # concave, simple: a fence


def test_fence_items_are_checked_one_by_one_and_as_a_whole():
    home = DEFAULT_HOME
    good = wire(polygon(POLY_IN, SQUARE))
    points = [parse_fence_item(it, home) for it in good]
    assert points[0].north == pytest.approx(-3.0, abs=1e-3) and points[2].east == pytest.approx(3.0, abs=1e-3)
    assert len(compile_fence(points)) == 1
    bad = [
        (good[0]._replace(frame=ml.MAV_FRAME_LOCAL_NED), "frame"),
        (good[0]._replace(x=math.nan), "latitude"),
        (good[0]._replace(x=48.5), "km from home"),
        (good[0]._replace(params=(2.0, 0.0, 0.0, 0.0)), "vertex count 2"),
        (good[0]._replace(params=(3.5, 0.0, 0.0, 0.0)), "vertex count 3.5"),
        (wire([circle(CIRCLE_IN, 0.0, 0.0, -5.0)])[0], "radius -5"),
        (good[0]._replace(command=ml.MAV_CMD_NAV_WAYPOINT), "not a fence item"),
    ]
    for item, why in bad:
        with pytest.raises(ItemRejected, match=why):
            parse_fence_item(item, home)
    with pytest.raises(ItemRejected, match="has not its 4 vertices in a row"):
        compile_fence(points[:3])
    with pytest.raises(ItemRejected, match="in a row"):
        compile_fence(points[:2] + [FencePoint(POLY_OUT, 0.0, 0.0, 4.0)] + points[2:])
    # a return point is kept, not a shape
    assert len(compile_fence([FencePoint(RETURN_POINT, 0.0, 0.0, 0.0), *points])) == 1


def texts(msgs: list) -> str:
    """The STATUSTEXTs joined (a long one comes in MAVLink 2 chunks)."""
    return "".join(m.text for m in of(msgs, "STATUSTEXT"))


def bench_upload(b: Bench, items: list[PlanItem], mtype: int = FENCE) -> list:
    """Upload a fence (or a mission) as a ground station does: MISSION_COUNT, each MISSION_REQUEST_INT answered."""
    b.send(ml.MAVLink_mission_count_message(1, 1, len(items), mtype))
    msgs = b.tick()
    out = list(msgs)
    for _ in range(len(items) + 2):
        reqs = [m for m in msgs if m.get_type() == "MISSION_REQUEST_INT"]
        if not reqs:
            break
        seq = reqs[-1].seq
        assert reqs[-1].mission_type == mtype
        it = items[seq]
        b.send(ml.MAVLink_mission_item_int_message(1, 1, seq, it.frame, it.command, 0, 1, *it.params,
                                                   round(it.x * 1e7), round(it.y * 1e7), it.z, mtype))
        msgs = b.tick()
        out += msgs
    return out


def test_fence_protocol_upload_download_clear_and_refusals():
    b = Bench()
    items = polygon(POLY_IN, SQUARE) + [circle(CIRCLE_OUT, 1.0, 1.0, 0.5)]
    msgs = bench_upload(b, items)
    (ack,) = of(msgs, "MISSION_ACK")
    assert ack.type == ml.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    assert any(m.text == "geofence accepted: 5 items" for m in of(msgs, "STATUSTEXT"))
    assert b.ap.fence.active and len(b.ap.fence.store.shapes) == 2 and len(b.ap.mission.store) == 0
    # download: the items as uploaded, mission_type FENCE; the mission stays empty
    b.send(ml.MAVLink_mission_request_list_message(1, 1, FENCE))
    (count,) = of(b.tick(), "MISSION_COUNT")
    assert count.count == 5 and count.mission_type == FENCE
    b.send(ml.MAVLink_mission_request_int_message(1, 1, 4, FENCE))
    (item,) = of(b.tick(), "MISSION_ITEM_INT")
    assert item.command == CIRCLE_OUT and item.param1 == 0.5 and item.mission_type == FENCE
    b.send(ml.MAVLink_mission_request_int_message(1, 1, 0, FENCE))
    assert of(b.tick(), "MISSION_ITEM_INT")[0].current == 0  # no current item in a fence
    b.send(ml.MAVLink_mission_request_list_message(1, 1, ml.MAV_MISSION_TYPE_MISSION))
    assert of(b.tick(), "MISSION_COUNT")[0].count == 0
    # SYS_STATUS: the geofence present, enabled and (on the ground at home, not flying) healthy
    sys_status = of(b.tick(260), "SYS_STATUS")[-1]
    bit = ml.MAV_SYS_STATUS_GEOFENCE
    assert sys_status.onboard_control_sensors_present & bit and sys_status.onboard_control_sensors_enabled & bit
    assert sys_status.onboard_control_sensors_health & bit
    b.ap.fence.outside = True  # as the check leaves it outside the fence: the health bit clears
    assert not STREAMS["SYS_STATUS"][1](b.ap).onboard_control_sensors_health & bit
    b.ap.fence.outside = False
    # MAV_CMD_DO_FENCE_ENABLE (MAVProxy's `fence disable` / `fence enable`): still present, not enabled
    enable = ml.MAV_CMD_DO_FENCE_ENABLE
    assert ack_result(b.command(enable, 0), enable) == ml.MAV_RESULT_ACCEPTED and not b.ap.fence.active
    sys_status = STREAMS["SYS_STATUS"][1](b.ap)
    assert sys_status.onboard_control_sensors_present & bit and not sys_status.onboard_control_sensors_enabled & bit
    assert ack_result(b.command(enable, 2), enable) == ml.MAV_RESULT_DENIED
    assert ack_result(b.command(enable, 1), enable) == ml.MAV_RESULT_ACCEPTED and b.ap.fence.active
    # a polygon cut short is refused with its reason; the fence before it stays
    short = polygon(POLY_IN, SQUARE)[:3] + [circle(CIRCLE_IN, 0.0, 0.0, 9.0), circle(CIRCLE_OUT, 1.0, 1.0, 0.5)]
    msgs = bench_upload(b, short)
    assert of(msgs, "MISSION_ACK")[0].type == ml.MAV_MISSION_INVALID_SEQUENCE
    assert "4 vertices in a row" in texts(msgs)
    assert len(b.ap.fence.store) == 5
    # its last item again (as a station does whose ACK was lost) is no ACCEPTED of the fence refused
    it = short[4]
    b.send(ml.MAVLink_mission_item_int_message(1, 1, 4, it.frame, it.command, 0, 1, *it.params, round(it.x * 1e7),
                                               round(it.y * 1e7), it.z, FENCE))
    assert not [a for a in of(b.tick(), "MISSION_ACK") if a.type == ml.MAV_MISSION_ACCEPTED]
    # a fence that leaves home outside is refused, as PX4's
    msgs = bench_upload(b, polygon(POLY_IN, [(5.0, 5.0), (9.0, 5.0), (9.0, 9.0), (5.0, 9.0)]))
    assert of(msgs, "MISSION_ACK")[0].type == ml.MAV_MISSION_DENIED and "home is outside it" in texts(msgs)
    # one transfer at a time: a fence upload while a mission upload is under way is refused
    b.send(ml.MAVLink_mission_count_message(1, 1, 2, ml.MAV_MISSION_TYPE_MISSION))
    b.tick()
    b.send(ml.MAVLink_mission_count_message(1, 1, 4, FENCE))
    msgs = b.tick()
    assert of(msgs, "MISSION_ACK")[0].type == ml.MAV_MISSION_DENIED and "under way" in texts(msgs)
    b.ap.mission.protocol.upload = None
    # nor a rally upload while the fence's is under way
    b.send(ml.MAVLink_mission_count_message(1, 1, 4, FENCE))
    b.tick()
    b.send(ml.MAVLink_mission_count_message(1, 1, 1, ml.MAV_MISSION_TYPE_RALLY))
    msgs = b.tick()
    assert of(msgs, "MISSION_ACK")[0].type == ml.MAV_MISSION_DENIED and "under way" in texts(msgs)
    b.ap.fence.protocol.upload = None
    # clear ALL: mission, fence and rally points, one answer
    b.send(ml.MAVLink_mission_clear_all_message(1, 1, ml.MAV_MISSION_TYPE_ALL))
    acks = of(b.tick(), "MISSION_ACK")
    assert len(acks) == 1 and acks[0].type == ml.MAV_MISSION_ACCEPTED
    assert not b.ap.fence.active and len(b.ap.fence.store) == 0


def test_outside_on_the_ground_is_not_ready_and_arming_is_refused_unless_forced():
    b = Bench()
    bench_upload(b, polygon(POLY_IN, SQUARE))
    gear = load_airframe("tilt_tri_2dof").vehicle.gear_height_m
    b.ap.on_sim_message(ml.MAVLink_tri_local_truth_message(0, 5.0, 0.0, -gear, 0.0, 0.0, 0.0, 1,
                                                           [1.0, 0.0, 0.0, 0.0]))  # 5 m north: outside
    b.tick(60)
    health = STREAMS["SYS_STATUS"][1](b.ap).onboard_control_sensors_health
    assert not health & ml.MAV_SYS_STATUS_GEOFENCE and not health & ml.MAV_SYS_STATUS_PREARM_CHECK
    arm = ml.MAV_CMD_COMPONENT_ARM_DISARM
    msgs = b.command(arm, 1)
    assert ack_result(msgs, arm) == ml.MAV_RESULT_DENIED and not b.ap.commander.status.armed
    assert "outside the geofence (outside the inclusion fence)" in texts(msgs)
    b.ap.fence.action = 0  # GF_ACTION 0: no geofence checks at all
    assert ack_result(b.command(arm, 1), arm) == ml.MAV_RESULT_ACCEPTED
    assert ack_result(b.command(arm, 0), arm) == ml.MAV_RESULT_ACCEPTED
    b.ap.fence.action = 2
    assert ack_result(b.command(arm, 1, 21196), arm) == ml.MAV_RESULT_ACCEPTED  # forced


def test_a_mission_that_leaves_the_fence_is_refused_at_its_start():
    b = Bench()
    bench_upload(b, polygon(POLY_IN, SQUARE))
    b.tick(2)
    rel = ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    for north, accepted in ((5.0, False), (2.0, True)):
        msgs = bench_upload(b, [PlanItem(rel, ml.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, math.nan), *ll(0.0, 0.0), 2.0),
                                PlanItem(rel, ml.MAV_CMD_NAV_WAYPOINT, (0.0, 0.3, 0.0, math.nan), *ll(north, 0.0),
                                         2.0)], ml.MAV_MISSION_TYPE_MISSION)
        assert of(msgs, "MISSION_ACK")[-1].type == ml.MAV_MISSION_ACCEPTED  # stored: checked when it starts
        arm, start = ml.MAV_CMD_COMPONENT_ARM_DISARM, ml.MAV_CMD_MISSION_START
        assert ack_result(b.command(arm, 1), arm) == ml.MAV_RESULT_ACCEPTED
        msgs = b.command(start, 0, 0)
        if accepted:
            assert ack_result(msgs, start) == ml.MAV_RESULT_ACCEPTED
        else:
            assert ack_result(msgs, start) == ml.MAV_RESULT_DENIED
            assert "item 1 is outside the geofence (outside the inclusion fence)" in texts(msgs)
            assert ack_result(b.command(arm, 0), arm) == ml.MAV_RESULT_ACCEPTED


def test_a_breachs_hold_point_is_clear_inside_the_fence_as_it_is_now():
    """The latest position checked inside in the last 3 s that is 0.5 m clear inside the fence now (all round and
    above); else the latest inside at all; none where the track is stale or the fence moved past it."""
    g = Geofence.__new__(Geofence)  # the geometry alone: a 3 m half-width square, no limits
    g.store = type("S", (), {})()
    g.store.shapes = compile_fence([FencePoint(POLY_IN, n, e, 4.0) for n, e in SQUARE])
    g.max_hor_dist_m = g.max_ver_dist_m = 0.0
    track = [(t, (x, 0.0, -2.0)) for t, x in ((0.0, 1.0), (0.2, 2.0), (0.4, 2.4), (0.6, 2.7), (0.8, 2.95))]
    assert hold_point(track, 1.0, g.violation) == (2.4, 0.0, -2.0)  # 0.6 m inside; 2.7 is 0.3 m only
    assert hold_point(track[3:], 1.0, g.violation) == (2.95, 0.0, -2.0)  # none clear: the latest inside
    assert hold_point(track, 3.5, g.violation) == (2.95, 0.0, -2.0)  # 3 s: the older ones are stale
    assert hold_point(track, 9.0, g.violation) is None
    g.max_ver_dist_m = 2.3  # a lower ceiling since: 2 m up is 0.3 m under it, inside but not clear
    assert hold_point(track, 1.0, g.violation) == (2.95, 0.0, -2.0)
    g.max_hor_dist_m = 1.5  # and a 1.5 m cylinder: only the first is inside
    assert hold_point(track, 1.0, g.violation) == (1.0, 0.0, -2.0)


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES)
def test_a_breach_holds_at_the_fence_and_back_inside_is_announced(airframe):
    """A 6 m square about home, on the EKF: a reposition outside it is refused (PX4's navigator); flown out on
    the sticks (POSCTL), the breach holds (GF_ACTION 2, PX4's default: POSCTL becomes Hold) back inside the
    fence; back inside is announced once, and a reposition inside is flown."""
    with SilSession(speed="max", seed=71, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        upload(gs, polygon(POLY_IN, SQUARE), mission_type=FENCE)
        ensure_airborne(gs, 2.0)
        lat, lon = ll(8.0, 0.0)
        assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, math.nan,
                              round(lat * 1e7), round(lon * 1e7), 2.0) == ml.MAV_RESULT_DENIED
        assert any("the target is outside the geofence" in t for t in gs.statustexts)
        sticks = [0, 0, 500, 0]
        stream = stick_stream(gs, lambda v: gs.conn.mav.manual_control_send(1, *v, 0), sticks)
        gs.set_mode(3, 0, each=stream)  # POSCTL
        sticks[0] = 700  # forward (north) at 0.67 of MPC_VEL_MANUAL
        gs.wait_until(lambda: any("geofence breached: outside the inclusion fence: holding" in t
                                  for t in gs.statustexts), 20.0, "the breach", stream)
        assert gs.position()[0] == pytest.approx(3.0, abs=0.5)
        gs.wait_until(lambda: gs.px4_mode == (4, 3), 3.0, "Hold", stream)  # POSCTL gave way
        gs.wait_sim_time(3.0, stream)  # Hold takes no sticks
        x = gs.position()[0]
        # braked and held back inside, HOLD_BACK_M along the path flown (it held at the edge, where the estimate's
        # wander took it out and in again: a second "back inside", a reposition cancelled by a new breach)
        assert 2.0 < x < 3.0 - 0.25, x
        holds_at = gs.position()
        gs.wait_sim_time(2.0, stream)
        assert math.dist(gs.position(), holds_at) < 0.15  # (the EKF's estimate)
        lat, lon = ll(1.0, 0.0)
        assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, math.nan,
                              round(lat * 1e7), round(lon * 1e7), 2.0) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: math.dist(gs.position()[:2], (1.0, 0.0)) < 0.2, 20.0, "the point inside")
        gs.wait_sim_time(2.0)
        assert gs.statustexts.count("geofence: back inside") == 1
        assert sum("geofence breached" in t for t in gs.statustexts) == 1  # once: no flapping at the edge
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES[:1])
def test_a_breach_in_a_pilots_loiter_on_the_sticks_holds_inside(airframe):
    """ArduCopter's LOITER flown on RC overrides (MAVProxy's `mode LOITER`, `rc 2 1300`): the breach holds,
    back inside, and the sticks fly no more (it said "hold continues" and the sticks flew on out of the fence).
    One airframe: the breach's hold is the one of the test above, flown on every hovering airframe."""
    with SilSession(speed="max", seed=72, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        upload(gs, polygon(POLY_IN, SQUARE), mission_type=FENCE)
        ensure_airborne(gs, 2.0)
        pulses = [1500, 1500, 1500, 1500]
        stream = stick_stream(gs, lambda v: send_override(gs, v), pulses, rate_hz=2.0)
        assert gs.command(ml.MAV_CMD_DO_SET_MODE, 1, 5, 0, each=stream) == ml.MAV_RESULT_ACCEPTED  # LOITER
        pulses[1] = 1250  # pitch forward
        gs.wait_until(lambda: any("geofence breached" in t for t in gs.statustexts), 20.0, "the breach", stream)
        assert any("geofence breached: outside the inclusion fence: holding" in t for t in gs.statustexts)
        gs.wait_sim_time(4.0, stream)  # the stick still forward
        assert 2.0 < gs.position()[0] < 3.0 - 0.25  # held back inside, not flown on
        assert sum("geofence breached" in t for t in gs.statustexts) == 1
        assert sil.alive()


@pytest.mark.parametrize("airframe", HOVER_AIRFRAMES[:1])
def test_a_return_through_an_exclusion_goes_on(airframe):
    """RTL's straight line home crosses an exclusion circle: the breach is announced and the return goes on
    (hold, GF_ACTION 2, is no stronger than a return), landing at home. One airframe: which action wins is the
    fence's logic, not the airframe's; the breaches themselves are flown on each above and below."""
    with SilSession(speed="max", seed=73, airframe=airframe, estimator="ground_truth") as (sil, gs):
        gs.wait_heartbeat()
        upload(gs, [circle(CIRCLE_OUT, 2.5, 0.0, 0.7)], mission_type=FENCE)
        ensure_airborne(gs, 2.0)
        for n, e in ((2.5, 2.0), (5.0, 0.0)):  # round the exclusion
            lat, lon = ll(n, e)
            assert gs.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0,
                                  math.nan, round(lat * 1e7), round(lon * 1e7), 2.0) == ml.MAV_RESULT_ACCEPTED
            gs.wait_until(lambda n=n, e=e: math.dist(gs.position()[:2], (n, e)) < 0.15, 20.0, "the reposition")
        assert not any("geofence breached" in t for t in gs.statustexts)
        gs.require(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH, what="RTL")
        gs.wait_until(lambda: any("geofence breached: inside an exclusion fence: return continues" in t
                                  for t in gs.statustexts), 30.0, "the breach on the way home")
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 60.0, "landing")
        assert math.hypot(*gs.position()[:2]) < 0.3
        assert sil.alive()


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_the_height_limit_returns_home_on_every_airframe(airframe):
    """GF_MAX_VER_DIST 2 m and GF_ACTION 3: a take-off to 3 m breaches at 2 m and returns home at 1.5 m, below
    the limit (RTL_RETURN_ALT's 3 m would climb on through it), and lands (the vehicle that cannot hover by its
    own circle motion's return)."""
    with SilSession(speed="max", seed=72, airframe=airframe) as (sil, gs):
        gs.wait_heartbeat()
        param_set(gs, "GF_MAX_VER_DIST", 2.0)
        param_set(gs, "GF_ACTION", 3.0)
        gs.wait_until(lambda: gs.ready_to_arm, 30.0, "ready to arm")
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_until(lambda: any("geofence breached: " in t and "GF_MAX_VER_DIST 2 m: returning home" in t
                                  for t in gs.statustexts), 30.0, "the breach of the height limit")
        heights: list[float] = []
        gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, 120.0,
                      "the return and landing", lambda: heights.append(-gs.position()[2]))
        if load_airframe(airframe).capabilities.hover:
            assert max(heights) < 2.5  # turned back at once, below the take-off's 3 m
        # (the vehicle that cannot hover lets its climb settle before the circle's return: up to 3 m, then down)
        assert any(f"returning home{'' if load_airframe(airframe).capabilities.hover else ' on a circle'} at 1.5 m"
                   in t for t in gs.statustexts)  # below the limit by its margin, not RTL_RETURN_ALT's 3 m
        assert math.hypot(*gs.position()[:2]) < 1.0
        assert sil.alive()
