"""SIL with real processes and real UDP: MAVLink 2 signing on the ground-station link."""

from __future__ import annotations

import time

import pytest
from airframe_sets import ALL_AIRFRAMES

from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml

KEY = bytes(range(100, 132))


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_unsigned_commands_are_ignored_and_counted_signed_ones_work(tmp_path, airframe):
    key_file = tmp_path / "signing.key"
    key_file.write_text(KEY.hex() + "\n")
    with SilSession(speed="4", seed=31, airframe=airframe, signing_key_file=key_file) as (sil, gs):
        gs.wait_heartbeat()  # our GroundStation has the key: it accepts only signed frames
        gs.wait_until(lambda: "SYS_STATUS" in gs.latest
                      and gs.latest["SYS_STATUS"].onboard_control_sensors_health & ml.MAV_SYS_STATUS_PREARM_CHECK,
                      10, "a healthy vehicle")
        assert gs.latest["HEARTBEAT"]._signed and gs.vehicle_signs
        assert gs.latest["SYS_STATUS"].errors_count2 == 0

        gs.acks.clear()
        signing = gs.conn.mav.signing
        signing.sign_outgoing = False  # 100 unsigned arm commands, as a ground station without the key sends
        for i in range(100):
            gs.conn.mav.command_long_send(1, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, i % 256, 1, 0, 0, 0, 0, 0, 0)
            if i % 10 == 9:  # ten a tick or so: bursts the vehicle's UDP buffer always holds
                gs.wait_sim_time(0.02)
        signing.sign_outgoing = True
        gs.wait_until(lambda: gs.latest["SYS_STATUS"].errors_count2 >= 100, 10, "100 rejections counted")
        gs.wait_sim_time(1.5)  # time for any (wrong) ACK or arming to show
        assert gs.latest["SYS_STATUS"].errors_count2 == 100
        assert not gs.armed and not gs.acks

        signing.secret_key = bytes(32)  # signed, but with the wrong key
        gs.conn.mav.command_long_send(1, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        signing.secret_key = KEY
        deadline = time.monotonic() + 10
        while gs.latest["SYS_STATUS"].errors_count2 < 101 and time.monotonic() < deadline:
            gs.pump(0.1)
        assert gs.latest["SYS_STATUS"].errors_count2 == 101 and not gs.armed

        gs.arm()  # signed with the key: accepted
        gs.wait_until(lambda: gs.armed, 5, "armed")
        assert sil.alive()
