"""MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (autopilot/reboot.py): QGC's "Reboot Vehicle", MAVProxy's `reboot`, MAVSDK's
action.reboot() were answered UNSUPPORTED, and a terminated flight could only be cleared by a new tri-sil.
In process: the command's answers and what a reboot keeps; in SIL (real processes and UDP, every airframe): the
reboot between two periods, with the parameters, mission, geofence and rally points kept and the rest started
again."""

from __future__ import annotations

import gc
import math
import weakref

import pytest
from airframe_sets import ALL_AIRFRAMES, HOVER_AIRFRAMES
from test_gcs_services import Bench, ack_result, of

from autopilot.app import Autopilot
from autopilot.gcs.link import GcsLink
from autopilot.main import Runner
from autopilot.mission.fence import parse_fence_item
from autopilot.mission.items import WireItem
from autopilot.mission.rally import parse_rally_item
from autopilot.reboot import rebooted
from gcs_tools import mission_client
from gcs_tools.mission_file import PlanItem
from gcs_tools.params_client import param_get, param_set
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

REBOOT = ml.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN
ARM = ml.MAV_CMD_COMPONENT_ARM_DISARM
HOME = (47.397742, 8.545594, 0.0)
NAN = math.nan
FENCE = [PlanItem(ml.MAV_FRAME_GLOBAL, ml.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, (40.0, 0.0, 0.0, 0.0),
                  HOME[0], HOME[1], 0.0)]
MISSION = [PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ml.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, NAN), 0, 0, 3.0),
           PlanItem(ml.MAV_FRAME_LOCAL_NED, ml.MAV_CMD_NAV_WAYPOINT, (0.0, 0.0, 0.0, NAN), 2.0, 0.0, -3.0)]


def test_reboot_answers_and_refusals():
    """param1 1 reboots, disarmed only; 0 is nothing for the autopilot; shutdown and the bootloader are refused
    with the reason; anything else is refused."""
    b = Bench()
    b.tick(10)
    assert ack_result(b.command(ARM, 1), ARM) == ml.MAV_RESULT_ACCEPTED
    msgs = b.command(REBOOT, 1, 1, 1, 1)  # MAVSDK's: the autopilot, an onboard computer, a camera, a gimbal
    assert ack_result(msgs, REBOOT) == ml.MAV_RESULT_DENIED and not b.ap.reboot_requested
    assert any("disarm first" in m.text for m in of(msgs, "STATUSTEXT"))
    assert ack_result(b.command(ARM, 0), ARM) == ml.MAV_RESULT_ACCEPTED
    for what, result, reason in ((2, ml.MAV_RESULT_UNSUPPORTED, "shutdown"),
                                 (3, ml.MAV_RESULT_UNSUPPORTED, "bootloader"),
                                 (7, ml.MAV_RESULT_DENIED, "param1"), (NAN, ml.MAV_RESULT_DENIED, "NaN")):
        msgs = b.command(REBOOT, what)
        assert ack_result(msgs, REBOOT) == result and not b.ap.reboot_requested, what
        assert any(reason in m.text for m in of(msgs, "STATUSTEXT")), what
    assert ack_result(b.command(REBOOT, 0), REBOOT) == ml.MAV_RESULT_ACCEPTED and not b.ap.reboot_requested
    msgs = b.command(REBOOT, 1)
    assert ack_result(msgs, REBOOT) == ml.MAV_RESULT_ACCEPTED and b.ap.reboot_requested
    assert any("rebooting" in m.text for m in of(msgs, "STATUSTEXT"))


