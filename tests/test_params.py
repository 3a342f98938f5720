"""Parameters, in process: coverage of the airframe, validation, live effect, the overlay file."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from airframes import available_airframes, load_airframe
from autopilot.app import Autopilot
from autopilot.control.ndob import NonlinearDisturbanceObserver, body_velocities
from autopilot.gcs.link import GcsLink
from autopilot.params.spec import MAX_NAME_LEN, ParamSpec, real32
from autopilot.types import VehicleState, Wrench


def make_ap(params_file: Path | None = None, airframe: str = "tilt_tri_2dof", **kw) -> Autopilot:
    return Autopilot(load_airframe(airframe), GcsLink([]), params_file=params_file, **kw)


def autopilot_leaves(section: dict, prefix: str = "") -> dict[str, float]:
    """Every number of an airframe's autopilot section by path ("controller.sigma1[0]"); names excluded."""
    out: dict[str, float] = {}
    for key, value in section.items():
        path = f"{prefix}{key}"
        if key == "name":
            continue
        if isinstance(value, dict):
            out.update(autopilot_leaves(value, f"{path}."))
        elif isinstance(value, list):
            out.update({f"{path}[{i}]": float(v) for i, v in enumerate(value)})
        elif isinstance(value, bool):
            out[path] = 1.0 if value else 0.0
        elif isinstance(value, int | float):
            out[path] = float(value)
    return out


@pytest.mark.parametrize("airframe", available_airframes())
def test_every_autopilot_setting_of_the_airframe_is_a_parameter(airframe):
    af = load_airframe(airframe)
    raw = yaml.safe_load(af.source.read_text())["autopilot"]
    leaves = autopilot_leaves(raw)
    store = make_ap(airframe=airframe).params.store
    by_source = {s.source: s for s in store.specs}
    missing = sorted(set(leaves) - set(by_source))
    assert not missing, f"airframe settings without a parameter: {missing}"
    for path, value in leaves.items():
        assert by_source[path].default == pytest.approx(value), path


def test_names_descriptions_and_ranges():
    store = make_ap().params.store
    names = [s.name for s in store.specs]
    assert len(names) == len(set(names))
    for s in store.specs:
        assert len(s.name) <= MAX_NAME_LEN and s.name == s.name.upper(), s.name
        assert s.description and s.minimum <= s.default <= s.maximum, s.name
    assert {"FL_SIG1_X", "FL_SIG2_YAW", "NDOB_EN", "NDOB_LAMBDA_P", "ALLOC_LOW_THR", "GUID_POS_BW",
            "COM_OF_LOSS_T", "MIS_TAKEOFF_ALT", "SYS_LOOP_HZ", "CTRL_TYPE"} <= set(names)


@pytest.mark.parametrize("name,value,why", [
    ("FL_SIG2_X", 5000.0, "outside"),
    ("FL_SIG2_X", -1.0, "outside"),
    ("FL_SIG2_X", math.nan, "finite"),
    ("FL_SIG2_X", math.inf, "finite"),
    ("FL_SIG2_X", 1e39, "outside"),  # beyond float32
    ("ALLOC_MAX_ITER", 10.5, "whole"),
    ("NDOB_EN", 2.0, "outside"),
    ("SYS_LOOP_HZ", 500.0, "read-only"),
])
def test_a_refused_set_keeps_the_value_and_says_why(name, value, why):
    ap = make_ap()
    store = ap.params.store
    before = store.value(name)
    sigma2 = ap.controller.sigma2
    outcome = store.set(name, real32(value) if math.isfinite(value) and abs(value) < 3e38 else value)
    assert not outcome.accepted and outcome.value == before and store.value(name) == before
    assert why in outcome.reason and name in outcome.reason
    assert ap.controller.sigma2 == sigma2


def test_unknown_name_is_refused():
    outcome = make_ap().params.store.set("NO_SUCH_PARAM", 1.0)
    assert not outcome.accepted and "unknown" in outcome.reason


