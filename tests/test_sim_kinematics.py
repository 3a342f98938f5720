"""The simulator's first-principles rotor wrench against independent computations.

* a direct transcription of eq. (23) of paper 000 (ERRATA: eq. 23 is correct; F_i = 2 k_f w_i^2);
* numpy / scipy: thrust directions from scipy's Rotation composition, moments by np.cross.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from airframes import load_airframe
from airframes.schema import parse_airframe
from simulator.rotor_kinematics import RotorKinematics, rodrigues, thrust_direction

AF = load_airframe("tilt_tri_2dof")
KIN = RotorKinematics(AF)
L_ARM = 0.413
HALF_PI = math.pi / 2

speeds = st.lists(st.floats(0.0, AF.motor.max_speed_rad_s), min_size=3, max_size=3)
tilts = st.lists(st.floats(-HALF_PI, HALF_PI), min_size=3, max_size=3)


def eq23(f: list[float], a: list[float], b: list[float], l: float = L_ARM) -> list[float]:
    """Eq. (23) of paper 000, transcribed term by term."""
    s, c = math.sin, math.cos
    r3 = math.sqrt(3.0)
    f1, f2, f3 = f
    a1, a2, a3 = a
    b1, b2, b3 = b
    return [
        f1 * s(a1) * c(b1)
        - r3 / 2 * f2 * s(b2)
        - 0.5 * f2 * s(a2) * c(b2)
        + r3 / 2 * f3 * s(b3)
        - 0.5 * f3 * s(a3) * c(b3),
        f1 * s(b1) - 0.5 * f2 * s(b2) + r3 / 2 * f2 * s(a2) * c(b2) - 0.5 * f3 * s(b3) - r3 / 2 * f3 * s(a3) * c(b3),
        -f1 * c(a1) * c(b1) - f2 * c(a2) * c(b2) - f3 * c(a3) * c(b3),
        -r3 / 2 * f2 * l * c(a2) * c(b2) + r3 / 2 * f3 * l * c(a3) * c(b3),
        f1 * l * c(a1) * c(b1) - 0.5 * f2 * l * c(a2) * c(b2) - 0.5 * f3 * l * c(a3) * c(b3),
        f1 * l * s(b1) + f2 * l * s(b2) + f3 * l * s(b3),
    ]


def test_arm1_zero_tilt_thrusts_up() -> None:
    w = 900.0
    wrench, thrusts = KIN.wrench([w, 0.0, 0.0], [[0.0, 0.0]] * 3)
    f = 2 * AF.motor.thrust_coefficient * w**2
    assert thrusts == pytest.approx((f, 0.0, 0.0))
    # up, and a nose-up moment l F from the front arm; the coaxial pair's drag torques cancel
    assert wrench == pytest.approx((0.0, 0.0, -f, 0.0, L_ARM * f, 0.0), abs=1e-12)


def test_full_speed_pair_gives_ten_newtons() -> None:
    assert KIN.arm_thrust(0, AF.motor.max_speed_rad_s) == pytest.approx(10.0, rel=1e-4)


@settings(max_examples=300, deadline=None)
@given(speeds, tilts, tilts)
def test_wrench_matches_paper_eq23(w: list[float], alpha: list[float], beta: list[float]) -> None:
    angles = [[alpha[i], beta[i]] for i in range(3)]
    wrench, thrusts = KIN.wrench(w, angles)
    assert thrusts == pytest.approx([2 * AF.motor.thrust_coefficient * x * x for x in w], rel=1e-12)
    expected = eq23(list(thrusts), alpha, beta)
    # the airframe's axes are given to 7 digits (0.8660254), hence 1e-6 of the largest term
    scale = max(1.0, max(thrusts))
    assert wrench == pytest.approx(expected, abs=1e-6 * scale)


@settings(max_examples=200, deadline=None)
@given(speeds, tilts, tilts)
def test_flat_hot_path_equals_generic_chain(w: list[float], alpha: list[float], beta: list[float]) -> None:
    angles = [[alpha[i], beta[i]] for i in range(3)]
    flat = [x for pair in angles for x in pair]
    thrusts_out = [0.0] * 3
    fast = KIN.wrench_flat(w, flat, thrusts_out)
    ref, thrusts = KIN.wrench(w, angles)
    assert fast == pytest.approx(ref, rel=1e-12, abs=1e-12)
    assert tuple(thrusts_out) == pytest.approx(thrusts, rel=1e-15)


def _numpy_wrench(airframe, w, angles):  # type: ignore[no-untyped-def]
    """Independent: scipy rotations of the joint chain, np.cross for the moments."""
    kf, kt = airframe.motor.thrust_coefficient, airframe.motor.drag_coefficient
    force = np.zeros(3)
    moment = np.zeros(3)
    for rotor, speed, ang in zip(airframe.rotors, w, angles, strict=True):
        rot = Rotation.identity()
        for joint, theta in zip(rotor.tilt_joints, ang, strict=True):
            rot = rot * Rotation.from_rotvec(theta * np.asarray(joint.axis_frd))
        d = rot.apply(np.asarray(rotor.thrust_axis_frd))
        f_i = len(rotor.propellers) * kf * speed**2 * d
        drag = -sum(rotor.propellers) * kt * speed**2 * d
        force += f_i
        moment += np.cross(np.asarray(rotor.position_frd_m), f_i) + drag
    return np.concatenate([force, moment])


@settings(max_examples=200, deadline=None)
@given(speeds, tilts, tilts)
def test_moment_is_r_cross_f_numpy(w: list[float], alpha: list[float], beta: list[float]) -> None:
    angles = [[alpha[i], beta[i]] for i in range(3)]
    wrench, _ = KIN.wrench(w, angles)
    np.testing.assert_allclose(wrench, _numpy_wrench(AF, w, angles), rtol=1e-10, atol=1e-10)


def _single_prop_airframe():  # type: ignore[no-untyped-def]
    """The paper airframe with one propeller per arm, spinning +1, -1, +1, and no drag torque cancel."""
    raw = yaml.safe_load(AF.source.read_text())
    raw = copy.deepcopy(raw)
    for r, spin in zip(raw["rotors"], (1, -1, 1), strict=True):
        r["propellers"] = [spin]
    return parse_airframe(raw, AF.source)


@settings(max_examples=100, deadline=None)
@given(speeds, tilts, tilts)
def test_drag_torque_of_unpaired_propellers(w: list[float], alpha: list[float], beta: list[float]) -> None:
    af = _single_prop_airframe()
    kin = RotorKinematics(af)
    angles = [[alpha[i], beta[i]] for i in range(3)]
    wrench, _ = kin.wrench(w, angles)
    np.testing.assert_allclose(wrench, _numpy_wrench(af, w, angles), rtol=1e-10, atol=1e-10)


def test_drag_torque_sign_at_zero_tilt() -> None:
    kin = RotorKinematics(_single_prop_airframe())
    w = 1000.0
    wrench, _ = kin.wrench([w, 0.0, 0.0], [[0.0, 0.0]] * 3)
    # spin +1 about the thrust axis (up = -z): the reaction torque on the body is about +z
    assert wrench[5] == pytest.approx(AF.motor.drag_coefficient * w * w)


@given(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda a: math.hypot(*a) > 0.1),
    st.floats(-math.pi, math.pi),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5)),
)
def test_rodrigues_matches_scipy(axis: tuple[float, float, float], angle: float, v: tuple) -> None:  # type: ignore[type-arg]
    n = math.hypot(*axis)
    unit = (axis[0] / n, axis[1] / n, axis[2] / n)
    ref = Rotation.from_rotvec(angle * np.asarray(unit)).apply(np.asarray(v))
    np.testing.assert_allclose(rodrigues(unit, angle, v), ref, atol=1e-12)


def test_second_joint_rides_on_the_first() -> None:
    # arm 1: alpha about -y, beta about the (alpha-rotated) arm axis x
    a, b = 0.4, 0.3
    d = thrust_direction((0.0, 0.0, -1.0), [(0.0, -1.0, 0.0), (1.0, 0.0, 0.0)], [a, b])
    assert d == pytest.approx((math.sin(a) * math.cos(b), math.sin(b), -math.cos(a) * math.cos(b)))
