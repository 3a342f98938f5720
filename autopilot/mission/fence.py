"""Geofence: the fence a ground station uploads (mission protocol, mission_type FENCE: QGC's GeoFence plan,
MAVSDK's geofence plugin), PX4's distance and height limits, and the breach action.

Fence items (common.xml), in a global frame (lat/lon degrees; altitude unused), converted once to the local
frame of home (which does not move here: no DO_SET_HOME):

* MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION: param1 the polygon's vertex count, its vertices
  consecutive items with the same command and count (3 to 100); an inclusion's param2 its group;
* MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION: param1 the radius (m); an inclusion's param2 its group;
* MAV_CMD_NAV_FENCE_RETURN_POINT: kept (a download gives it back) and not flown (ArduPlane's).

Each item is checked as it arrives (frame, command, finite coordinates within 100 km of home, a vertex count,
radius or group that is one); the whole fence once the last arrives: each polygon's vertices all there, a
simple polygon (no edges crossing, no repeated vertex) with an area, and, as PX4's, home inside it and, in
flight, the vehicle too. A bad fence is refused with its reason and the previous one stays; at most 256 items.
Inside means inside every inclusion shape of at least one group (common.xml; with every shape in group 0,
the default: inside all of them, as PX4 and ArduPilot decide) and outside every exclusion shape;
GF_MAX_HOR_DIST and GF_MAX_VER_DIST (m from home, above home; 0 off) add PX4's cylinder about home. Every
return (RTL, a mission's, circle motion's) flies below GF_MAX_VER_DIST (at least CEILING_MARGIN_M below it,
descending to that first if above), whatever GF_ACTION or DO_FENCE_ENABLE say: the limit is the operator's.

Checked at 5 Hz (PX4's navigator's rate), on a valid estimate only (the estimator's GPS-loss failsafe flies
its dead reckoning). A breach (armed and flying) is announced (CRITICAL, with what was crossed) and acted on
once by GF_ACTION, PX4's numbers: 0 none, 1 warning only, 2 hold (default, as PX4; where the airframe cannot
hover it circles), 3 return, 4 terminate (motors off until a reboot, as PX4's flight termination), 5 land. A
stronger action already flying goes on (a landing always; a return for hold and land; a hold for hold). The
breach stays latched until the vehicle has been inside for REARM_S: then "back inside" is announced and a new
breach acts again (no flapping at the edge). A hold (GF_ACTION 2, or one already flying: a pilot's LOITER on the
sticks, a reposition, whose leg and speed caps end) holds back inside, at the latest position checked inside in
the last TRACK_S that is HOLD_BACK_M or more inside the fence as it is now (hold_point), else the latest inside
it at all, not where the breach was seen: held at the edge, the estimate's wander (~0.1 m) took it in and out,
a "back inside" and a new breach every few seconds, a reposition cancelled by the next. Outside on
the ground, SYS_STATUS's geofence health and PREARM_CHECK bits are clear and arming is refused (GF_ACTION
above 0), unless forced; a DO_REPOSITION (MAVSDK's goto_location) to a target outside is refused (GF_ACTION 2
and above), as PX4's navigator does, and a mission whose points (waypoints, loiters, take-offs, orbits) leave
the fence is refused at its start (PX4 checks its feasibility before flight; here not at upload). Not checked:
offboard or GUIDED targets (the breach catches those).
MAV_CMD_DO_FENCE_ENABLE (param1 0 / 1) turns the checks off and on (enabled while outside in flight, the next
check breaches). Rally points (mission_type RALLY): mission/rally.py; a return passes over those outside.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

from autopilot.commander import ACCEPTED, DENIED
from autopilot.failsafes import returning_to
from autopilot.gcs.commands import Params, command, terminate
from autopilot.gcs.tick_hooks import tick_hook
from autopilot.geo import global_to_local
from autopilot.guidance.goals import PositionGoal
from autopilot.mission.items import GLOBAL_FRAMES, WireItem, command_name
from autopilot.mission.plan import ItemRejected
from autopilot.mission.protocol import MissionProtocol
from autopilot.modes import FlightMode
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot
    from autopilot.types import Vec3

POLY_IN, POLY_OUT = ml.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, ml.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_IN, CIRCLE_OUT = ml.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, ml.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RETURN_POINT = ml.MAV_CMD_NAV_FENCE_RETURN_POINT
FENCE_COMMANDS = {POLY_IN, POLY_OUT, CIRCLE_IN, CIRCLE_OUT, RETURN_POINT}
MAX_RANGE_M = 100_000.0  # a fence point farther from home than this is a typo, not a fence
MAX_VERTICES = 100
MAX_GROUP = 255
MAX_FENCE_ITEMS = 256  # the check runs a few times a second over every shape: a fence, not a map
MIN_AREA_M2 = 0.01
CHECK_PERIOD_S = 0.2  # PX4's navigator checks its geofence at 5 Hz
REARM_S = 1.0  # inside this long after a breach: announced, and a new breach acts again (no flapping at the edge)
HOLD_BACK_M = 0.5  # a breach's hold this far inside the fence where it can (the estimate wanders ~0.1 m)
TRACK_S = 3.0  # positions checked inside this recently are a breach's hold points
CLEARANCE_DIRECTIONS = tuple((math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8))
GF_NONE, GF_WARN, GF_HOLD, GF_RTL, GF_TERMINATE, GF_LAND = range(6)
CEILING_MARGIN_M = 0.5  # a return flies this far below GF_MAX_VER_DIST (half of it where that is under 1 m)


def ceiling_below(max_ver_dist_m: float) -> float:
    """The return ceiling (Commander.return_ceiling_m) of a height limit: 0 (none) without one."""
    if max_ver_dist_m <= 0.0:
        return 0.0
    return max_ver_dist_m - CEILING_MARGIN_M if max_ver_dist_m > 2 * CEILING_MARGIN_M else 0.5 * max_ver_dist_m


class FencePoint(NamedTuple):
    """One validated fence item, in the local frame of home."""

    command: int
    north: float
    east: float
    value: float  # the vertex count of a polygon vertex, the radius of a circle, 0 for the return point
    group: int = 0  # an inclusion's group (param2): inside every shape of one group is inside


class Shape(NamedTuple):
    inclusion: bool
    vertices: tuple[tuple[float, float], ...]  # a polygon's (north, east); empty for a circle
    centre: tuple[float, float]
    radius: float
    group: int = 0
    box: tuple[float, float, float, float] = (-math.inf, math.inf, -math.inf, math.inf)  # n, e bounds

    def contains(self, n: float, e: float) -> bool:
        lo_n, hi_n, lo_e, hi_e = self.box
        if not (lo_n <= n <= hi_n and lo_e <= e <= hi_e):
            return False
        if not self.vertices:
            return math.hypot(n - self.centre[0], e - self.centre[1]) <= self.radius
        inside = False  # crossings of a ray due east (even-odd rule)
        vs = self.vertices
        j = len(vs) - 1
        for i in range(len(vs)):
            (ni, ei), (nj, ej) = vs[i], vs[j]
            if (ni > n) != (nj > n) and e < ei + (n - ni) * (ej - ei) / (nj - ni):
                inside = not inside
            j = i
        return inside


def global_point_ne(item: WireItem, home: tuple[float, float, float], where: str,
                    max_range_m: float = MAX_RANGE_M) -> tuple[float, float]:
    """An item's latitude / longitude as (north, east) about home, refused (ItemRejected) in a frame that is not
    global, without a latitude / longitude, or beyond max_range_m: what a fence item and a rally point share."""
    if item.frame not in GLOBAL_FRAMES:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED_FRAME, f"{where}: frame {item.frame} (a global one, please)")
    if not (math.isfinite(item.x) and math.isfinite(item.y) and -90.0 <= item.x <= 90.0
            and -180.0 <= item.y <= 180.0):
        raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM5_X, f"{where}: no latitude / longitude")
    n, e, _ = global_to_local(home, item.x, item.y, home[2])
    if math.hypot(n, e) > max_range_m:
        raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM5_X, f"{where}: {math.hypot(n, e) / 1000:.0f} km from home")
    return n, e


def parse_fence_item(item: WireItem, home: tuple[float, float, float]) -> FencePoint:
    """One uploaded fence item, checked on its own (ItemRejected with the MAV_MISSION_RESULT and why)."""
    where = f"fence item {item.seq} ({command_name(item.command)})"
    if item.command not in FENCE_COMMANDS:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED, f"{where}: not a fence item")
    n, e = global_point_ne(item, home, where)
    p1, p2 = item.params[0], item.params[1]
    group = 0
    if item.command in (POLY_IN, CIRCLE_IN):
        if not (math.isfinite(p2) and p2 == int(p2) and 0 <= p2 <= MAX_GROUP):
            raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM2, f"{where}: inclusion group {p2:g} (0 to {MAX_GROUP})")
        group = int(p2)
    if item.command in (POLY_IN, POLY_OUT):
        if not (math.isfinite(p1) and p1 == int(p1) and 3 <= p1 <= MAX_VERTICES):
            raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM1, f"{where}: vertex count {p1:g} (3 to {MAX_VERTICES})")
    elif item.command in (CIRCLE_IN, CIRCLE_OUT):
        if not (math.isfinite(p1) and 0.0 < p1 <= MAX_RANGE_M):
            raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM1, f"{where}: radius {p1:g} m")
    else:
        p1 = 0.0
    return FencePoint(item.command, n, e, p1, group)


def _segments_cross(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float],
                    d: tuple[float, float]) -> bool:
    """Segments ab and cd cross or touch (orientation tests; collinear overlaps count)."""
    def orient(p: tuple[float, float], q: tuple[float, float], r: tuple[float, float]) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def within(p: tuple[float, float], q: tuple[float, float], r: tuple[float, float]) -> bool:
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if (o1 > 0) != (o2 > 0) and (o3 > 0) != (o4 > 0) and o1 and o2 and o3 and o4:
        return True
    return any(o == 0.0 and within(p, q, r) for o, p, q, r in ((o1, a, b, c), (o2, a, b, d), (o3, c, d, a),
                                                              (o4, c, d, b)))


def polygon_refusal(vs: tuple[tuple[float, float], ...]) -> str:
    """Why a polygon is no fence ("" if it is one): repeated vertices, no area, edges that cross (the
    polygon must be simple, as common.xml says)."""
    n = len(vs)
    if len({(round(a, 3), round(b, 3)) for a, b in vs}) < n:
        return "two vertices in the same place"
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbours share a vertex
            if _segments_cross(vs[i], vs[(i + 1) % n], vs[j], vs[(j + 1) % n]):
                return f"edges {i}-{(i + 1) % n} and {j}-{(j + 1) % n} cross"
    area = 0.5 * abs(sum(vs[i][0] * vs[(i + 1) % n][1] - vs[(i + 1) % n][0] * vs[i][1] for i in range(n)))
    if area < MIN_AREA_M2:
        return f"no area ({area:.2f} m^2)"
    return ""


def compile_fence(points: list[FencePoint]) -> list[Shape]:
    """The shapes of a whole upload: each polygon's vertices consecutive, all there, and a simple polygon with
    an area (ItemRejected if not)."""
    shapes: list[Shape] = []
    i = 0
    while i < len(points):
        p = points[i]
        if p.command in (CIRCLE_IN, CIRCLE_OUT):
            r = p.value
            shapes.append(Shape(p.command == CIRCLE_IN, (), (p.north, p.east), r, p.group,
                                (p.north - r, p.north + r, p.east - r, p.east + r)))
            i += 1
        elif p.command == RETURN_POINT:
            i += 1
        else:
            count = int(p.value)
            group = points[i:i + count]
            if len(group) < count or any(q.command != p.command or int(q.value) != count or q.group != p.group
                                         for q in group):
                raise ItemRejected(ml.MAV_MISSION_INVALID_SEQUENCE,
                                   f"fence refused: the polygon at item {i} has not its {count} vertices in a row")
            vs = tuple((q.north, q.east) for q in group)
            why = polygon_refusal(vs)
            if why:
                raise ItemRejected(ml.MAV_MISSION_INVALID_SEQUENCE, f"fence refused: the polygon at item {i}: {why}")
            ns, es = [v[0] for v in vs], [v[1] for v in vs]
            shapes.append(Shape(p.command == POLY_IN, vs, (0.0, 0.0), 0.0, p.group, (min(ns), max(ns), min(es),
                                                                                     max(es))))
            i += count
    return shapes


def violation_of(shapes: list[Shape], n: float, e: float) -> str:
    """What (n, e) is outside of among the shapes ("" when inside): inside means inside every inclusion shape
    of at least one inclusion group (common.xml's groups, param2; one group, the default: inside all of them,
    as PX4 and ArduPilot), and outside every exclusion shape."""
    groups: dict[int, bool] = {}
    for s in shapes:
        if s.inclusion:
            groups[s.group] = groups.get(s.group, True) and s.contains(n, e)
    if groups and not any(groups.values()):
        return "outside the inclusion fence"
    if any(not s.inclusion and s.contains(n, e) for s in shapes):
        return "inside an exclusion fence"
    return ""


@dataclass
class FenceStore:
    """The fence as uploaded (for downloads) and as shapes (for the check); the mission protocol's store."""

    items: list[WireItem] = field(default_factory=list)
    steps: list[FencePoint] = field(default_factory=list)
    shapes: list[Shape] = field(default_factory=list)
    current: int = 0

    def __len__(self) -> int:
        return len(self.items)

    def replace(self, items: list[WireItem], steps: list[FencePoint]) -> None:
        self.items, self.steps, self.shapes = list(items), list(steps), compile_fence(list(steps))

    def clear(self) -> None:
        self.replace([], [])


