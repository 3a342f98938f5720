"""Missions without processes: frames, validation, the protocol state machine, mission files, orbit geometry."""

from __future__ import annotations

import json
import math

import pytest
from frame_capture import FrameCapture

from airframes import load_airframe
from autopilot.app import Autopilot
from autopilot.gcs.command_frames import INT32_MAX, command_int_xyz
from autopilot.gcs.handlers import HANDLERS
from autopilot.gcs.link import GcsLink
from autopilot.gcs.telemetry import local_to_global as telemetry_local_to_global
from autopilot.geo import global_to_local, local_to_global
from autopilot.guidance.orbit import OrbitPath
from autopilot.mission.items import WireItem
from autopilot.mission.plan import (
    HomeItem,
    ItemRejected,
    Land,
    OrbitStep,
    PlanLimits,
    SetAttitude,
    Takeoff,
    Waypoint,
    parse_item,
    parse_upload_item,
)
from autopilot.mission.protocol import MAX_RETRIES, REQUEST_TIMEOUT_S
from autopilot.modes import FlightMode
from gcs_tools.mission_cli import to_plan
from gcs_tools.mission_file import MissionFileError, parse_plan, parse_yaml
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav

HOME = (47.397742, 8.545594, 12.0)
LIMITS = PlanLimits(HOME, 0.6, 3.0, 0.2)
NAN = math.nan


def item(cmd: int, frame: int = ml.MAV_FRAME_LOCAL_NED, params=(0.0, 0.0, 0.0, NAN), x=1.0, y=2.0, z=-3.0, seq=0):
    return WireItem(seq, frame, cmd, 1, tuple(params), x, y, z)


# --- frames ----------------------------------------------------------------------------------

def test_geo_round_trip_and_telemetry_agree():
    ned = (123.4, -56.7, -8.9)
    lat, lon, alt = local_to_global(HOME, ned)
    back = global_to_local(HOME, lat, lon, alt)
    assert all(abs(a - b) < 1e-6 for a, b in zip(ned, back, strict=True))

    lat_e7, lon_e7, alt_mm = telemetry_local_to_global(HOME, ned)
    assert (lat_e7, lon_e7) == (round(lat * 1e7), round(lon * 1e7)) and alt_mm == round(alt * 1000)


def test_command_int_frames_become_command_long_params():
    assert command_int_xyz(ml.MAV_FRAME_GLOBAL_INT, 473977420, 85455940, 20.0, HOME) == pytest.approx(
        (47.397742, 8.545594, 20.0))
    assert command_int_xyz(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 473977420, 85455940, 3.0, HOME)[2] == 15.0
    lat, lon, alt = command_int_xyz(ml.MAV_FRAME_LOCAL_NED, 20_000, -10_000, -4.0, HOME)
    assert global_to_local(HOME, lat, lon, alt) == pytest.approx((2.0, -1.0, -4.0))
    x, y, z = command_int_xyz(ml.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, 5.0, HOME)
    assert math.isnan(x) and math.isnan(y) and z == 5.0
    assert command_int_xyz(ml.MAV_FRAME_MISSION, 3, 4, 5.0, HOME) == (3.0, 4.0, 5.0)


# --- validation ------------------------------------------------------------------------------

