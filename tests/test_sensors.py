"""The simulator's sensor models: the white-noise model unchanged, the realistic one seeded, with
the statistics, rates, latency and faults its docstring states; the airframe section validated."""

from __future__ import annotations

import dataclasses
import math
import random
import statistics

import pytest

from airframes import AirframeError, load_airframe, with_loop_rate
from airframes.schema import SensorSpec, parse_airframe
from mavlink_dialect import mavlink, new_mav
from simulator import messages
from simulator.gaussian import NormalStream
from simulator.rigid_body import quat_from_euler, rotate_ned_to_body
from simulator.sensors import (
    LEGACY_GPS_DIVIDER,
    MAG_FIELD_NED_GAUSS,
    NO_FIX,
    GpsFix,
    Home,
    Sensors,
    isa_pressure_hpa,
    ned_to_geodetic,
)

_PACKAGED = load_airframe("tilt_tri_2dof")
# the white-noise model (no simulation.sensors), which the packaged airframes no longer use
AF = dataclasses.replace(_PACKAGED, simulation=dataclasses.replace(_PACKAGED.simulation, sensors=None))
G = AF.vehicle.gravity_mps2
LEVEL = (1.0, 0.0, 0.0, 0.0)
REST = ((0.0, 0.0, 0.0), (0.0, 0.0, -G))
PERIOD_US = 4000


def hil_gps(t_us: int, fix: GpsFix) -> object:
    """simulator.messages.hil_gps with the fix's own fix_type, eph/epv and satellites: the change
    asked of messages.py (until then, this is what the EKF tests send)."""
    m = messages.hil_gps(t_us, fix)
    m.fix_type, m.eph, m.epv, m.satellites_visible = fix.fix_type, fix.eph_cm, fix.epv_cm, fix.satellites
    return m


def realistic(**overrides: float) -> SensorSpec:
    return dataclasses.replace(SensorSpec(), **overrides)  # type: ignore[arg-type]


def run(s: Sensors, n: int, p=(1.0, 2.0, -3.0), v=(0.5, -0.2, 0.1)) -> list:  # type: ignore[no-untyped-def]
    q = quat_from_euler(0.1, -0.2, 0.3)
    return [s.sample(k * PERIOD_US, q, (0.1, 0.2, 0.3), (0.0, 0.0, -G), p, v) for k in range(n)]


# --- the white-noise model, bit for bit ------------------------------------------------------


class LegacyReference:
    """The original simulator/sensors.py draws, re-stated: one Random(seed), gauss per axis."""

    def __init__(self, noise: dict[str, float], seed: int) -> None:
        self.rng = random.Random(seed)
        self.noise = noise

    def n(self, key: str) -> float:
        s = self.noise.get(key, 0.0)
        return self.rng.gauss(0.0, s) if s > 0.0 else 0.0

    def imu(self, q, w, f, p):  # type: ignore[no-untyped-def]
        accel = tuple(f[i] + self.n("accel_std_mps2") for i in range(3))
        gyro = tuple(w[i] + self.n("gyro_std_rad_s") for i in range(3))
        mb = rotate_ned_to_body(q, MAG_FIELD_NED_GAUSS)
        mag = tuple(mb[i] + self.n("mag_std_gauss") for i in range(3))
        alt = -p[2] + self.n("baro_std_m")
        return accel, gyro, mag, alt

    def gps(self, p, v):  # type: ignore[no-untyped-def]
        pn = tuple(p[i] + self.n("gps_std_m") for i in range(3))
        vn = tuple(v[i] + self.n("gps_std_m") for i in range(3))
        return ned_to_geodetic(Home(), *pn), vn


def test_white_noise_model_is_unchanged_bit_for_bit() -> None:
    noise = AF.simulation.sensor_noise
    ref = LegacyReference(noise, 11)
    s = Sensors(noise, 11)
    q, w, f, p, v = quat_from_euler(0.1, 0.2, 0.3), (0.1, 0.2, 0.3), (0.0, 0.1, -G), (1.0, 2.0, -3.0), (1.0, 0.0, 0.5)
    for k in range(60):
        imu, fix = s.sample(k * PERIOD_US, q, w, f, p, v)
        if k % LEGACY_GPS_DIVIDER == 0:  # the lockstep batch drew GPS first, then the IMU
            (lat, lon, alt), vel = ref.gps(p, v)
            assert fix == GpsFix(lat, lon, alt, vel)
        else:
            assert fix is None
        accel, gyro, mag, baro = ref.imu(q, w, f, p)
        assert (imu.accel_frd, imu.gyro_frd, imu.mag_frd, imu.pressure_alt_m) == (accel, gyro, mag, baro)
    assert messages.SLOW_DIVIDER == LEGACY_GPS_DIVIDER