class Geofence:
    def __init__(self, ap: Autopilot) -> None:
        self.ap = ap
        self.store = FenceStore()
        self.protocol = MissionProtocol(self.store, ap.gcs.send, ap.gcs.statustext,
                                        lambda item: parse_fence_item(item, ap.home), self._new_fence,
                                        mission_type=ml.MAV_MISSION_TYPE_FENCE, label="geofence",
                                        validate_all=self._validate_all, max_items=MAX_FENCE_ITEMS)
        self.action = GF_HOLD  # GF_ACTION
        self.max_hor_dist_m = 0.0  # GF_MAX_HOR_DIST (0: off)
        self.max_ver_dist_m = 0.0  # GF_MAX_VER_DIST (0: off)
        self.enabled = True  # MAV_CMD_DO_FENCE_ENABLE (MAVProxy's `fence enable` / `fence disable`)
        self.outside = False  # the last check's verdict, in flight or not (SYS_STATUS's health bit, pre-arm)
        self.breached = False  # latched in flight from the breach until REARM_S back inside
        self.breaches = 0
        self._next_check_t = -math.inf
        self._inside_since: float | None = None
        self._inside_track: list[tuple[float, Vec3]] = []  # in flight: (t, position) checked inside, oldest first
        ap.mission.executor.position_refusal = self._mission_point_refusal  # a mission's points, at its start

    def _mission_point_refusal(self, pos_ned: Vec3) -> str:
        return self.violation(pos_ned) if self.guards() else ""

    def _new_fence(self) -> None:
        self._next_check_t = -math.inf  # checked against the new fence at the next tick

    def _validate_all(self, points: list[FencePoint]) -> None:
        """A whole upload: its polygons (compile_fence), and, as PX4's, refused where home is outside it, or the
        vehicle in flight (it would breach the moment the fence is taken)."""
        shapes = compile_fence(points)
        if violation_of(shapes, 0.0, 0.0):
            raise ItemRejected(ml.MAV_MISSION_DENIED, "geofence refused: home is outside it")
        st = self.ap.commander.status
        if st.armed and st.flying:
            n, e, _ = self.ap.state.pos_ned
            if violation_of(shapes, n, e):
                raise ItemRejected(ml.MAV_MISSION_DENIED, "geofence refused: the vehicle is outside it")

    @property
    def present(self) -> bool:
        """Anything to check: shapes or a limit (SYS_STATUS reports the geofence present)."""
        return bool(self.store.shapes) or self.max_hor_dist_m > 0.0 or self.max_ver_dist_m > 0.0

    @property
    def active(self) -> bool:
        """Present and enabled: checked (SYS_STATUS reports it enabled)."""
        return self.enabled and self.present

    def violation(self, pos_ned: Vec3) -> str:
        """What the position is outside of ("" when inside everything)."""
        n, e, d = pos_ned
        if self.max_ver_dist_m > 0.0 and -d > self.max_ver_dist_m:
            return f"{-d:.1f} m above home, GF_MAX_VER_DIST {self.max_ver_dist_m:g} m"
        if self.max_hor_dist_m > 0.0 and math.hypot(n, e) > self.max_hor_dist_m:
            return f"{math.hypot(n, e):.1f} m from home, GF_MAX_HOR_DIST {self.max_hor_dist_m:g} m"
        return violation_of(self.store.shapes, n, e)

    def guards(self) -> bool:
        """Checked and acted on (GF_ACTION hold or stronger): arming and targets outside are refused."""
        return self.active and self.action not in (GF_NONE, GF_WARN)

    def arming_refusal(self, ap: Autopilot) -> str:
        if self.action == GF_NONE or not self.active:
            return ""
        why = self.violation(ap.state.pos_ned)
        return f"arming refused: outside the geofence ({why})" if why else ""

    def target_refusal(self, what: str, target_ned: Vec3) -> str:
        """A target to fly to outside the fence (DO_REPOSITION, MAVSDK's goto_location) is refused, as PX4's
        navigator refuses it (GF_ACTION hold or stronger)."""
        if not self.guards():
            return ""
        why = self.violation(target_ned)
        return f"{what} refused: the target is outside the geofence ({why})" if why else ""