def test_supported_items_become_local_steps():
    wp = parse_item(item(ml.MAV_CMD_NAV_WAYPOINT, params=(2.0, 0.0, 0.0, 90.0)), LIMITS)
    assert wp == Waypoint((1.0, 2.0, -3.0), 2.0, 0.2, pytest.approx(math.pi / 2))
    lat, lon, _ = local_to_global(HOME, (5.0, -5.0, 0.0))
    g = parse_item(item(ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, (0, 0.5, 0, NAN), lat, lon, 4.0),
                   LIMITS)
    assert isinstance(g, Waypoint) and g.pos == pytest.approx((5.0, -5.0, -4.0)) and g.radius_m == 0.5
    amsl = parse_item(item(ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_FRAME_GLOBAL, x=lat, y=lon, z=HOME[2] + 4.0), LIMITS)
    assert amsl.pos == pytest.approx((5.0, -5.0, -4.0))  # type: ignore[union-attr]
    to = parse_item(item(ml.MAV_CMD_NAV_TAKEOFF, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=0, y=0, z=3.0), LIMITS)
    assert to == Takeoff(-3.0, None)
    here = parse_item(item(ml.MAV_CMD_NAV_LAND, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=0, y=0, z=NAN), LIMITS)
    assert here == Land(None, None)
    att = parse_item(item(ml.MAV_CMD_TRI_DO_SET_ATTITUDE, ml.MAV_FRAME_MISSION, (10.0, -5.0, NAN, 0)), LIMITS)
    assert att == SetAttitude(pytest.approx(math.radians(10)), pytest.approx(math.radians(-5)), None)
    orbit = parse_item(item(ml.MAV_CMD_DO_ORBIT, params=(-2.0, 1.0, NAN, NAN)), LIMITS)
    assert isinstance(orbit, OrbitStep) and orbit.speed_m_s == -1.0 and orbit.radius_m == 2.0
    assert orbit.angle_rad == pytest.approx(2 * math.pi) and orbit.centre == (1.0, 2.0)


@pytest.mark.parametrize("wire, code", [
    (item(ml.MAV_CMD_CONDITION_YAW), ml.MAV_MISSION_UNSUPPORTED),
    (item(ml.MAV_CMD_NAV_WAYPOINT, frame=ml.MAV_FRAME_BODY_FRD), ml.MAV_MISSION_UNSUPPORTED_FRAME),
    (item(ml.MAV_CMD_NAV_WAYPOINT, params=(-1.0, 0, 0, NAN)), ml.MAV_MISSION_INVALID_PARAM1),
    (item(ml.MAV_CMD_NAV_WAYPOINT, params=(0, -1.0, 0, NAN)), ml.MAV_MISSION_INVALID_PARAM2),
    (item(ml.MAV_CMD_NAV_WAYPOINT, params=(0, 0, 0, math.inf)), ml.MAV_MISSION_INVALID_PARAM4),
    (item(ml.MAV_CMD_NAV_WAYPOINT, x=12_000.0), ml.MAV_MISSION_INVALID_PARAM5_X),
    (item(ml.MAV_CMD_NAV_WAYPOINT, z=1.0), ml.MAV_MISSION_INVALID_PARAM7),  # below the ground
    (item(ml.MAV_CMD_NAV_WAYPOINT, z=NAN), ml.MAV_MISSION_INVALID_PARAM5_X),
    (item(ml.MAV_CMD_NAV_TAKEOFF, z=-200.0), ml.MAV_MISSION_INVALID_PARAM7),
    (item(ml.MAV_CMD_DO_CHANGE_SPEED, params=(1, 50.0, -1, 0)), ml.MAV_MISSION_INVALID_PARAM2),
    (item(ml.MAV_CMD_DO_CHANGE_SPEED, params=(7, 1.0, -1, 0)), ml.MAV_MISSION_INVALID_PARAM1),
    (item(ml.MAV_CMD_DO_ORBIT, params=(0.1, 1.0, 0, 0)), ml.MAV_MISSION_INVALID_PARAM1),
    (item(ml.MAV_CMD_DO_ORBIT, params=(1.0, 3.0, 0, 0)), ml.MAV_MISSION_INVALID_PARAM2),  # v^2/r too high
    (item(ml.MAV_CMD_DO_ORBIT, params=(2.0, 1.0, 9, 0)), ml.MAV_MISSION_INVALID_PARAM3),
    (item(ml.MAV_CMD_TRI_DO_SET_ATTITUDE, params=(45.0, 0, NAN, 0)), ml.MAV_MISSION_INVALID_PARAM1),
    (item(ml.MAV_CMD_TRI_DO_SET_ATTITUDE, params=(0, NAN, NAN, 0)), ml.MAV_MISSION_INVALID_PARAM2),
])
def test_bad_items_are_refused_with_their_code(wire, code):
    with pytest.raises(ItemRejected) as e:
        parse_item(wire, LIMITS)
    assert e.value.code == code and len(str(e.value)) <= 50  # fits one STATUSTEXT


# --- the protocol, in-process, on the autopilot clock -----------------------------------------