def test_white_noise_model_keeps_its_methods_and_refuses_them_when_realistic() -> None:
    s = Sensors(AF.simulation.sensor_noise, 3)
    assert s.gps((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).fix_type == 3
    r = Sensors({}, 3, spec=SensorSpec())
    with pytest.raises(RuntimeError, match="sample"):
        r.imu_baro_mag(LEVEL, *REST, (0.0, 0.0, 0.0))
    with pytest.raises(RuntimeError, match="sample"):
        r.gps((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_faults_act_on_the_white_noise_model_too() -> None:
    s = Sensors({}, 0)
    s.set_mag_disturbance((0.1, 0.0, 0.0))
    s.set_baro_offset(2.0)
    s.set_gps_available(False)
    imu, _ = s.sample(PERIOD_US, LEVEL, *REST, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    assert imu.mag_frd[0] == pytest.approx(MAG_FIELD_NED_GAUSS[0] + 0.1)
    assert imu.pressure_alt_m == 12.0
    assert s.gps((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) is NO_FIX
    s.clear_faults()
    assert s.gps((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).fix_type == 3


# --- the realistic model -----------------------------------------------------------------------


def test_realistic_model_is_seeded_and_bit_reproducible() -> None:
    a, b, c = (Sensors({}, seed, spec=SensorSpec()) for seed in (5, 5, 6))
    ra, rb, rc = run(a, 300), run(b, 300), run(c, 300)
    assert ra == rb  # NamedTuples of floats: equal means bit-identical (no NaN outside NO_FIX)
    assert ra != rc
    assert a.gyro_bias == b.gyro_bias and a.accel_bias == b.accel_bias


def test_normal_stream_draws_random_gauss_numbers_bit_for_bit() -> None:
    """NormalStream (the sensors' normal draws, compiled) against random.Random.gauss itself: the same
    generator state gives the same numbers, pairs and odd counts alike, whatever mu and sigma."""
    ours, ref = NormalStream(random.Random("trirotor-sensors:3:imu")), random.Random("trirotor-sensors:3:imu")
    draws = [(0.0, 1.0), (0.0, 4.887e-5), (2.5, 0.1), (-1.0, 3.0), (0.0, 0.0)]
    for k in range(5001):
        mu, sigma = draws[k % len(draws)]
        assert ours.gauss(mu, sigma) == ref.gauss(mu, sigma), k
    # and the stream is the sensors': a realistic model's first six IMU draws are its turn-on biases
    s, rng = Sensors({}, 3, spec=SensorSpec()), random.Random("trirotor-sensors:3:imu")
    spec = SensorSpec()
    assert s.gyro_bias == [rng.gauss(0.0, spec.gyro_bias_rad_s) for _ in range(3)]
    assert s.accel_bias == [rng.gauss(0.0, spec.accel_bias_mps2) for _ in range(3)]


def test_sensor_groups_draw_from_their_own_streams() -> None:
    """Changing the GPS model leaves the IMU, magnetometer and barometer readings bit-identical."""
    a = run(Sensors({}, 5, spec=SensorSpec()), 200)
    b = run(Sensors({}, 5, spec=realistic(gps_rate_hz=5.0, gps_pos_noise_m=2.0, gps_wander_m=1.0)), 200)
    assert [imu for imu, _ in a] == [imu for imu, _ in b]
    assert [fix for _, fix in a] != [fix for _, fix in b]


def test_a_repeated_period_returns_the_same_readings_without_drawing() -> None:
    s, t = Sensors({}, 1, spec=SensorSpec()), Sensors({}, 1, spec=SensorSpec())
    here = (0.0, 0.0, 0.0)
    first = s.sample(0, LEVEL, *REST, here, here)
    assert s.sample(0, LEVEL, *REST, (5.0, 0.0, 0.0), here) == first  # the batch sent again after a reconnect
    t.sample(0, LEVEL, *REST, here, here)
    for k in (1, 2):  # and the streams did not move: the next periods agree with a run without the repeat
        assert s.sample(k * PERIOD_US, LEVEL, *REST, here, here) == t.sample(k * PERIOD_US, LEVEL, *REST, here, here)


def test_imu_white_noise_has_the_datasheet_density() -> None:
    spec = realistic(gyro_bias_walk_rad_s2_rthz=0.0, accel_bias_walk_mps3_rthz=0.0)
    s = Sensors({}, 2, spec=spec)
    out = [s.sample(k * PERIOD_US, LEVEL, *REST, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0] for k in range(8000)]
    rate = 250.0
    for axis in range(3):
        gyro = [o.gyro_frd[axis] - s.gyro_bias[axis] for o in out]
        accel = [o.accel_frd[axis] - REST[1][axis] - s.accel_bias[axis] for o in out]
        assert statistics.pstdev(gyro) == pytest.approx(spec.gyro_noise_rad_s_rthz * math.sqrt(rate), rel=0.05)
        assert statistics.pstdev(accel) == pytest.approx(spec.accel_noise_mps2_rthz * math.sqrt(rate), rel=0.05)
        assert abs(statistics.fmean(gyro)) < 4 * spec.gyro_noise_rad_s_rthz * math.sqrt(rate / 8000)


def test_turn_on_biases_and_random_walks_have_their_spread() -> None:
    spec = SensorSpec()
    t_end = 20.0
    n = round(t_end * 250)
    gyro0, gyro_end, accel_end, baro_end = [], [], [], []
    for seed in range(60):
        s = Sensors({}, seed, spec=spec)
        gyro0.append(s.gyro_bias[0])
        b0, a0 = list(s.gyro_bias), list(s.accel_bias)
        for k in range(n):
            s.sample(k * PERIOD_US, LEVEL, *REST, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        gyro_end.append(s.gyro_bias[1] - b0[1])
        accel_end.append(s.accel_bias[2] - a0[2])
        baro_end.append(s.baro_drift_m)
    # 60 samples: the standard deviation is known to about +-20 % (2 sigma)
    assert statistics.pstdev(gyro0) == pytest.approx(spec.gyro_bias_rad_s, rel=0.3)
    assert statistics.pstdev(gyro_end) == pytest.approx(spec.gyro_bias_walk_rad_s2_rthz * math.sqrt(t_end), rel=0.3)
    assert statistics.pstdev(accel_end) == pytest.approx(spec.accel_bias_walk_mps3_rthz * math.sqrt(t_end), rel=0.3)
    assert statistics.pstdev(baro_end) == pytest.approx(spec.baro_drift_m_rts * math.sqrt(t_end), rel=0.3)


def test_gps_comes_at_its_rate_with_its_latency() -> None:
    """Noise-free: the fix sent at t is exactly the truth of gps_latency_s before."""
    quiet = realistic(gps_pos_noise_m=0.0, gps_alt_noise_m=0.0, gps_vel_noise_mps=0.0, gps_vel_down_noise_mps=0.0,
                      gps_latency_s=0.12, gps_rate_hz=5.0)
    s = Sensors({}, 0, spec=quiet)
    assert s.gps_divider == 50 and s.gps_latency_periods == 30
    fixes = []
    for k in range(400):
        p, v = (0.01 * k, -0.02 * k, -1.0 - 0.001 * k), (float(k), 0.0, -float(k))
        _, fix = s.sample(k * PERIOD_US, LEVEL, *REST, p, v)
        if fix is not None:
            fixes.append((k, fix))
    assert [k for k, _ in fixes] == [0, 50, 100, 150, 200, 250, 300, 350]
    for k, fix in fixes:
        j = max(k - 30, 0)
        lat, lon, alt = ned_to_geodetic(s.home, 0.01 * j, -0.02 * j, -1.0 - 0.001 * j)
        assert (fix.lat_deg, fix.lon_deg, fix.alt_m, fix.v_ned) == (lat, lon, alt, (float(j), 0.0, -float(j)))
        assert fix.fix_type == 3 and fix.eph_cm == 1


def test_gps_noise_and_reported_accuracy() -> None:
    spec = SensorSpec()
    s = Sensors({}, 4, spec=spec)
    north, down, vel, accuracy = [], [], [], set()
    for k in range(25 * 400):
        _, fix = s.sample(k * PERIOD_US, LEVEL, *REST, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0))
        if fix is not None:
            north.append(math.radians(fix.lat_deg - s.home.lat_deg) * 6378137.0)
            down.append(-fix.alt_m)
            vel.append(fix.v_ned[0])
            accuracy.add((fix.eph_cm, fix.epv_cm))
    assert statistics.pstdev(north) == pytest.approx(spec.gps_pos_noise_m, rel=0.1)
    assert statistics.pstdev(down) == pytest.approx(spec.gps_alt_noise_m, rel=0.1)
    assert statistics.pstdev(vel) == pytest.approx(spec.gps_vel_noise_mps, rel=0.1)
    assert accuracy == {(50, 75)}  # the model's own 1-sigma, in cm as PX4 reads eph/epv


def test_gps_loss_sends_no_fix_and_keeps_the_noise_stream() -> None:
    a, b = Sensors({}, 9, spec=SensorSpec()), Sensors({}, 9, spec=SensorSpec())
    for k in range(300):
        if k == 50:
            b.set_gps_available(False)
        if k == 150:
            b.set_gps_available(True)
        ra = a.sample(k * PERIOD_US, LEVEL, *REST, (1.0, 1.0, -1.0), (0.0, 0.0, 0.0))
        rb = b.sample(k * PERIOD_US, LEVEL, *REST, (1.0, 1.0, -1.0), (0.0, 0.0, 0.0))
        assert ra[0] == rb[0]
        if 50 <= k < 150 and rb[1] is not None:
            assert rb[1] is NO_FIX and rb[1].fix_type == 0
        else:
            assert ra[1] == rb[1]  # after the outage, the very fixes of a run without it


def test_mag_hard_iron_and_disturbance_and_baro_step() -> None:
    spec = realistic(mag_noise_gauss=0.0, baro_noise_m=0.0, baro_drift_m_rts=0.0, mag_offset_gauss=(0.01, 0.0, -0.02))
    s = Sensors({}, 0, spec=spec)
    q = quat_from_euler(0.0, 0.0, math.pi / 2)
    imu, _ = s.sample(0, q, *REST, (0.0, 0.0, -100.0), (0.0, 0.0, 0.0))
    mb = rotate_ned_to_body(q, MAG_FIELD_NED_GAUSS)
    assert imu.mag_frd == pytest.approx((mb[0] + 0.01, mb[1], mb[2] - 0.02), abs=1e-12)
    assert imu.pressure_alt_m == 100.0 and imu.abs_pressure_hpa == pytest.approx(isa_pressure_hpa(100.0))
    s.set_mag_disturbance((0.0, 0.2, 0.0))
    s.set_baro_offset(-3.0)
    imu, _ = s.sample(PERIOD_US, q, *REST, (0.0, 0.0, -100.0), (0.0, 0.0, 0.0))
    assert imu.mag_frd[1] == pytest.approx(mb[1] + 0.2)
    assert imu.pressure_alt_m == pytest.approx(97.0)
    s.clear_faults()
    imu, _ = s.sample(2 * PERIOD_US, q, *REST, (0.0, 0.0, -100.0), (0.0, 0.0, 0.0))
    assert imu.mag_frd[1] == pytest.approx(mb[1]) and imu.pressure_alt_m == pytest.approx(100.0)


def test_proposed_hil_gps_builder_carries_fix_type_and_accuracy() -> None:
    mav = new_mav(1, 1)
    for fix in (GpsFix(47.4, 8.5, 10.0, (1.0, 2.0, 3.0), 3, 50, 75, 10), NO_FIX):
        m = mav.parse_buffer(hil_gps(1000, fix).pack(mav))[0]
        assert (m.fix_type, m.eph, m.epv, m.satellites_visible) == (fix.fix_type, fix.eph_cm, fix.epv_cm,
                                                                     fix.satellites)
    assert m.lat == 0 and m.fix_type == mavlink.GPS_FIX_TYPE_NO_GPS
    legacy = GpsFix(47.4, 8.5, 10.0, (1.0, 2.0, 3.0))  # today's builder and the proposed one agree
    assert hil_gps(1000, legacy).pack(mav) == messages.hil_gps(1000, legacy).pack(mav)


# --- the airframe section ----------------------------------------------------------------------


def raw_airframe() -> dict:  # type: ignore[type-arg]
    import yaml

    return yaml.safe_load(AF.source.read_text())  # type: ignore[no-any-return]


def test_sensors_section_is_optional_and_validated() -> None:
    assert AF.simulation.sensors is None
    raw = raw_airframe()
    raw["simulation"]["sensors"] = {}
    assert parse_airframe(raw, AF.source).simulation.sensors == SensorSpec()
    raw["simulation"]["sensors"] = {"gps_rate_hz": 5, "mag_offset_gauss": [0.01, 0.0, 0.0], "gps_latency_s": 0.2}
    spec = parse_airframe(raw, AF.source).simulation.sensors
    assert spec is not None and spec.gps_rate_hz == 5.0 and spec.mag_offset_gauss == (0.01, 0.0, 0.0)
    for bad, why in (({"gyro_noise": 1.0}, "unknown key"), ({"gps_rate_hz": 7}, "whole number"),
                     ({"baro_noise_m": -1}, ">= 0"), ({"gps_rate_hz": 0}, "> 0"), ({"gps_latency_s": 2.0}, "<= 1 s"),
                     ({"mag_offset_gauss": [1, 2]}, "list of 3")):
        raw["simulation"]["sensors"] = bad
        with pytest.raises(AirframeError, match=why):
            parse_airframe(raw, AF.source)


def test_loop_rate_change_keeps_the_gps_divider_whole() -> None:
    raw = raw_airframe()
    raw["simulation"]["sensors"] = {"gps_rate_hz": 10}
    af = parse_airframe(raw, AF.source)
    assert with_loop_rate(af, 500.0).simulation.sensors is not None
    with pytest.raises(AirframeError, match="gps_rate_hz"):
        with_loop_rate(af, 125.0)  # divides the physics rate, but 12.5 periods per fix
    s = Sensors.for_airframe(with_loop_rate(af, 500.0), 0)
    assert s.gps_divider == 50 and s.period_us == 2000


# --- the lockstep batch the lead is asked to switch to ---------------------------------------------


class _PackOnly:
    def __init__(self) -> None:
        self._tx = new_mav(1, 1)

    def pack(self, msg: object) -> bytes:
        return bytes(msg.pack(self._tx))  # type: ignore[attr-defined]

    def pack_fields(self, cls: type, *args: object) -> bytes:  # pymavlink's bytes of the message of these fields
        return self.pack(cls(*args))


def proposed_batch(loop: object) -> tuple[list[bytes], bytes]:
    """simulator/lockstep.py SimLoop._batch with Sensors.sample (the change asked of the lead)."""
    t = loop.t_us  # type: ignore[attr-defined]
    v = loop.vehicle  # type: ignore[attr-defined]
    v.time_s = t * 1e-6
    r = v.snapshot()
    pack = loop.link.pack  # type: ignore[attr-defined]
    frames = [pack(messages.local_truth(t, r)), pack(messages.actuator_state(t, r))]
    imu, fix = v.sensors.sample(t, r.q, r.gyro_frd, r.specific_force_frd, r.p_ned, r.v_ned)
    if (t // loop.period_us) % messages.SLOW_DIVIDER == 0:  # type: ignore[attr-defined]
        frames.append(pack(messages.state_quaternion(t, r, v.sensors, v.wind.wind_ned)))
        frames.append(pack(messages.sim_status(t, v.faults_active, r.disturbance_active, r.disturbance, 0.0)))
    if fix is not None:
        frames.append(pack(hil_gps(t, fix)))
    tick = pack(messages.hil_sensor(t, imu))
    frames.append(tick)
    return frames, tick


def test_proposed_lockstep_batch_is_bit_identical_for_the_white_noise_model() -> None:
    from simulator.lockstep import SimLoop
    from simulator.vehicle import Vehicle

    loops = [SimLoop(Vehicle(AF, seed=3), _PackOnly()) for _ in range(2)]  # type: ignore[arg-type]
    for loop in loops:
        loop._real_time_factor = lambda: 0.0  # type: ignore[method-assign]
    today, proposed = loops
    for _ in range(60):
        assert today._batch() == proposed_batch(proposed)
        today.t_us += today.period_us
        proposed.t_us += proposed.period_us
