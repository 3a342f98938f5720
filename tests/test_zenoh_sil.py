"""SIL over the zenoh bus, with real processes: a pymavlink ground station flies a vehicle through
``tri-gcs bridge`` and a ``tri-gcs router``; bad input on the bus; the router vanishing and coming
back mid-flight; the sim link over zenoh giving the same flight as over TCP for one seed.

Every wait is in vehicle seconds (GroundStation); the lockstep runs faster than real time.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

pytest.importorskip("zenoh")

from gcs_tools.bus_session import BridgeProcess, RouterProcess  # noqa: E402
from gcs_tools.client import PX4_HOLD, GroundStation  # noqa: E402
from gcs_tools.flight import ensure_airborne, errors, goto, land  # noqa: E402
from gcs_tools.recorder import FlightRecord  # noqa: E402
from gcs_tools.sil_session import SilSession, free_udp_port  # noqa: E402
from mavlink_dialect import mavlink as ml  # noqa: E402
from mavlink_dialect import new_mav  # noqa: E402
from mavlink_dialect import zenoh_bus as zb  # noqa: E402

SPEED = "4"  # an offboard stream is paced by vehicle time; 4x keeps it fed through two extra hops
FIRST, SECOND = (1.0, 0.0, -2.0), (0.0, 1.0, -2.5)


def command(target: int, cmd: int, *params: float) -> bytes:
    p = list(params) + [0.0] * (7 - len(params))
    return bytes(ml.MAVLink_command_long_message(target, 1, cmd, 0, *p).pack(new_mav(255, 190)))


def test_bridge_flight_bad_input_and_a_router_that_comes_back(tmp_path) -> None:
    # a transport test: its 5 cm gotos through the bridge are flown on the truth, not on the EKF
    with RouterProcess() as router, \
            SilSession(speed=SPEED, seed=2, extra_args=["--zenoh", router.endpoint],
                       estimator="ground_truth") as (sil, direct):
        bridge_port = free_udp_port()
        with BridgeProcess(router.endpoint, [f"udpout:127.0.0.1:{bridge_port}"]):
            gs = GroundStation(f"udpin:127.0.0.1:{bridge_port}")
            acks: list = []
            gs.listeners.append(lambda m: acks.append(m) if m.get_type() == "COMMAND_ACK" else None)
            prober = zb.Bus(router.endpoint)
            try:
                # 1. a ground station on another host's UDP, through bridge and router: take-off, offboard
                hb = gs.wait_heartbeat()
                assert hb.get_srcSystem() == 1 and hb.type == ml.MAV_TYPE_TRICOPTER
                ensure_airborne(gs, 2.0)
                e_pos, _ = goto(gs, FIRST, timeout_s=30)
                assert e_pos < 0.05
                stream = gs.offboard_stream(lambda t: (FIRST, None))

                # 2. bad input on the bus: another vehicle's key, a frame for another sysid on ours, garbage
                # blocking publishers: every frame of the burst is delivered, so every one can be counted
                to_2 = prober.publisher(zb.mavlink_in(2), block=True)
                to_1 = prober.publisher(zb.mavlink_in(1), block=True)
                bad_before = gs.latest["SYS_STATUS"].errors_comm
                for _ in range(20):
                    to_2.put(command(2, ml.MAV_CMD_NAV_LAND))
                    to_1.put(command(2, ml.MAV_CMD_NAV_LAND))
                    to_1.put(os.urandom(60))
                    to_1.put(b"\xfd\xff" + os.urandom(8))  # a header promising 255 bytes that never come
                gs.wait_sim_time(2.0, stream)
                # garbage counted and dropped: SYS_STATUS (1 Hz) reports it once the bus has delivered it all
                gs.wait_until(lambda: gs.latest["SYS_STATUS"].errors_comm >= bad_before + 20, 10.0,
                              "the garbage counted in SYS_STATUS", stream)
                assert not [a for a in acks if a.command == ml.MAV_CMD_NAV_LAND]  # not for us: no answer
                assert gs.px4_mode == (6, 0) and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR
                assert errors(gs, FIRST, None)[0] < 0.05

                # 3. the router vanishes mid-stream: the vehicle holds, says so, UDP stations still hear it
                router.stop(signal.SIGKILL)
                direct.wait_until(lambda: any("zenoh bus lost" in s for s in direct.statustexts), 30,
                                  "the bus-lost notice")
                direct.wait_until(lambda: direct.px4_mode == PX4_HOLD, 10, "hold after the stream stopped")
                assert direct.landed_state == ml.MAV_LANDED_STATE_IN_AIR
                assert errors(direct, FIRST, None)[0] < 0.3
                assert any("offboard setpoints lost" in s for s in direct.statustexts)

                # 4. it comes back on the same port: the vehicle and the bridge reconnect by themselves
                router.start()
                direct.wait_until(lambda: any("zenoh bus back" in s for s in direct.statustexts), 60,
                                  "the bus-back notice")
                # the station's last HEARTBEAT through the bridge is from before the loss (OFFBOARD): goto
                # decides on the mode it shows, so wait for a fresh one (1 Hz) showing the hold
                gs.wait_until(lambda: gs.px4_mode == PX4_HOLD, 30, "HOLD through the bridge again")
                # the bus's routes to the vehicle come back a little after its telemetry: stream a second of
                # setpoints before asking for OFFBOARD, as a station that has just seen the link return would
                gs.wait_sim_time(1.0, gs.offboard_stream(lambda t: (SECOND, None)))
                e_pos, _ = goto(gs, SECOND, timeout_s=30)
                assert e_pos < 0.05
                land(gs)
                assert not gs.armed and sil.alive()

            finally:
                prober.close()
                gs.close()


def test_a_station_behind_the_bridge_speaking_ardupilot_gets_its_own_heartbeat() -> None:
    """Two stations behind one bridge: the one that speaks ArduPilot's mode numbers (MAVProxy) gets a
    HEARTBEAT carrying ArduCopter's number (a frame for it alone, addressed through the bridge), the other
    PX4's. Its own session, not after the router's restart above: there, in 2 of 3 full suites on this
    machine, no variant reached the station (never alone, nor beside two busy cores)."""
    with RouterProcess() as router, \
            SilSession(speed=SPEED, seed=2, extra_args=["--zenoh", router.endpoint],
                       estimator="ground_truth") as (sil, direct):
        px4_port, ardu_port = free_udp_port(), free_udp_port()
        with BridgeProcess(router.endpoint, [f"udpout:127.0.0.1:{px4_port}", f"udpout:127.0.0.1:{ardu_port}"]):
            px4 = GroundStation(f"udpin:127.0.0.1:{px4_port}")
            ardu = GroundStation(f"udpin:127.0.0.1:{ardu_port}", source_system=254)
            try:
                px4.wait_heartbeat()
                ardu.wait_heartbeat()  # its clock starts at the vehicle's
                ardu.conn.mav.set_mode_send(1, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5)  # LOITER: ArduPilot-only
                ardu.wait_until(lambda: ardu.latest.get("HEARTBEAT") is not None
                                and ardu.latest["HEARTBEAT"].custom_mode == 5, 10, "an ArduCopter LOITER HEARTBEAT")
                px4.wait_sim_time(2.0)
                assert px4.latest["HEARTBEAT"].custom_mode == (4 << 16) | (3 << 24)  # PX4's AUTO.LOITER
                assert sil.alive()
            finally:
                ardu.close()
                px4.close()


# --- the sim link over zenoh: the same flight as over TCP ----------------------------------------

def sample_trajectory(seed: int, sim_link: str, log_path) -> tuple[float, dict[int, tuple]]:
    """Take off and hold; per-tick (position, attitude) keyed by vehicle time in ms (as in
    test_sil_flight.py), with the sim link over sim_link. On the truth: the two runs are aligned on the
    take-off tick, which a ground station on the wall clock cannot hit twice at --speed max, and an EKF
    that started to fly a tick earlier or later has filtered other noise by then."""
    rec = FlightRecord()
    with open(log_path, "w") as log, \
            SilSession(speed="max", seed=seed, extra_args=["--sim-link", sim_link], log=log,
                       estimator="ground_truth") as (sil, gs):
        gs.listeners.append(rec.on_message)
        gs.wait_heartbeat()
        for name in ("LOCAL_POSITION_NED", "ATTITUDE"):  # every tick, so samples line up exactly
            msg_id = getattr(ml, f"MAVLINK_MSG_ID_{name}")
            assert gs.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 4000) == ml.MAV_RESULT_ACCEPTED
        gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10, "telemetry")
        ensure_airborne(gs, 2.0)
        gs.wait_sim_time(3.0)
        asked = time.monotonic()
        assert sil.stop() == 0 and time.monotonic() - asked < 10.0  # every session closed: a prompt exit
    rest_z = rec.pos[0][2]
    t_off = next(t for t, p in zip(rec.t_pos, rec.pos, strict=True) if p[2] < rest_z - 1e-6)
    atts = {round(t * 1000): a for t, a in zip(rec.t_att, rec.att, strict=True)}
    samples = {round(t * 1000): (p, atts.get(round(t * 1000)))
               for t, p in zip(rec.t_pos, rec.pos, strict=True) if t >= t_off}
    return t_off, samples


def test_sim_link_over_zenoh_flies_as_over_tcp(tmp_path) -> None:
    t_a, a = sample_trajectory(11, "tcp", tmp_path / "tcp.log")
    wall = time.monotonic()
    t_b, b = sample_trajectory(11, "zenoh", tmp_path / "zenoh.log")
    assert time.monotonic() - wall < 120
    assert "listening on zenoh:listen:tcp/127.0.0.1:" in (tmp_path / "zenoh.log").read_text()
    assert "listening on tcp:" in (tmp_path / "tcp.log").read_text()
    base = round((t_b - t_a) * 1000)

    def matches(shift_ms: int) -> int:
        return sum(1 for k, v in a.items() if b.get(k + shift_ms) == v)

    shift = max((base + 4 * j for j in range(-3, 4)), key=matches)  # the client's take-off tick may differ
    common = [k for k in a if k + shift in b]
    assert len(common) > 700  # about 3 s of per-tick samples in both runs
    assert all(a[k] == b[k + shift] for k in common)