@pytest.fixture
def vehicle():
    link = FrameCapture()
    ap = Autopilot(load_airframe("tilt_tri_2dof"), GcsLink([link]))
    ap.tick(1000)
    gcs = new_mav(255, 190)

    def feed(msg, src=(255, 190)) -> None:
        gcs.srcSystem, gcs.srcComponent = src
        m = new_mav(1, 1).parse_buffer(msg.pack(gcs))[0]
        HANDLERS[m.get_type()](ap, m)

    return ap, link, feed


def wire_int(seq: int, cmd: int = ml.MAV_CMD_NAV_WAYPOINT):
    return ml.MAVLink_mission_item_int_message(1, 1, seq, ml.MAV_FRAME_LOCAL_NED, cmd, 0, 1, 0, 0, 0, NAN,
                                               10_000 * (seq + 1), 0, -3.0, 0)


def test_unanswered_requests_are_retried_then_the_upload_cancelled(vehicle):
    ap, link, feed = vehicle
    feed(ml.MAVLink_mission_count_message(1, 1, 2, 0))
    assert [m.seq for m in link.take("MISSION_REQUEST_INT")] == [0]
    t_us = 1000
    requests = 0
    for _ in range(int((MAX_RETRIES + 2) * REQUEST_TIMEOUT_S / 0.004)):
        t_us += 4000
        ap.tick(t_us)
        requests += len([m for m in link.sent if m.get_type() == "MISSION_REQUEST_INT"])
        acks = [m for m in link.sent if m.get_type() == "MISSION_ACK"]
        link.sent.clear()
        if acks:
            break
    assert requests == MAX_RETRIES
    assert acks[0].type == ml.MAV_MISSION_OPERATION_CANCELLED
    assert len(ap.mission.store) == 0


def test_lost_final_ack_is_repeated_and_a_second_uploader_is_denied(vehicle):
    ap, link, feed = vehicle
    feed(ml.MAVLink_mission_count_message(1, 1, 1, 0))
    feed(wire_int(0))
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    feed(wire_int(0))  # the client never got our ACK and repeats its last item
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    feed(ml.MAVLink_mission_count_message(1, 1, 2, 0))
    link.sent.clear()
    feed(ml.MAVLink_mission_count_message(1, 1, 2, 0), src=(245, 190))  # another ground station
    ack = link.take("MISSION_ACK")[0]
    assert ack.type == ml.MAV_MISSION_DENIED and ack.target_system == 245
    feed(ml.MAVLink_mission_count_message(1, 1, 5000, 0))
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_NO_SPACE
    feed(ml.MAVLink_mission_request_int_message(1, 1, 9, 0))
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_INVALID_SEQUENCE


def test_mission_current_goes_out_on_change(vehicle):
    ap, link, feed = vehicle
    feed(ml.MAVLink_mission_count_message(1, 1, 3, 0))
    for seq in range(3):
        feed(wire_int(seq))
    link.sent.clear()
    ap.tick(5000)
    cur = link.take("MISSION_CURRENT")
    assert cur and (cur[-1].total, cur[-1].mission_state) == (3, ml.MISSION_STATE_NOT_STARTED)
    feed(ml.MAVLink_mission_set_current_message(1, 1, 2))
    ap.tick(9000)
    assert link.take("MISSION_CURRENT")[-1].seq == 2


def test_ardupilot_home_item_is_told_apart_from_a_first_waypoint():
    """Item 0 as ArduPilot's ground stations write it (a NAV_WAYPOINT at absolute altitude at home, here at
    another site's altitude) is home, not a waypoint; as PX4's write a first item (relative altitude), or
    anywhere but item 0, or 1 km off home, it is flown."""
    lat, lon = HOME[0], HOME[1]
    home = item(ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_FRAME_GLOBAL, x=lat, y=lon, z=488.0)
    assert parse_upload_item(home, LIMITS) == HomeItem()
    assert parse_upload_item(home._replace(frame=ml.MAV_FRAME_GLOBAL_INT), LIMITS) == HomeItem()
    # on the airframe that cannot hover, where waypoints are refused, home is not one
    assert parse_upload_item(home, LIMITS._replace(no_hover_reason="no hover")) == HomeItem()
    for flown in (home._replace(seq=1), home._replace(frame=ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, z=4.0),
                  home._replace(x=lat + math.degrees(1000.0 / 6378137.0))):
        assert isinstance(parse_upload_item(flown, LIMITS), Waypoint)