def _act(ap: Autopilot, action: int, why: str) -> str:
    """GF_ACTION on a breach; what was done, for the announcement ("" when the action announced itself). A
    stronger action already flying is never undone: a landing goes on, a return goes on for hold and land, a
    hold or a circle goes on for hold."""
    c = ap.commander
    mode = c.status.mode
    if action == GF_WARN:
        return "warning only (GF_ACTION 1)"
    if action == GF_TERMINATE:
        terminate(ap, f"geofence breached: {why}")
        return ""
    if c.landing or mode == FlightMode.AUTO_LAND:
        return "landing continues"
    if mode == FlightMode.AUTO_RTL and action in (GF_RTL, GF_HOLD):
        return "return continues"
    if action == GF_RTL and c.set_mode(FlightMode.AUTO_RTL, ap.t)[0] == ACCEPTED:
        return returning_to(c.activity)
    if action == GF_LAND and c.set_mode(FlightMode.AUTO_LAND, ap.t)[0] == ACCEPTED:
        return "landing"
    if mode in (FlightMode.AUTO_LOITER, FlightMode.ORBIT) and c.activity is None:
        pilots = ap.manual.pilot_loiter(ap)
        if pilots:
            c.hold(ap.t, ap.state)  # a pilot's LOITER on the sticks: a hold of the autopilot's own (no sticks)
        _hold_inside(ap)
        return "holding" if pilots else "hold continues"
    c.hold(ap.t, ap.state)
    if c.status.mode == FlightMode.AUTO_LOITER:
        _hold_inside(ap)
        return "holding"
    return "circling" if c.status.mode == FlightMode.ORBIT else f"{c.status.mode.label} continues"


