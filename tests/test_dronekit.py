"""Acceptance with a real third-party client: DroneKit-Python (PyPI's dronekit2, the maintained fork of
dronekit 2.9; the same ``dronekit`` API), flown as its own examples fly ArduCopter SITL.

``connect(wait_ready=True)`` then arm_and_takeoff (wait for ``is_armable``, GUIDED, one arm request,
``simple_takeoff``, wait for the altitude), ``simple_goto``, a mission (``commands``) flown in AUTO, RTL.
What it needs from the vehicle and did not get (it could not connect at all): a HEARTBEAT mode number in
ArduCopter's table, which the vehicle sends a station once it asked for streams the ArduPilot way
(REQUEST_DATA_STREAM, as DroneKit does on connecting); ArduPilot's mission numbering (home as item 0, which
DroneKit asks for even of an empty mission) and MISSION_REQUEST for its uploads;
EKF_STATUS_REPORT's predicted-position flag (``is_armable``), set only while the estimate passes the arming
checks; VFR_HUD (``groundspeed``); RC_CHANNELS (``channels``, an override read back). A PX4-speaking station
on the same vehicle (the session's pymavlink one, which also keeps every wait in vehicle seconds) goes on
getting PX4's numbers and ESTIMATOR_STATUS.

One airframe: DroneKit's messages and the vehicle's answers are the same on every airframe (every hovering
airframe flies ArduPilot's GUIDED sequence in tests/test_guided_ardupilot.py, and the vehicle that cannot
hover answers DroneKit's take-off with its circle, tests/test_sil_circle.py).
"""

from __future__ import annotations

import math

import dronekit  # a dev dependency, like MAVProxy: a missing install must fail, not skip
from airframe_sets import HOVER_AIRFRAMES
from dronekit import Command, LocationGlobalRelative, VehicleMode
from pymavlink import mavutil

from autopilot.gcs.estimator_telemetry import EKF_GPS_GLITCHING, EKF_UNINITIALIZED, ekf_report_of
from gcs_tools.client import PX4_HOLD
from gcs_tools.sil_session import SilSession, free_udp_port
from mavlink_dialect import mavlink as ml

AIRFRAME = HOVER_AIRFRAMES[0]
# DroneKit is one Python thread reading every frame: the default 50 Hz streams at --speed 2 are more than it
# needs (what a DroneKit script reads: the vehicle's state a few times a second)
GCS_RATES = {"ATTITUDE": 10, "ATTITUDE_QUATERNION": 2, "LOCAL_POSITION_NED": 20, "SERVO_OUTPUT_RAW": 2,
             "TRI_ACTUATOR_STATE": 2, "TRI_ALLOCATION_STATUS": 2, "TRI_DISTURBANCE_ESTIMATE": 2,
             "TRI_CONTROLLER_STATUS": 2}


def _estimator_status(flags: int, ratio: float = 0.25) -> object:
    return ml.MAVLink_estimator_status_message(0, flags, ratio, ratio, ratio, ratio, ratio, 0.0, 0.1, 0.2)


def test_ekf_status_report_is_arducopters_reading_of_the_estimator_status():
    good = (ml.ESTIMATOR_ATTITUDE | ml.ESTIMATOR_VELOCITY_HORIZ | ml.ESTIMATOR_VELOCITY_VERT
            | ml.ESTIMATOR_POS_HORIZ_REL | ml.ESTIMATOR_POS_HORIZ_ABS | ml.ESTIMATOR_POS_VERT_ABS
            | ml.ESTIMATOR_PRED_POS_HORIZ_REL | ml.ESTIMATOR_PRED_POS_HORIZ_ABS)
    report = ekf_report_of(_estimator_status(good), True)
    assert report.flags == good  # bits 0-9 are the same flags in both enums
    # the test ratios |innovation| / (gate sigma) as they are: ArduPilot's EKF3 reports the same (the roots of
    # its squared ratios), so 0.25 is "good" as the ground stations colour it (a warning from 0.5)
    assert report.velocity_variance == report.pos_horiz_variance == 0.25
    # the predicted position is ArduPilot's EKF pre-arm: not while the arming checks refuse the estimate
    unready = ekf_report_of(_estimator_status(good), False)
    assert unready.flags == good & ~(ml.ESTIMATOR_PRED_POS_HORIZ_REL | ml.ESTIMATOR_PRED_POS_HORIZ_ABS)
    # above bit 9 the enums differ: GPS_GLITCH (1024) is ArduPilot's GPS_GLITCHING, 1024 there is UNINITIALIZED
    glitch = ekf_report_of(_estimator_status(ml.ESTIMATOR_ATTITUDE | ml.ESTIMATOR_GPS_GLITCH), True)
    assert glitch.flags == ml.ESTIMATOR_ATTITUDE | EKF_GPS_GLITCHING
    assert ekf_report_of(_estimator_status(0), True).flags == EKF_UNINITIALIZED