def test_a_mavproxy_mission_starts_on_the_ground_and_downloads_as_uploaded(vehicle):
    """MAVProxy's wp load: item 0 home, then the take-off. AUTO is accepted on the ground (the take-off is
    its first item to fly: with home taken as a waypoint it was refused, "needs takeoff first"), and a
    download gives back the three items, home included."""
    ap, link, feed = vehicle
    sent = [ml.MAVLink_mission_item_int_message(1, 1, 0, ml.MAV_FRAME_GLOBAL, ml.MAV_CMD_NAV_WAYPOINT, 1, 1, 0, 0,
                                                0, 0, 473977420, 85455940, 488.0, 0),
            ml.MAVLink_mission_item_int_message(1, 1, 1, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_CMD_NAV_TAKEOFF, 0,
                                                1, 0, 0, 0, NAN, 0, 0, 3.0, 0),
            ml.MAVLink_mission_item_int_message(1, 1, 2, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_CMD_NAV_WAYPOINT,
                                                0, 1, 0, 0, 0, NAN, 473977600, 85455940, 4.0, 0)]
    feed(ml.MAVLink_mission_count_message(1, 1, len(sent), 0))
    for m in sent:
        feed(m)
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    assert isinstance(ap.mission.store.steps[0], HomeItem) and not ap.commander.status.flying
    assert ap.commander.set_mode(FlightMode.AUTO_MISSION, ap.t)[0] == ml.MAV_RESULT_ACCEPTED
    feed(ml.MAVLink_mission_request_list_message(1, 1, 0))
    assert link.take("MISSION_COUNT")[0].count == 3
    got = []
    for seq in range(3):
        feed(ml.MAVLink_mission_request_int_message(1, 1, seq, 0))
        got += link.take("MISSION_ITEM_INT")
    assert [(g.seq, g.frame, g.command, g.x, g.y, g.z) for g in got] == [
        (m.seq, m.frame, m.command, m.x, m.y, m.z) for m in sent]


def test_a_waypoint_mission_from_the_ground_takes_off_for_px4_stations_and_is_refused_ardupilot_style(vehicle):
    """PX4's navigator climbs on the spot to the first waypoint's altitude (MAVSDK's and QGC's "arm, start
    mission" with waypoints only): it was refused, "needs takeoff first". ArduCopter refuses AUTO on the
    ground without a take-off item: a station speaking ArduPilot's modes keeps that answer."""
    ap, link, feed = vehicle
    feed(ml.MAVLink_mission_count_message(1, 1, 1, 0))
    feed(wire_int(0))  # a waypoint 1 m north, 3 m up
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    speaks_ardupilot = ap.commander.ardupilot_names
    ap.commander.ardupilot_names = lambda: True
    result, reason = ap.commander.set_mode(FlightMode.AUTO_MISSION, ap.t)
    assert result == ml.MAV_RESULT_DENIED and "takeoff" in reason
    ap.commander.ardupilot_names = speaks_ardupilot
    assert ap.commander.set_mode(FlightMode.AUTO_MISSION, ap.t)[0] == ml.MAV_RESULT_ACCEPTED
    # (flown in tests/test_mavsdk.py: the climb on the spot, then the item)