def clear_inside(violation: Callable[[Vec3], str], p: Vec3) -> bool:
    """p, and every point HOLD_BACK_M from it in eight horizontal directions and above it, inside the fence."""
    n, e, d = p
    if violation(p) or violation((n, e, d - HOLD_BACK_M)):
        return False
    return not any(violation((n + HOLD_BACK_M * c, e + HOLD_BACK_M * s, d)) for c, s in CLEARANCE_DIRECTIONS)


def hold_point(track: list[tuple[float, Vec3]], t: float, violation: Callable[[Vec3], str]) -> Vec3 | None:
    """Of the positions checked inside in the last TRACK_S (oldest first), the latest HOLD_BACK_M clear inside the
    fence as it is now (``violation``: "" inside), else the latest inside it at all; None without any (a fence
    changed since, a track left stale by an estimator outage, a fence enabled outside)."""
    recent = [p for tp, p in track if t - tp <= TRACK_S]
    for p in reversed(recent):
        if clear_inside(violation, p):
            return p
    for p in reversed(recent):
        if not violation(p):
            return p
    return None


def _hold_inside(ap: Autopilot) -> None:
    """A hover hold's point moved back inside the fence (hold_point), at rest (a reposition's caps end)."""
    f = ap.fence
    point = hold_point(f._inside_track, ap.t, f.violation)
    if point is not None and ap.commander.status.mode == FlightMode.AUTO_LOITER:
        ap.navigator.set_speed_limits(None)
        ap.navigator.set_position_goal(PositionGoal(point, None, None, None, None))