def test_dronekit_connects_arms_takes_off_goes_to_a_location_and_returns():
    dk_port = free_udp_port()
    extra = ["--mavlink", f"udpout:127.0.0.1:{dk_port}"]
    with SilSession(speed="2", seed=23, airframe=AIRFRAME, extra_args=extra) as (sil, gs):
        gs.wait_heartbeat()
        for name, hz in GCS_RATES.items():
            msg_id = getattr(ml, f"MAVLINK_MSG_ID_{name}")
            assert gs.command(ml.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz) == ml.MAV_RESULT_ACCEPTED
        px4_station: dict[str, list] = {"heartbeat_modes": [], "estimator_status": [], "ekf_status_report": []}

        def watch(m) -> None:
            kind = m.get_type()
            if kind == "HEARTBEAT" and m.get_srcSystem() == 1:
                px4_station["heartbeat_modes"].append(int(m.custom_mode))
            elif kind == "ESTIMATOR_STATUS":
                px4_station["estimator_status"].append(m)
            elif kind == "EKF_STATUS_REPORT":
                px4_station["ekf_status_report"].append(m)

        gs.listeners.append(watch)
        # it connects (it could not: every HEARTBEAT raised in DroneKit, and wait_ready timed out)
        vehicle = dronekit.connect(f"udpin:127.0.0.1:{dk_port}", wait_ready=True, timeout=60)
        try:
            # the parameters, the GPS, the mode by ArduCopter's name, the attitude: wait_ready's attributes
            assert vehicle.mode.name == "LOITER"  # PX4's Hold, the vehicle's idle mode, is ArduCopter's LOITER
            assert len(vehicle.parameters.keys()) > 50 and vehicle.gps_0.fix_type >= 3
            # RC_CHANNELS: DroneKit's channel-override example reads its override back, then gives it back
            vehicle.channels.overrides = {"1": 1600, "2": 1450}
            gs.wait_until(lambda: (vehicle.channels["1"], vehicle.channels["2"], vehicle.channels["3"])
                          == (1600, 1450, 1500), 5.0, "the override read back from RC_CHANNELS")
            vehicle.channels.overrides = {}
            gs.wait_until(lambda: vehicle.channels["1"] == 65535, 5.0, "no channels once it is given back")
            # a mission as DroneKit's mission_basic example writes it: download (home is item 0, as ArduPilot's),
            # clear (home kept), add, upload (DroneKit answers MISSION_REQUEST only), download again
            gs.wait_until(lambda: vehicle.home_location is not None, 5.0, "HOME_POSITION")
            home = vehicle.home_location
            cmds = vehicle.commands
            cmds.download()
            cmds.wait_ready(timeout=20)
            assert len(cmds) == 0
            cmds.clear()
            rel = mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
            cmds.add(Command(0, 0, 0, rel, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 4.0))
            north_east = (home.lat + 6.0 / 111_320.0,  # 6 m north, 3 m east
                          home.lon + 3.0 / (111_320.0 * math.cos(math.radians(home.lat))))
            cmds.add(Command(0, 0, 0, rel, mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0, *north_east, 4.0))
            cmds.upload(timeout=20)
            cmds.download()
            cmds.wait_ready(timeout=20)
            assert [c.command for c in cmds] == [mavutil.mavlink.MAV_CMD_NAV_TAKEOFF,
                                                 mavutil.mavlink.MAV_CMD_NAV_WAYPOINT]
            # is_armable (an arming-ready estimate and a 3D fix); then one arm request is enough
            gs.wait_until(lambda: vehicle.is_armable, 60.0, "DroneKit's is_armable")
            vehicle.mode = VehicleMode("GUIDED")
            gs.wait_until(lambda: vehicle.mode.name == "GUIDED", 10.0, "GUIDED as DroneKit names it")
            vehicle.armed = True
            gs.wait_until(lambda: vehicle.armed, 10.0, "armed (one request)")
            vehicle.simple_takeoff(4.0)
            gs.wait_until(lambda: vehicle.location.global_relative_frame.alt >= 4.0 * 0.95, 20.0, "4 m")
            assert vehicle.mode.name == "GUIDED"
            assert 20 < gs.latest["VFR_HUD"].throttle < 90  # hovering: the motors' mean command, in percent

            # VFR_HUD: DroneKit's groundspeed and the HUD's altitude and heading, against the PX4 station's view
            vehicle.airspeed = 2.0  # DO_CHANGE_SPEED, as DroneKit sends it
            here = vehicle.location.global_frame
            target = LocationGlobalRelative(here.lat + 6.0 / 111_320.0, here.lon, 4.0)
            vehicle.simple_goto(target)
            fastest = [0.0]

            def moving() -> None:
                if vehicle.groundspeed is not None:
                    fastest[0] = max(fastest[0], vehicle.groundspeed)

            gs.wait_until(lambda: abs(gs.position()[0] - 6.0) < 0.2 and vehicle.groundspeed is not None
                          and vehicle.groundspeed < 0.1, 25.0, "the location 6 m north", moving)
            assert 1.5 < fastest[0] < 2.3  # the speed it was given, read from VFR_HUD
            assert abs(vehicle.location.global_relative_frame.alt - 4.0) < 0.2
            assert vehicle.heading in (359, 0, 1)  # flew north nose first

            # AUTO from the air: the take-off item passes (in the air), the waypoint 3 m east is flown
            vehicle.mode = VehicleMode("AUTO")
            gs.wait_until(lambda: math.dist(gs.position()[:2], (6.0, 3.0)) < 0.2 and vehicle.commands.next == 2,
                          25.0, "the mission's waypoint")
            vehicle.mode = VehicleMode("RTL")
            gs.wait_until(lambda: not vehicle.armed, 40.0, "RTL's landing and disarm")
            assert math.hypot(*gs.position()[:2]) < 0.3
            assert vehicle.mode.name == "RTL"

            # vehicle.reboot() (it was UNSUPPORTED): the autopilot starts again, DroneKit keeps reading ArduPilot's
            # numbers (the station's style is kept) and is_armable comes back once the estimator has settled
            gs.statustexts.clear()
            vehicle.reboot()
            gs.wait_until(lambda: any("autopilot rebooted" in s for s in gs.statustexts), 3.0, "the reboot")
            gs.wait_until(lambda: not vehicle.is_armable, 3.0, "is_armable False while the estimator starts")
            gs.wait_until(lambda: vehicle.is_armable, 30.0, "is_armable after the reboot")
            # the start-up mode (Hold), by ArduCopter's name: DroneKit raised on PX4's numbers, and its mode would
            # have stayed RTL
            gs.wait_until(lambda: vehicle.mode.name == "LOITER", 3.0, "LOITER after the reboot")
        finally:
            vehicle.close()
        # the PX4-speaking station was never switched: PX4's numbers, ESTIMATOR_STATUS, no EKF_STATUS_REPORT
        modes = px4_station["heartbeat_modes"]
        assert modes and all(m >= 65536 for m in modes) and PX4_HOLD[0] in {(m >> 16) & 0xFF for m in modes}
        assert px4_station["estimator_status"] and not px4_station["ekf_status_report"]
        assert sil.alive()