def test_a_reboot_keeps_the_flash_and_the_stations_and_starts_the_rest_again(tmp_path):
    """What PX4 and ArduPilot keep in flash is kept (the parameters through their file, the mission, the
    geofence, the rally points); what the stations told the link is kept (their mode numbers, their stream
    rates); the rest is a new autopilot."""
    params_file = tmp_path / "params.yaml"
    b = Bench(params_file=params_file)
    b.tick(10)
    old = b.ap
    assert old.params.store.set("MIS_TAKEOFF_ALT", 4.5).accepted
    mission = [wire(item, seq) for seq, item in enumerate(MISSION)]
    old.mission.store.replace(mission, [old.mission.validate(w) for w in mission])
    old.mission.store.advance()  # the take-off flown: at the waypoint, started
    assert old.mission.store.current == 1 and old.mission.store.started
    fence = [wire(item, seq) for seq, item in enumerate(FENCE)]
    old.fence.store.replace(fence, [parse_fence_item(w, old.home) for w in fence])
    rally = [WireItem(0, ml.MAV_FRAME_GLOBAL, ml.MAV_CMD_NAV_RALLY_POINT, 1, (0.0, 0.0, 0.0, 0.0), HOME[0] + 1e-5,
                      HOME[1], 10.0)]
    old.rally.store.replace(rally, [parse_rally_item(w, old.home) for w in rally])
    b.send(ml.MAVLink_request_data_stream_message(1, 1, ml.MAV_DATA_STREAM_ALL, 4, 1))  # MAVProxy, DroneKit
    b.tick()
    old.telemetry.set_interval("ATTITUDE", 500_000)
    old.terminated = True
    probe = b.rx.parse_buffer(ml.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(b.gcs))[0]  # from that station
    assert old.mode_styles.speaks_ardupilot(probe)

    def build() -> Autopilot:
        return Autopilot(old.airframe, GcsLink([b.t]), params_file=params_file, estimator_name="ground_truth")

    old.sim_outbox.append(ml.MAVLink_tri_sim_fault_message(1, 1, 0, 0, 0.0, 0))  # queued in the reboot's period
    new = rebooted(old, build)
    assert new.sim_outbox == old.sim_outbox and not new.commander.status.armed
    assert new.params.store.value("MIS_TAKEOFF_ALT") == pytest.approx(4.5)
    assert new.mission.store.items == mission and new.mission.store.current == 0 and not new.mission.store.started
    assert new.fence.store.items == fence and new.fence.present
    assert new.rally.store.items == rally and new.rally.store.steps == old.rally.store.steps
    assert new.mode_styles.speaks_ardupilot(probe) and new.telemetry is old.telemetry


def test_the_runner_reboots_between_periods_frees_the_old_autopilot_and_never_disarms():
    """tri-autopilot's loop (Runner) does the reboot after the period that accepted it: an arm accepted later in
    that period cancels it; otherwise a new autopilot flies on, a terminated flight arms again, and the old one is
    freed (it was frozen with start-up's objects: only refreeze lets it go)."""
    b = Bench()
    b.tick(10)
    airframe = b.ap.airframe

    def build() -> Autopilot:
        return Autopilot(airframe, GcsLink([b.t]), estimator_name="ground_truth")

    runner = Runner(b.ap, None, quiet=True, rebuild=build)  # type: ignore[arg-type]  (no simulator: ticked by hand)
    gc.freeze()  # as the loop froze start-up's objects
    try:
        b.send(ml.MAVLink_command_long_message(1, 1, REBOOT, 0, 1, 0, 0, 0, 0, 0, 0))
        b.send(ml.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0))
        msgs = b.tick()
        assert [a.result for a in of(msgs, "COMMAND_ACK")] == [ml.MAV_RESULT_ACCEPTED] * 2
        runner._reboot_if_asked()
        assert runner.ap is b.ap and b.ap.commander.status.armed and not b.ap.reboot_requested
        assert any("reboot cancelled" in m.text for m in of(b.tick(), "STATUSTEXT"))

        assert ack_result(b.command(ARM, 0), ARM) == ml.MAV_RESULT_ACCEPTED
        assert ack_result(b.command(ml.MAV_CMD_DO_FLIGHTTERMINATION, 1), ml.MAV_CMD_DO_FLIGHTTERMINATION) == \
            ml.MAV_RESULT_ACCEPTED
        assert ack_result(b.command(ARM, 1), ARM) == ml.MAV_RESULT_DENIED  # terminated
        assert ack_result(b.command(REBOOT, 1), REBOOT) == ml.MAV_RESULT_ACCEPTED
        # (a compiled Autopilot takes no weak reference: its counters, a Counter only it holds, stand for it)
        old = weakref.ref(b.ap.counters)
        b.ap = None  # type: ignore[assignment]  (the runner holds it alone, as tri-autopilot's loop does)
        runner._reboot_if_asked()
        assert old() is None  # freed
        b.ap = runner.ap
        gear = airframe.vehicle.gear_height_m
        b.ap.on_sim_message(ml.MAVLink_tri_local_truth_message(0, 0.0, 0.0, -gear, 0.0, 0.0, 0.0, 1,
                                                               [1.0, 0.0, 0.0, 0.0]))
        b.tick(10)
        assert ack_result(b.command(ARM, 1), ARM) == ml.MAV_RESULT_ACCEPTED  # the termination went with it
    finally:
        gc.unfreeze()


