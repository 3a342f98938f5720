"""Typed, validated records for an airframe YAML file.

Validation happens once, here; the hot loops read plain floats from these records.
Every error names the offending key path (e.g. ``rotors[1].tilt_joints[0].axis_frd``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

AIRFRAME_DIR = Path(__file__).resolve().parent

Vec3 = tuple[float, float, float]


class AirframeError(ValueError):
    """A malformed airframe file: the message names the key and the reason."""


@dataclass(frozen=True)
class VehicleSpec:
    mass_kg: float
    inertia_kgm2: Vec3  # principal moments, body FRD (rotors locked)
    gravity_mps2: float
    gear_height_m: float
    angular_damping_nms: Vec3 = (0.0, 0.0, 0.0)  # viscous body drag moment -D omega per axis (paper 002's D_r)


MOTOR_KINDS = ("speed", "torque")


@dataclass(frozen=True)
class MotorSpec:
    """Every motor of the airframe. ``kind`` says what the channel commands:

    * ``speed``: an ESC speed governor, channel 0..1 = speed / max_speed; the rotor follows with a
      first-order lag (time_constant_s) and a slew limit; drag torque k_t w^2 on the body.
    * ``torque``: a torque-driven rotor (paper 002), channel -1..1 = torque / max_torque, slew-limited;
      the rotor's speed is a state: J_p w' = u - D_p w (minus the body's axial acceleration); the
      body feels the reaction -u. Thrust k_f sgn(w) w^2 (both directions).
    Fields of the other kind are 0.
    """

    thrust_coefficient: float  # k_f, N/(rad/s)^2 per propeller
    drag_coefficient: float  # k_t, N m/(rad/s)^2 per propeller (speed motors)
    max_speed_rad_s: float
    time_constant_s: float
    slew_limit_rad_s2: float
    kind: str = "speed"
    rotor_inertia_kgm2: float = 0.0  # J_p (torque motors)
    rotor_viscosity_nms: float = 0.0  # D_p: aerodynamic torque -D_p w on the rotor (torque motors)
    max_torque_nm: float = 0.0
    torque_slew_nm_s: float = 0.0

    @property
    def torque_driven(self) -> bool:
        return self.kind == "torque"


@dataclass(frozen=True)
class Capabilities:
    """What the airframe can do, read by commander, guidance and the ground-station handlers
    (which refuse, with a reason, what it cannot) instead of branching on airframe names."""

    hover: bool  # has an equilibrium it can hold (a position hold, a waypoint, a loiter)
    independent_attitude: bool  # attitude tracked independently of position (fully / over-actuated)
    circle_motion: bool  # flies paper 002's circle motion itself (MAV_CMD_DO_ORBIT)
    no_hover_reason: str  # the STATUSTEXT of a refused hover request ("" when it can hover)


@dataclass(frozen=True)
class ServoSpec:
    min_rad: float
    max_rad: float
    rate_limit_rad_s: float
    delay_s: float


@dataclass(frozen=True)
class TiltJoint:
    name: str
    axis_frd: Vec3  # unit axis in the frame of the previous joint (the arm for the first)


@dataclass(frozen=True)
class RotorSpec:
    name: str
    position_frd_m: Vec3
    thrust_axis_frd: Vec3  # unit, at zero tilt
    propellers: tuple[int, ...]  # spin direction of each propeller on this arm
    tilt_joints: tuple[TiltJoint, ...]


@dataclass(frozen=True)
class OutputChannel:
    channel: int  # index in HIL_ACTUATOR_CONTROLS.controls
    rotor: int  # index into Airframe.rotors
    kind: str  # "motor" or a tilt joint name


@dataclass(frozen=True)
class AutopilotConfig:
    """Controller-side sections, kept as validated plain mappings of floats for the registry."""

    loop_rate_hz: float
    estimator: dict[str, Any]
    controller: dict[str, Any]
    observer: dict[str, Any]
    allocator: dict[str, Any]
    guidance: dict[str, Any]
    failsafe: dict[str, Any]


@dataclass(frozen=True)
class SensorSpec:
    """``simulation.sensors``: the realistic sensor models of simulator/sensors.py, every key optional.

    The defaults are a common MEMS IMU (TDK ICM-42688-P), a u-blox M8/M9 GPS, a MS5611/BMP388-class
    barometer and a LIS3MDL-class magnetometer; simulator/sensors.py cites the source of each. Noise
    densities follow the Kalibr/RotorS convention (a sample at rate f has sigma density * sqrt(f)).
    """

    gyro_noise_rad_s_rthz: float = 4.887e-5  # white rate noise density (0.0028 deg/s/sqrt(Hz))
    gyro_bias_rad_s: float = 1.745e-3  # turn-on bias, 1 sigma per axis (0.1 deg/s)
    gyro_bias_walk_rad_s2_rthz: float = 3.879e-5  # bias random walk
    accel_noise_mps2_rthz: float = 6.865e-4  # white noise density (70 ug/sqrt(Hz))
    accel_bias_mps2: float = 0.0294  # turn-on bias, 1 sigma per axis (3 mg)
    accel_bias_walk_mps3_rthz: float = 6.0e-3  # bias random walk
    mag_noise_gauss: float = 0.004  # white, per axis per sample
    mag_offset_gauss: Vec3 = (0.0, 0.0, 0.0)  # hard iron left after calibration, body FRD
    baro_noise_m: float = 0.1  # white, on the pressure altitude
    baro_drift_m_rts: float = 0.0125  # random walk of the pressure altitude's offset, m/sqrt(s)
    gps_rate_hz: float = 10.0  # must divide autopilot.loop_rate_hz
    gps_latency_s: float = 0.12  # a fix describes the vehicle this long before it is sent
    gps_pos_noise_m: float = 0.5  # white, north and east
    gps_alt_noise_m: float = 0.75  # white, down
    gps_vel_noise_mps: float = 0.1  # white, north and east
    gps_vel_down_noise_mps: float = 0.15  # white, down
    gps_wander_m: float = 0.0  # Gauss-Markov position error, 1 sigma per axis (0: off)
    gps_wander_tau_s: float = 60.0  # its correlation time

    def gps_divider(self, loop_rate_hz: float) -> int:
        """Control periods per GPS fix; raises AirframeError unless gps_rate_hz divides the loop rate."""
        ratio = loop_rate_hz / self.gps_rate_hz
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise AirframeError(f"simulation.sensors.gps_rate_hz ({self.gps_rate_hz}) must divide "
                                f"autopilot.loop_rate_hz ({loop_rate_hz}) into a whole number of periods")
        return round(ratio)


SENSOR_KEYS = tuple(SensorSpec.__dataclass_fields__)


@dataclass(frozen=True)
class SimulationConfig:
    physics_rate_hz: float
    sensor_noise: dict[str, float]
    disturbance_profile: str
    disturbance_windows_s: tuple[tuple[float, float], ...]
    # None: the section is absent, the simulator keeps sensor_noise's white-noise models
    sensors: SensorSpec | None = None


@dataclass(frozen=True)
class Airframe:
    name: str
    description: str
    vehicle: VehicleSpec
    motor: MotorSpec
    servo: ServoSpec | None  # None: no rotor has a tilt joint
    rotors: tuple[RotorSpec, ...]
    outputs: tuple[OutputChannel, ...]
    autopilot: AutopilotConfig
    simulation: SimulationConfig
    source: Path
    capabilities: Capabilities

    @property
    def max_pair_thrust_N(self) -> float:
        """Thrust of one arm's propellers together at full speed."""
        n = len(self.rotors[0].propellers)
        return n * self.motor.thrust_coefficient * self.motor.max_speed_rad_s**2


# --- field readers: each names its key path in the error ----------------------------------


def _get(d: Any, key: str, path: str) -> Any:
    if not isinstance(d, dict):
        raise AirframeError(f"{path or '<top>'}: expected a mapping, got {type(d).__name__}")
    if key not in d:
        raise AirframeError(f"{_join(path, key)}: required key is missing")
    return d[key]


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _float(v: Any, path: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise AirframeError(f"{path}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise AirframeError(f"{path}: must be finite, got {v!r}")
    if positive and f <= 0.0:
        raise AirframeError(f"{path}: must be > 0, got {f}")
    if nonneg and f < 0.0:
        raise AirframeError(f"{path}: must be >= 0, got {f}")
    return f


def _vec(v: Any, path: str, n: int, *, unit: bool = False) -> tuple[float, ...]:
    if not isinstance(v, list | tuple) or len(v) != n:
        raise AirframeError(f"{path}: expected a list of {n} numbers, got {v!r}")
    out = tuple(_float(x, f"{path}[{i}]") for i, x in enumerate(v))
    if unit:
        norm = math.sqrt(sum(x * x for x in out))
        if abs(norm - 1.0) > 1e-4:
            raise AirframeError(f"{path}: must be a unit vector, its norm is {norm:.6f}")
        out = tuple(x / norm for x in out)
    return out


def _vec3(v: Any, path: str, *, unit: bool = False) -> Vec3:
    x, y, z = _vec(v, path, 3, unit=unit)
    return (x, y, z)


def _section(d: Any, key: str, path: str = "") -> dict[str, Any]:
    s = _get(d, key, path)
    if not isinstance(s, dict):
        raise AirframeError(f"{_join(path, key)}: expected a mapping")
    return s


def _named_stage(d: dict[str, Any], key: str) -> dict[str, Any]:
    s = _section(d, key, "autopilot")
    name = _get(s, "name", f"autopilot.{key}")
    if not isinstance(name, str) or not name:
        raise AirframeError(f"autopilot.{key}.name: expected a non-empty string")
    return dict(s)


def _parse_vehicle(raw: Any) -> VehicleSpec:
    s = _section(raw, "vehicle")
    inertia = _vec3(_get(s, "inertia_kgm2", "vehicle"), "vehicle.inertia_kgm2")
    for i, v in enumerate(inertia):
        if v <= 0:
            raise AirframeError(f"vehicle.inertia_kgm2[{i}]: must be > 0, got {v}")
    a, b, c = inertia
    if a + b < c or b + c < a or a + c < b:
        raise AirframeError("vehicle.inertia_kgm2: violates the triangle inequality of a rigid body")
    damping = (0.0, 0.0, 0.0)
    if "angular_damping_nms" in s:
        damping = _vec3(s["angular_damping_nms"], "vehicle.angular_damping_nms")
        if min(damping) < 0.0:
            raise AirframeError(f"vehicle.angular_damping_nms: every entry must be >= 0, got {damping}")
    return VehicleSpec(
        mass_kg=_float(_get(s, "mass_kg", "vehicle"), "vehicle.mass_kg", positive=True),
        inertia_kgm2=inertia,
        gravity_mps2=_float(_get(s, "gravity_mps2", "vehicle"), "vehicle.gravity_mps2", positive=True),
        gear_height_m=_float(_get(s, "gear_height_m", "vehicle"), "vehicle.gear_height_m", nonneg=True),
        angular_damping_nms=damping,
    )


def _parse_motor(raw: Any) -> MotorSpec:
    s = _section(raw, "motor")
    kind = s.get("kind", "speed")
    if kind not in MOTOR_KINDS:
        raise AirframeError(f"motor.kind: expected one of {', '.join(MOTOR_KINDS)}, got {kind!r}")

    def f(k: str) -> float:
        return _float(_get(s, k, "motor"), f"motor.{k}", positive=True)

    if kind == "torque":
        return MotorSpec(
            thrust_coefficient=f("thrust_coefficient"),
            drag_coefficient=0.0,
            max_speed_rad_s=f("max_speed_rad_s"),
            time_constant_s=0.0,
            slew_limit_rad_s2=0.0,
            kind=kind,
            rotor_inertia_kgm2=f("rotor_inertia_kgm2"),
            rotor_viscosity_nms=_float(_get(s, "rotor_viscosity_nms", "motor"), "motor.rotor_viscosity_nms",
                                       nonneg=True),
            max_torque_nm=f("max_torque_nm"),
            torque_slew_nm_s=f("torque_slew_nm_s"),
        )
    return MotorSpec(
        thrust_coefficient=f("thrust_coefficient"),
        drag_coefficient=_float(_get(s, "drag_coefficient", "motor"), "motor.drag_coefficient", nonneg=True),
        max_speed_rad_s=f("max_speed_rad_s"),
        time_constant_s=f("time_constant_s"),
        slew_limit_rad_s2=f("slew_limit_rad_s2"),
    )


def _parse_capabilities(raw: Any) -> Capabilities:
    s = _section(raw, "capabilities")

    def flag(k: str) -> bool:
        v = _get(s, k, "capabilities")
        if not isinstance(v, bool):
            raise AirframeError(f"capabilities.{k}: expected true or false, got {v!r}")
        return v

    hover = flag("hover")
    reason = s.get("no_hover_reason", "")
    if not isinstance(reason, str):
        raise AirframeError("capabilities.no_hover_reason: expected a string")
    if not hover and not reason:
        raise AirframeError("capabilities.no_hover_reason: an airframe that cannot hover must say why "
                            "(the STATUSTEXT of a refused hold)")
    circle = flag("circle_motion")
    if not hover and not circle:
        raise AirframeError("capabilities: an airframe that can neither hover nor fly circle motion cannot fly")
    return Capabilities(hover, flag("independent_attitude"), circle, reason if not hover else "")


def _parse_servo(raw: Any) -> ServoSpec:
    s = _section(raw, "servo")
    lo = _float(_get(s, "min_rad", "servo"), "servo.min_rad")
    hi = _float(_get(s, "max_rad", "servo"), "servo.max_rad")
    if not lo < hi:
        raise AirframeError(f"servo.max_rad: must exceed servo.min_rad ({lo}), got {hi}")
    if hi > math.pi or lo < -math.pi:
        raise AirframeError("servo.min_rad/max_rad: must lie within [-pi, pi]")
    return ServoSpec(
        min_rad=lo,
        max_rad=hi,
        rate_limit_rad_s=_float(_get(s, "rate_limit_rad_s", "servo"), "servo.rate_limit_rad_s", positive=True),
        delay_s=_float(_get(s, "delay_s", "servo"), "servo.delay_s", nonneg=True),
    )


def _parse_rotors(raw: Any) -> tuple[RotorSpec, ...]:
    rs = _get(raw, "rotors", "")
    if not isinstance(rs, list) or not rs:
        raise AirframeError("rotors: expected a non-empty list")
    out = []
    names: set[str] = set()
    for i, r in enumerate(rs):
        p = f"rotors[{i}]"
        name = _get(r, "name", p)
        if not isinstance(name, str) or name in names:
            raise AirframeError(f"{p}.name: expected a unique string, got {name!r}")
        names.add(name)
        props = _get(r, "propellers", p)
        if not isinstance(props, list) or not props or any(x not in (1, -1) for x in props):
            raise AirframeError(f"{p}.propellers: expected a list of spin directions +1/-1, got {props!r}")
        joints_raw = r.get("tilt_joints", [])
        if not isinstance(joints_raw, list):
            raise AirframeError(f"{p}.tilt_joints: expected a list")
        joints = []
        for j, jr in enumerate(joints_raw):
            jp = f"{p}.tilt_joints[{j}]"
            jname = _get(jr, "name", jp)
            if not isinstance(jname, str) or jname == "motor":
                raise AirframeError(f"{jp}.name: expected a string other than 'motor', got {jname!r}")
            joints.append(TiltJoint(jname, _vec3(_get(jr, "axis_frd", jp), f"{jp}.axis_frd", unit=True)))
        out.append(
            RotorSpec(
                name=name,
                position_frd_m=_vec3(_get(r, "position_frd_m", p), f"{p}.position_frd_m"),
                thrust_axis_frd=_vec3(_get(r, "thrust_axis_frd", p), f"{p}.thrust_axis_frd", unit=True),
                propellers=tuple(int(x) for x in props),
                tilt_joints=tuple(joints),
            )
        )
    return tuple(out)


def _parse_outputs(raw: Any, rotors: tuple[RotorSpec, ...]) -> tuple[OutputChannel, ...]:
    outs = _get(raw, "outputs", "")
    if not isinstance(outs, list) or not outs:
        raise AirframeError("outputs: expected a non-empty list")
    by_name = {r.name: i for i, r in enumerate(rotors)}
    seen_ch: set[int] = set()
    seen_act: set[tuple[int, str]] = set()
    result = []
    for i, o in enumerate(outs):
        p = f"outputs[{i}]"
        ch = _get(o, "channel", p)
        if isinstance(ch, bool) or not isinstance(ch, int) or not 0 <= ch < 16 or ch in seen_ch:
            raise AirframeError(f"{p}.channel: expected a unique integer in 0..15, got {ch!r}")
        act = _get(o, "actuator", p)
        if not isinstance(act, str) or act.count(".") != 1:
            raise AirframeError(f"{p}.actuator: expected 'rotor.motor' or 'rotor.<joint>', got {act!r}")
        rname, kind = act.split(".")
        if rname not in by_name:
            raise AirframeError(f"{p}.actuator: no rotor named {rname!r}")
        ri = by_name[rname]
        if kind != "motor" and kind not in {j.name for j in rotors[ri].tilt_joints}:
            raise AirframeError(f"{p}.actuator: rotor {rname!r} has no tilt joint {kind!r}")
        if (ri, kind) in seen_act:
            raise AirframeError(f"{p}.actuator: {act!r} is mapped twice")
        seen_ch.add(ch)
        seen_act.add((ri, kind))
        result.append(OutputChannel(channel=ch, rotor=ri, kind=kind))
    for ri, r in enumerate(rotors):
        for kind in ["motor", *[j.name for j in r.tilt_joints]]:
            if (ri, kind) not in seen_act:
                raise AirframeError(f"outputs: actuator '{r.name}.{kind}' has no channel")
    return tuple(result)


def _parse_autopilot(raw: Any) -> AutopilotConfig:
    s = _section(raw, "autopilot")
    rate = _float(_get(s, "loop_rate_hz", "autopilot"), "autopilot.loop_rate_hz", positive=True)
    if not 50.0 <= rate <= 2000.0:
        raise AirframeError(f"autopilot.loop_rate_hz: must lie in [50, 2000], got {rate}")
    return AutopilotConfig(
        loop_rate_hz=rate,
        estimator=_named_stage(s, "estimator"),
        controller=_named_stage(s, "controller"),
        observer=_named_stage(s, "observer"),
        allocator=_named_stage(s, "allocator"),
        guidance=dict(_section(s, "guidance", "autopilot")),
        failsafe=dict(_section(s, "failsafe", "autopilot")),
    )


def _parse_simulation(raw: Any) -> SimulationConfig:
    s = _section(raw, "simulation")
    rate = _float(_get(s, "physics_rate_hz", "simulation"), "simulation.physics_rate_hz", positive=True)
    noise_raw = _section(s, "sensor_noise", "simulation")
    noise = {k: _float(v, f"simulation.sensor_noise.{k}", nonneg=True) for k, v in noise_raw.items()}
    dist = _section(s, "disturbance", "simulation")
    profile = _get(dist, "profile", "simulation.disturbance")
    if not isinstance(profile, str):
        raise AirframeError("simulation.disturbance.profile: expected a string")
    wins_raw = _get(dist, "windows_s", "simulation.disturbance")
    if not isinstance(wins_raw, list):
        raise AirframeError("simulation.disturbance.windows_s: expected a list of [start, end]")
    wins = []
    for i, w in enumerate(wins_raw):
        a, b = _vec(w, f"simulation.disturbance.windows_s[{i}]", 2)
        if not a < b:
            raise AirframeError(f"simulation.disturbance.windows_s[{i}]: start must precede end")
        wins.append((a, b))
    sensors = _parse_sensors(s["sensors"]) if "sensors" in s else None
    return SimulationConfig(rate, noise, profile, tuple(wins), sensors)


def _parse_sensors(raw: Any) -> SensorSpec:
    path = "simulation.sensors"
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise AirframeError(f"{path}: expected a mapping")
    unknown = sorted(set(raw) - set(SENSOR_KEYS))
    if unknown:
        raise AirframeError(f"{path}.{unknown[0]}: unknown key; known: {', '.join(SENSOR_KEYS)}")
    values: dict[str, Any] = {}
    for k, v in raw.items():
        if k == "mag_offset_gauss":
            values[k] = _vec3(v, f"{path}.{k}")
        else:
            values[k] = _float(v, f"{path}.{k}", positive=k in ("gps_rate_hz", "gps_wander_tau_s"), nonneg=True)
    spec = SensorSpec(**values)
    if spec.gps_latency_s > 1.0:
        raise AirframeError(f"{path}.gps_latency_s: must be <= 1 s, got {spec.gps_latency_s}")
    return spec


def parse_airframe(raw: Any, source: Path) -> Airframe:
    if not isinstance(raw, dict):
        raise AirframeError(f"{source}: the file must hold a mapping at the top level")
    name = _get(raw, "name", "")
    if not isinstance(name, str) or not name:
        raise AirframeError("name: expected a non-empty string")
    rotors = _parse_rotors(raw)
    motor = _parse_motor(raw)
    has_joints = any(r.tilt_joints for r in rotors)
    if motor.torque_driven and has_joints:
        raise AirframeError("rotors: torque-driven motors are modelled on fixed arms only (no tilt joints)")
    if motor.torque_driven and any(len(r.propellers) != 1 or r.propellers[0] != 1 for r in rotors):
        raise AirframeError("rotors[*].propellers: a torque-driven rotor is one propeller, [1] (its speed is "
                            "signed: positive about the thrust axis)")
    vehicle = _parse_vehicle(raw)
    servo = _parse_servo(raw) if has_joints or "servo" in raw else None
    outputs = _parse_outputs(raw, rotors)
    autopilot = _parse_autopilot(raw)
    simulation = _parse_simulation(raw)
    if simulation.sensors is not None:
        simulation.sensors.gps_divider(autopilot.loop_rate_hz)
    return Airframe(
        name=name,
        description=str(raw.get("description", "")),
        vehicle=vehicle,
        motor=motor,
        servo=servo,
        rotors=rotors,
        outputs=outputs,
        autopilot=autopilot,
        simulation=simulation,
        source=source,
        capabilities=_parse_capabilities(raw),
    )


def available_airframes() -> list[str]:
    # <airframe>.params.yaml beside an airframe is its parameter overlay (autopilot/params), not an airframe
    return sorted(p.stem for p in AIRFRAME_DIR.glob("*.yaml") if not p.name.endswith(".params.yaml"))


def airframe_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p.resolve()
    candidate = AIRFRAME_DIR / f"{name_or_path}.yaml"
    if candidate.exists():
        return candidate
    raise AirframeError(f"airframe {str(name_or_path)!r} not found; known: {', '.join(available_airframes())}")


def _merged(base: Any, over: Any) -> Any:
    """`over` on top of `base`: mappings merge key by key, anything else (lists too) is replaced."""
    if isinstance(base, dict) and isinstance(over, dict):
        return {**base, **{k: _merged(base.get(k), v) for k, v in over.items()}}
    return over


def _raw_airframe(path: Path, seen: tuple[Path, ...] = ()) -> Any:
    """The file's mapping with its ``extends:`` chain resolved (a user's airframe names a packaged one,
    or a path relative to itself, and lists only what it changes)."""
    if path in seen:
        raise AirframeError(f"{path}: 'extends' loops back on itself")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise AirframeError(f"{path}: not valid YAML: {e}") from e
    if not isinstance(raw, dict) or "extends" not in raw:
        return raw
    base_name = raw.pop("extends")
    if not isinstance(base_name, str) or not base_name:
        raise AirframeError(f"{path}: extends: expected an airframe name or a YAML path")
    relative = path.parent / base_name
    base_path = airframe_path(relative if relative.suffix in (".yaml", ".yml") and relative.exists() else base_name)
    return _merged(_raw_airframe(base_path, (*seen, path)), raw)


def load_airframe(name_or_path: str | Path) -> Airframe:
    path = airframe_path(name_or_path)
    return parse_airframe(_raw_airframe(path), path)


def with_loop_rate(airframe: Airframe, loop_rate_hz: float | None) -> Airframe:
    """The airframe with its control (and lockstep) rate replaced; both processes must agree."""
    if loop_rate_hz is None:
        return airframe
    if not 50.0 <= loop_rate_hz <= 2000.0:
        raise AirframeError(f"loop rate {loop_rate_hz} Hz: must lie in [50, 2000]")
    ratio = airframe.simulation.physics_rate_hz / loop_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise AirframeError(f"loop rate {loop_rate_hz} Hz must divide the physics rate "
                            f"{airframe.simulation.physics_rate_hz} Hz")
    if airframe.simulation.sensors is not None:
        airframe.simulation.sensors.gps_divider(loop_rate_hz)
    return replace(airframe, autopilot=replace(airframe.autopilot, loop_rate_hz=float(loop_rate_hz)))