@command(ml.MAV_CMD_DO_FENCE_ENABLE)
def do_fence_enable(ap: Autopilot, p: Params) -> tuple[int, str]:
    """param1 1 enables, 0 disables the checks; ArduPilot's 2 (disable the floor only) has no floor to disable."""
    if p[0] not in (0.0, 1.0):
        return DENIED, f"fence enable refused: param1 {p[0]:g} (0 disable, 1 enable)"
    f = ap.fence
    f.enabled = p[0] == 1.0
    if not f.enabled:
        f.breached = False
    ap.gcs.statustext(ml.MAV_SEVERITY_INFO, f"geofence {'enabled' if f.enabled else 'disabled'}"
                      + ("" if f.present else " (none uploaded)"))
    return ACCEPTED, ""


@tick_hook
def check_geofence(ap: Autopilot) -> None:
    """At CHECK_PERIOD_S, on a valid estimate only (a GPS loss's dead reckoning is the estimator failsafe's
    to fly): the verdict for SYS_STATUS and arming; in flight, a breach acted on once, re-armed after REARM_S
    back inside."""
    f = ap.fence
    if f.protocol.upload is not None:
        f.protocol.tick(ap.t)  # an upload's re-requests
    if ap.t < f._next_check_t:
        return
    f._next_check_t = ap.t + CHECK_PERIOD_S
    c = ap.commander
    pos = ap.state.pos_ned
    if not f.active:
        f.outside = f.breached = False
        f._inside_track.clear()
        return
    if not ap.estimator_valid or c.estimator_failsafe.gps_lost or not all(math.isfinite(x) for x in pos):
        return  # no verdict on an estimate that is none
    why = f.violation(pos)
    f.outside = bool(why)
    st = c.status
    if not (st.armed and st.flying):
        f.breached = False  # on the ground: the next flight starts inside or is refused
        f._inside_since = None
        f._inside_track.clear()
        return
    if not why:
        f._inside_track.append((ap.t, pos))
        while f._inside_track and ap.t - f._inside_track[0][0] > TRACK_S:
            del f._inside_track[0]
    if why:
        f._inside_since = None
        if not f.breached:
            f.breached = True
            f.breaches += 1
            if f.action != GF_NONE:
                what = _act(ap, f.action, why)
                if what:
                    ap.gcs.statustext(ml.MAV_SEVERITY_CRITICAL, f"geofence breached: {why}: {what}")
    elif f.breached:
        if f._inside_since is None:
            f._inside_since = ap.t
        elif ap.t - f._inside_since >= REARM_S:
            f.breached = False
            f._inside_since = None
            if f.action != GF_NONE:
                ap.gcs.statustext(ml.MAV_SEVERITY_INFO, "geofence: back inside")