def test_dronekits_mission_round_trip_the_ardupilot_way(vehicle):
    """DroneKit's commands: download (it asks for item 0 even of an empty mission, and waits for it), clear
    (keeping that item 0, home), add, upload (it answers MISSION_REQUEST only), download again. For a station
    speaking ArduPilot's (its REQUEST_DATA_STREAM) an empty mission is home alone, as ArduPilot's are never
    empty, and its uploads are asked with MISSION_REQUEST, as ArduPilot asks (it was asked MISSION_REQUEST_INT
    and the upload timed out); an item answered as MISSION_ITEM_INT (DroneKit's CommandInt, MAVProxy's) is
    taken. A PX4 station sees the mission as stored: empty, then the three items."""
    ap, link, feed = vehicle
    dronekit = (255, 0)
    feed(ml.MAVLink_request_data_stream_message(0, 0, 0, 4, 1), src=dronekit)
    feed(ml.MAVLink_mission_request_list_message(1, 0, 0), src=dronekit)
    assert link.take("MISSION_COUNT")[0].count == 1
    feed(ml.MAVLink_mission_request_message(1, 0, 0, 0), src=dronekit)
    (home,) = link.take("MISSION_ITEM")
    assert (home.seq, home.frame, home.command) == (0, ml.MAV_FRAME_GLOBAL, ml.MAV_CMD_NAV_WAYPOINT)
    lat, lon, alt = ap.home
    assert (home.x, home.y, home.z) == pytest.approx((lat, lon, alt), abs=1e-5)
    feed(ml.MAVLink_mission_request_message(1, 0, 1, 0), src=dronekit)  # beyond home: none
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_INVALID_SEQUENCE
    feed(ml.MAVLink_mission_request_list_message(1, 0, 0))  # the PX4 station: the empty mission
    assert link.take("MISSION_COUNT")[0].count == 0

    rel = ml.MAV_FRAME_GLOBAL_RELATIVE_ALT
    upload = [home,
              ml.MAVLink_mission_item_message(1, 0, 1, rel, ml.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, 0, 0, 0, 5.0),
              ml.MAVLink_mission_item_int_message(1, 0, 2, rel, ml.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                                  round((lat + 5e-5) * 1e7), round(lon * 1e7), 5.0)]
    feed(ml.MAVLink_mission_count_message(1, 0, len(upload), 0), src=dronekit)
    for m in upload:
        assert [r.seq for r in link.take("MISSION_REQUEST")] == [m.seq]
        m.target_system = 1
        feed(m, src=dronekit)
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    assert isinstance(ap.mission.store.steps[0], HomeItem) and len(ap.mission.store) == 3
    for station in (dronekit, (255, 190)):  # both see the three items as stored
        feed(ml.MAVLink_mission_request_list_message(1, 0, 0), src=station)
        assert link.take("MISSION_COUNT")[0].count == 3
        feed(ml.MAVLink_mission_request_int_message(1, 0, 2, 0), src=station)
        assert link.take("MISSION_ITEM_INT")[0].x == round((lat + 5e-5) * 1e7)


def test_an_ardupilot_station_that_only_answers_the_int_form_gets_it_after_two_retries(vehicle):
    """A station taken for an ArduPilot one (its stream request) that ignores MISSION_REQUEST: after two unanswered
    retries the requests alternate, and the upload goes on in the form it answers."""
    ap, link, feed = vehicle
    feed(ml.MAVLink_request_data_stream_message(0, 0, 0, 4, 1))
    feed(ml.MAVLink_mission_count_message(1, 1, 2, 0))
    asked = []
    t_us = 1000
    while "MISSION_REQUEST_INT" not in asked:
        t_us += 4000
        ap.tick(t_us)
        asked += [m.get_type() for m in link.sent if m.get_type().startswith("MISSION_REQUEST")]
        link.sent.clear()
        assert t_us < 1000 + 1e6 * 4 * REQUEST_TIMEOUT_S
    assert asked == ["MISSION_REQUEST"] * 3 + ["MISSION_REQUEST_INT"]  # the count's, two retries, then the other
    feed(wire_int(0))
    assert [m.seq for m in link.take("MISSION_REQUEST_INT")] == [1]
    feed(wire_int(1))
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED and len(ap.mission.store) == 2


