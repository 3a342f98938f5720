"""The benchmarks' in-process flight (benchmarks/inprocess_flight.py: the simulator's vehicle and frames
and the whole Autopilot in one process) flies every airframe: what bench_control times is a vehicle
holding 3 m (or circling at 3 m), not one that fell or never took off."""

from __future__ import annotations

import pytest
from airframe_sets import ALL_AIRFRAMES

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
