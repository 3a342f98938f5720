"""The benchmarks' in-process flight (benchmarks/inprocess_flight.py: the simulator's vehicle and frames
and the whole Autopilot in one process) flies every airframe: what bench_control times is a vehicle
holding 3 m (or circling at 3 m), not one that fell or never took off. And it lands: the EKF stops where
the vehicle did (the accelerometer sees the touchdown), so no barometer is refused on the ground."""

from __future__ import annotations

import pytest
from airframe_sets import ALL_AIRFRAMES
from frame_capture import FrameCapture

from autopilot.modes import FlightMode
from benchmarks.inprocess_flight import InProcessFlight


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_every_airframe_takes_off_and_holds_in_one_process(airframe):
    flight = InProcessFlight(airframe)
    flight.airborne(altitude_m=3.0, settle_s=15.0)
    status = flight.ap.commander.status
    expected = FlightMode.AUTO_LOITER if flight.airframe.capabilities.hover else FlightMode.ORBIT
    assert status.armed and status.flying and status.mode == expected
    truth = flight.vehicle.snapshot()
    assert abs(truth.p_ned[2] + 3.0) < 0.15, truth.p_ned
    if flight.airframe.capabilities.hover:
        assert abs(truth.p_ned[0]) < 0.3 and abs(truth.p_ned[1]) < 0.3, truth.p_ned  # over the take-off point


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_every_airframe_lands_with_the_estimate_on_the_ground(airframe):
    flight = InProcessFlight(airframe)
    flight.airborne(altitude_m=3.0, settle_s=8.0)
    station = FrameCapture()
    flight.ap.gcs.transports.append(station)  # what a ground station would be told
    assert flight.ap.commander.land(flight.ap.t)[0] == 0
    worst_z = 0.0
    for _ in range(round(90.0 / 0.004)):
        flight.period()
        if flight.vehicle.ground.on_ground:
            worst_z = max(worst_z, abs(flight.ap.state.pos_ned[2] - flight.vehicle.body.pz))
        if not flight.ap.commander.status.armed:
            break
    assert not flight.ap.commander.status.armed
    flight.run(3.0)  # on the ground, disarmed
    said = station.texts()
    assert any("landed" in s for s in said), said
    assert not [s for s in said if "rejected" in s], said
    assert worst_z < 0.15  # the estimate's height on the ground: GPS-aided, within its accuracy