def test_float32_values_at_the_limit_pass_and_are_stored_short():
    ap = make_ap()
    store = ap.params.store
    assert store.set("GUID_MAX_TILT", real32(1.2)).accepted  # 1.2000000477 as the wire carries it
    assert store.set("GUID_MAX_TILT", real32(0.1)).accepted
    assert store.value("GUID_MAX_TILT") == 0.1 and ap.navigator.max_tilt == 0.1


def test_sets_reach_the_live_stages():
    ap = make_ap(estimator_name="ground_truth")  # EST_POS_NOISE reaches the ground-truth estimator it runs
    store = ap.params.store
    for name, value in [("FL_SIG2_X", 10.5), ("FL_SIG1_YAW", 4.0), ("COM_OF_LOSS_T", 2.0), ("MIS_TAKEOFF_ALT", 4.0),
                        ("MPC_LAND_SPEED", 0.7), ("GUID_MAX_SPD", 1.5), ("GUID_POS_BW", 1.0), ("GUID_MAX_RATE", 0.5),
                        ("NDOB_MAX_Q", 3.0), ("ALLOC_LOW_THR", 0.2), ("ALLOC_MAX_ITER", 80), ("EST_POS_NOISE", 0.01)]:
        assert store.set(name, value).accepted, name
    assert ap.controller.sigma2[0] == 10.5 and ap.controller.sigma1[5] == 4.0
    assert ap.commander.offboard_timeout == 2.0 and ap.commander.takeoff_alt == 4.0
    assert ap.commander.land_speed == 0.7
    assert all(ax.v_max == 1.5 and ax.w == 1.0 for ax in ap.navigator.pos_ref.axes)
    assert all(ax.v_max == 0.5 for ax in ap.navigator.att_ref)
    assert ap.observer.limit[4] == 3.0
    assert ap.allocator.low_thrust == 0.2 and ap.allocator.max_iterations == 80
    assert ap.estimator.pos_noise == 0.01
    ekf = make_ap()  # the airframe's EKF: EST_POS_NOISE is kept for the ground-truth estimator, EKF2_* go to it
    assert ekf.params.store.set("EST_POS_NOISE", 0.02).accepted and not hasattr(ekf.estimator, "pos_noise")
    assert ekf.params.store.set("EKF2_NOAID_TOUT", 7.0).accepted and ekf.estimator.tuning.noaid_timeout_s == 7.0


def test_allocator_weights_rebuild_it_only_while_disarmed():
    ap = make_ap()
    store = ap.params.store
    old = ap.allocator
    assert store.set("ALLOC_LOW_THR", 0.1).accepted
    assert store.set("ALLOC_W2_C0", 4.0).accepted
    assert ap.allocator is not old and ap.allocator.low_thrust == 0.1  # rebuilt, other settings kept
    ap.commander.status.armed = True
    outcome = store.set("ALLOC_W2_C0", 2.0)
    assert not outcome.accepted and "disarmed" in outcome.reason and store.value("ALLOC_W2_C0") == 4.0


def test_controller_choice_carries_the_gains_set_for_each_controller():
    ap = make_ap()
    store = ap.params.store
    assert store.set("PID_KP_Z", 42.0).accepted  # not running: kept for later
    assert store.set("FL_SIG2_Z", 1.5).accepted
    # the PID baseline flies on the truth only: refused on the airframe's EKF, with the reason, nothing changed
    refused = store.set("CTRL_TYPE", 2)
    assert not refused.accepted and "ground-truth estimator only" in refused.reason
    assert type(ap.controller).__name__ == "FeedbackLinearization" and store.value("CTRL_TYPE") == 1
    assert store.set("EST_TYPE", 0).accepted
    assert store.set("CTRL_TYPE", 2).accepted
    assert not store.set("EST_TYPE", 2).accepted and store.value("EST_TYPE") == 0  # nor the EKF under the PID
    assert type(ap.controller).__name__ == "PaperPid" and ap.controller.kp[2] == 42.0
    assert store.set("CTRL_TYPE", 1).accepted
    assert ap.controller.sigma2[2] == 1.5
    refused = store.set("CTRL_TYPE", 7)
    assert not refused.accepted and store.value("CTRL_TYPE") == 1


