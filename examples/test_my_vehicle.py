"""A user's SIL tests: what `pip install trirotor-sil` gives you (the pytest plugin, its fixtures
`sil` and `ground_station`, the markers `tri_sil` and `every_airframe`).

Run them with plain pytest:        pytest examples/
on one airframe only:              pytest examples/ --tri-airframe tilt_tri_1dof
with a CI report and metrics:      pytest examples/ --junitxml=report.xml   (metrics in report.xml.metrics.json)

Every test gets its own simulator + autopilot on free ports, stopped when it ends; a failing
test keeps its tlog and figures under tri-sil-artifacts/ and prints their paths.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gcs_tools.testing import Vehicle, VehicleError

HERE = Path(__file__).parent
UP = (0.0, 0.0, -2.5)  # NED: 2.5 m above home


@pytest.mark.tri_sil(airframe="tilt_tri_2dof", seed=3)
def test_tilted_hold_keeps_position(ground_station: Vehicle) -> None:
    """Paper 000's vehicle holds a 10-degree roll without moving: position and attitude decoupled."""
    v = ground_station
    v.takeoff(2.5)
    v.goto(UP, attitude=(math.radians(10), 0.0, 0.0))
    t0 = v.t
    pos_err, att_err = v.hold(5.0, UP, (math.radians(10), 0.0, 0.0))
    assert pos_err < 0.05, f"position drifted {pos_err:.3f} m while rolled"
    assert att_err < math.radians(1.0), f"roll off by {math.degrees(att_err):.2f} deg"
    s = v.samples().between(t0, v.t)
    assert len(s.t_pos) > 50 and np.all(np.abs(s.att[:, 0] - math.radians(10)) < math.radians(1.0))
    v.land()
    assert not v.armed


@pytest.mark.tri_sil(airframe="tilt_tri_2dof")
def test_mission_tracking_error(ground_station: Vehicle) -> None:
    """A mission from a file, flown to its landing; the autopilot's own tracking error stays small."""
    v = ground_station
    v.upload_mission(HERE / "short_mission.yaml")
    v.fly_mission(timeout_s=120.0)
    assert not v.armed
    s = v.samples()
    assert len(s.t_err) > 100
    assert np.linalg.norm(s.pos_err, axis=1).max() < 0.25  # m, against the smoothed reference
    assert v.metrics()["max_att_err_rad"] < math.radians(5.0)


@pytest.mark.every_airframe()
def test_every_airframe_takes_off_and_lands(ground_station: Vehicle) -> None:
    """Each packaged airframe flies its own way: a hover hold, or circle motion where it cannot hover."""
    v = ground_station
    v.takeoff(2.5)
    v.wait(5.0)
    assert v.in_air and v.mode in ("AUTO.LOITER", "ORBIT")
    assert abs(v.position()[2] - UP[2]) < 0.5
    v.land(timeout_s=120.0)
    assert not v.armed


@pytest.mark.every_airframe(hover=False)
def test_a_vehicle_that_cannot_hover_refuses_a_hold(ground_station: Vehicle) -> None:
    v = ground_station
    v.takeoff(2.5)
    with pytest.raises(VehicleError, match="hover"):
        v.goto(UP)
    v.orbit(0.8)  # its way to fly: circle motion, here on a wider circle about where it is
    v.wait(5.0)
    assert v.in_air and v.mode == "ORBIT"


@pytest.mark.tri_sil(airframe=str(HERE / "my_tri.yaml"))
def test_my_controller_plugin_flies(ground_station: Vehicle) -> None:
    """The controller of controller_template.py, plugged in by one line of my_tri.yaml."""
    v = ground_station
    assert v.param_get("CTRL_TYPE") == 101  # the plug-in's type_id: it is the one flying
    v.takeoff(2.0)
    pos_err, att_err = v.hold(5.0, (0.0, 0.0, -2.0))
    assert pos_err < 0.1 and att_err < 0.05
    v.land()