def test_a_px4_stations_mission_is_downloaded_as_stored_by_an_ardupilot_station(vehicle):
    """No home is put ahead of a PX4 station's mission: the items keep their numbers for every station (what
    MISSION_CURRENT and MISSION_SET_CURRENT count)."""
    ap, link, feed = vehicle
    feed(ml.MAVLink_mission_count_message(1, 1, 2, 0))
    feed(wire_int(0))
    feed(wire_int(1))
    assert link.take("MISSION_ACK")[0].type == ml.MAV_MISSION_ACCEPTED
    feed(ml.MAVLink_request_data_stream_message(0, 0, 0, 4, 1), src=(255, 0))
    feed(ml.MAVLink_mission_request_list_message(1, 0, 0), src=(255, 0))
    assert link.take("MISSION_COUNT")[0].count == 2
    feed(ml.MAVLink_mission_request_message(1, 0, 0, 0), src=(255, 0))
    (first,) = link.take("MISSION_ITEM")
    assert (first.seq, first.frame, first.x) == (0, ml.MAV_FRAME_LOCAL_NED, pytest.approx(1.0))


# --- mission files -----------------------------------------------------------------------------

def test_yaml_schema_and_errors():
    items = parse_yaml({"items": ["rtl", {"takeoff": 3}, {"waypoint": [1, 2, -3], "hold": 1, "yaw": 90},
                                  {"attitude": [5, 0]}, {"land": None},
                                  {"orbit": {"radius": 2, "speed": 0.5, "turns": 2, "yaw": "tangent"}}]})
    assert [i.command for i in items] == [ml.MAV_CMD_NAV_RETURN_TO_LAUNCH, ml.MAV_CMD_NAV_TAKEOFF,
                                          ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_CMD_TRI_DO_SET_ATTITUDE,
                                          ml.MAV_CMD_NAV_LAND, ml.MAV_CMD_DO_ORBIT]
    assert items[2].params == (1.0, 0.0, 0.0, 90.0) and (items[2].x, items[2].y, items[2].z) == (1, 2, -3)
    assert items[5].params[3] == pytest.approx(4 * math.pi)
    for bad, what in [({"items": [{"waypoint": [1, 2]}]}, "3 numbers"), ({"items": [{"jump": 3}]}, "exactly one"),
                      ({"items": [{"waypoint": [1, 2, 3], "speed": 2}]}, "exactly one"),
                      ({"items": [{"takeoff": 3, "hold": 1}]}, "unknown key"), ({"items": []}, "non-empty")]:
        with pytest.raises(MissionFileError, match=what):
            parse_yaml(bad)


def test_qgc_plan_round_trip_and_complex_items_refused():
    items = parse_yaml({"items": [{"takeoff": 3}, {"waypoint": [1, 2, -3]}, {"land": [0, 0]}]})
    plan = json.loads(json.dumps(to_plan(items)))  # NaN travels as null
    back = parse_plan(plan)
    assert [(i.frame, i.command) for i in back] == [(i.frame, i.command) for i in items]
    assert math.isnan(back[0].params[3])
    plan["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey"})
    with pytest.raises(MissionFileError, match="survey"):
        parse_plan(plan)
    with pytest.raises(MissionFileError, match="Plan"):
        parse_plan({"fileType": "GeoFence"})


# --- orbit geometry ----------------------------------------------------------------------------

def test_orbit_is_clockwise_for_positive_speed_and_carries_its_derivatives():
    orbit = OrbitPath((0.0, 0.0), -3.0, 2.0, 1.0, ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER, math.inf,
                      (2.0, 0.0, -3.0), 0.0)  # starts on the circle, north of the centre
    for _ in range(2000):
        goal = orbit.step(0.004, orbit.point())
    assert goal.vel_ned is not None and goal.acc_ned is not None and goal.pos_ned is not None
    assert orbit.omega == pytest.approx(0.5)
    x, y, _ = goal.pos_ned
    assert math.hypot(x, y) == pytest.approx(2.0) and orbit.theta > 0  # north -> east: clockwise from above
    vx, vy, _ = goal.vel_ned
    assert x * vx + y * vy == pytest.approx(0.0, abs=1e-9) and math.hypot(vx, vy) == pytest.approx(1.0)
    ax, ay, _ = goal.acc_ned
    assert math.hypot(ax, ay) == pytest.approx(0.5) and x * ax + y * ay < 0  # centripetal
    yaw, rate = orbit.yaw()  # type: ignore[misc]
    assert math.cos(yaw) * -x + math.sin(yaw) * -y == pytest.approx(2.0) and rate == pytest.approx(0.5)