def test_changing_an_observer_gain_in_flight_keeps_the_estimate():
    af = load_airframe("tilt_tri_2dof")
    obs = NonlinearDisturbanceObserver(af, dict(af.autopilot.observer))
    state = VehicleState(0.0, (0.0, 0.0, -2.0), (0.3, -0.2, 0.1), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                         (0.05, 0.02, -0.01), False)
    push = Wrench(0.0, 0.0, -af.vehicle.mass_kg * af.vehicle.gravity_mps2 + 2.0, 0.1, 0.0, 0.0)
    for k in range(50):
        obs.update(k * 0.004, state._replace(t=k * 0.004), push)
    before = obs.estimate
    assert abs(before[2]) > 0.1  # it has learnt something
    obs.set_gain(2, 5.0, state)
    nu = body_velocities(state)
    assert obs._z[2] + 5.0 * nu[2] == pytest.approx(before[2], abs=1e-12)


def test_overlay_round_trip(tmp_path):
    path = tmp_path / "tilt.params.yaml"
    ap = make_ap(path)
    assert ap.params.store.set("FL_SIG2_X", real32(10.1)).accepted
    assert ap.params.store.set("GUID_MAX_TILT", real32(0.45)).accepted
    assert yaml.safe_load(path.read_text()) == {"FL_SIG2_X": 10.1, "GUID_MAX_TILT": 0.45}
    again = make_ap(path)
    assert again.params.store.value("FL_SIG2_X") == 10.1 and again.controller.sigma2[0] == 10.1
    assert again.navigator.max_tilt == 0.45
    assert again.params.store.set("FL_SIG2_X", 12.0).accepted  # back to the airframe's value: dropped
    assert yaml.safe_load(path.read_text()) == {"GUID_MAX_TILT": 0.45}


def test_bad_overlay_entries_are_warned_about_and_ignored(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text("FL_SIG2_X: 5000\nNO_SUCH: 1\nGUID_MAX_SPD: fast\nNDOB_EN: .nan\nMPC_LAND_SPEED: 0.7\n"
                    "SYS_LOOP_HZ: 500\n")
    ap = make_ap(path)
    err = capsys.readouterr().err
    for name in ("FL_SIG2_X", "NO_SUCH", "GUID_MAX_SPD", "NDOB_EN", "SYS_LOOP_HZ"):
        assert name in err, name
    assert ap.commander.land_speed == 0.7 and ap.controller.sigma2[0] == 12.0 and ap.observer.enabled


@pytest.mark.parametrize("text", ["FL_SIG2_X: [1, 2\n", "- just\n- a list\n", "\x00\xff binary"])
def test_a_broken_overlay_file_never_stops_the_autopilot(tmp_path, capsys, text):
    path = tmp_path / "p.yaml"
    path.write_bytes(text.encode("latin-1"))
    ap = make_ap(path)
    assert "ignored" in capsys.readouterr().err
    assert ap.params.store.changed() == {}


def test_a_command_line_flag_beats_the_overlay(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text("NDOB_EN: 0\nCTRL_TYPE: 2\n")
    ap = make_ap(path, observer_enabled=True, controller_name="feedback_linearization")
    assert ap.observer.enabled and type(ap.controller).__name__ == "FeedbackLinearization"
    assert "command line" in capsys.readouterr().err
    assert not make_ap(path).observer.enabled  # without the flags the overlay decides


def test_spec_rejects_bad_definitions():
    with pytest.raises(ValueError):
        ParamSpec("MUCH_TOO_LONG_A_NAME", 1.0, 0.0, 2.0, "x", None)
    with pytest.raises(ValueError):
        ParamSpec("OK", 3.0, 0.0, 2.0, "x", None)


def test_an_overlay_beside_the_airframe_is_not_an_airframe(tmp_path, monkeypatch):
    from airframes import schema

    (tmp_path / "x.yaml").write_text("name: x\n")
    (tmp_path / "x.params.yaml").write_text("FL_SIG2_X: 10\n")
    monkeypatch.setattr(schema, "AIRFRAME_DIR", tmp_path)
    assert schema.available_airframes() == ["x"]