def wire(item: PlanItem, seq: int) -> WireItem:
    return WireItem(seq, item.frame, item.command, 1, item.params, item.x, item.y, item.z)


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_reboot_in_sil_keeps_parameters_mission_and_geofence_and_clears_a_termination(tmp_path, airframe):
    """Between two periods of a running SIL, as a ground station asks for it: refused armed, accepted disarmed;
    after it the estimator starts again (arming waits for it), a terminated flight arms again, the parameter
    set before it, the geofence and (where the vehicle flies missions) the mission are still there."""
    params = ["--params-file", str(tmp_path / "params.yaml")]
    with SilSession(speed="max", seed=61, airframe=airframe, extra_args=params) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "SYS_STATUS" in gs.latest, 10.0, "telemetry")
        hovers = airframe in HOVER_AIRFRAMES  # (the vehicle that cannot hover flies no waypoints)
        mission_client.upload(gs, FENCE, mission_type=ml.MAV_MISSION_TYPE_FENCE)
        if hovers:
            mission_client.upload(gs, MISSION)
        assert param_set(gs, "MIS_TAKEOFF_ALT", 4.5) == pytest.approx(4.5)
        gs.arm()
        gs.statustexts.clear()
        assert gs.command(REBOOT, 1) == ml.MAV_RESULT_DENIED
        assert any("disarm first" in s for s in gs.statustexts)
        gs.disarm()
        assert gs.command(ml.MAV_CMD_DO_FLIGHTTERMINATION, 1) == ml.MAV_RESULT_ACCEPTED
        assert gs.command(ARM, 1) == ml.MAV_RESULT_DENIED  # terminated: until a reboot
        assert gs.command(REBOOT, 0) == ml.MAV_RESULT_ACCEPTED  # nothing for the autopilot
        assert gs.command(ARM, 1) == ml.MAV_RESULT_DENIED

        gs.statustexts.clear()
        assert gs.command(REBOOT, 1) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: any("autopilot rebooted" in s for s in gs.statustexts), 2.0, "the reboot")
        t_reboot = gs.t
        # the estimator starts again: SYS_STATUS says not ready to arm until it has aligned and settled
        gs.wait_until(lambda: not gs.ready_to_arm, 2.0, "the pre-arm checks failing while the estimator starts")
        gs.wait_until(lambda: gs.ready_to_arm, 30.0, "the estimator ready again")
        assert gs.t - t_reboot >= 1.0  # at least its stationary alignment (EkfTuning.align_s): ~5 s measured
        gs.arm()  # the termination is gone
        gs.wait_until(lambda: gs.armed, 2.0, "armed after the reboot")
        gs.disarm()
        assert param_get(gs, "MIS_TAKEOFF_ALT") == pytest.approx(4.5)
        assert len(mission_client.download(gs, ml.MAV_MISSION_TYPE_FENCE)) == len(FENCE)
        if hovers:
            assert [i.command for i in mission_client.download(gs)] == [i.command for i in MISSION]
        assert sil.alive()

