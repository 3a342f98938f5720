# Paper 001 (Kara Mohamed, Lanzon 2012): tri-rotor with one tilt servo per arm, 6 inputs.
# Frames: body FRD, earth NED (the paper's body z points up: its frame is ours turned by pi about x,
# so its y and z components change sign; tests/test_model_consistency.py converts H_f and H_t).
# Three identical arms of length l, 120 deg apart, numbered as in the paper: arm 1 forward, arm 2
# at the paper's (-1/2, sqrt(3)/2) l, which is rear-LEFT in FRD, arm 3 rear-right. Each arm carries
# one propeller on a servo that tilts it about the arm axis (positive alpha tilts the thrust towards
# the paper's local +y, eq. 1: the joint axis is the inward arm direction). All propellers spin the
# same way (+1 about their thrust axis), so their drag torques add up and the tilts balance them in
# hover (tan(alpha) = k_t / (l k_f) = 3.5 deg).
#
# The paper gives no mass, inertia, k_f or k_t. Our set (a 1.2 kg tri-rotor with 10-inch props):
#   mass 1.2 kg; inertia from 0.1 kg per arm end (motor, prop, servo) at 0.3 m plus a 0.9 kg centre
#   plate: Ix = Iy = 0.0185, Iz = 0.035 kg m^2;
#   k_f = 5.5e-6 N/(rad/s)^2: 12000 rpm gives 8.69 N per rotor, 26.1 N in all against a weight of
#   11.8 N (thrust-to-weight 2.2, hover at 8100 rpm);  k_t = 1.0e-7 N m/(rad/s)^2 (k_t/k_f = 18 mm).
name: tilt_tri_1dof
description: Tri-rotor with one tilt servo per arm (paper 001), thrust + one tilt per arm

capabilities:
  hover: true
  independent_attitude: true                    # 6 inputs for 6 degrees of freedom
  circle_motion: false

vehicle:
  mass_kg: 1.2
  inertia_kgm2: [0.0185, 0.0185, 0.035]
  gravity_mps2: 9.81
  gear_height_m: 0.10

motor:
  thrust_coefficient: 5.5e-6
  drag_coefficient: 1.0e-7
  max_speed_rad_s: 1256.637                     # 12000 rpm, the paper's limit
  time_constant_s: 0.02
  slew_limit_rad_s2: 25000.0

servo:
  min_rad: -1.5707963                           # +-90 deg, the paper's limit
  max_rad: 1.5707963
  rate_limit_rad_s: 4.3633231                   # 60 deg per 0.24 s, ArduPilot SITL's default
  delay_s: 0.0

rotors:
  - name: arm1
    position_frd_m: [0.3, 0.0, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]
    propellers: [1]
    tilt_joints:
      - {name: alpha, axis_frd: [-1.0, 0.0, 0.0]}
  - name: arm2
    position_frd_m: [-0.15, -0.2598076211, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]
    propellers: [1]
    tilt_joints:
      - {name: alpha, axis_frd: [0.5, 0.8660254038, 0.0]}
  - name: arm3
    position_frd_m: [-0.15, 0.2598076211, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]
    propellers: [1]
    tilt_joints:
      - {name: alpha, axis_frd: [0.5, -0.8660254038, 0.0]}

outputs:
  - {channel: 0, actuator: arm1.motor}
  - {channel: 1, actuator: arm2.motor}
  - {channel: 2, actuator: arm3.motor}
  - {channel: 3, actuator: arm1.alpha}
  - {channel: 4, actuator: arm2.alpha}
  - {channel: 5, actuator: arm3.alpha}

autopilot:
  loop_rate_hz: 250
  estimator:
    # ekf (EST_TYPE 2) on the simulated sensors, as PX4 flies on EKF2; ground_truth (EST_TYPE 0,
    # tri-sil --estimator ground_truth) on the simulator's truth, with optional added noise:
    name: ekf
    position_noise_m: 0.0
    attitude_noise_rad: 0.0
    # ekf (EST_TYPE 2): the output velocity stays the filter's; the H-infinity loop tracks the
    # estimate better so (autopilot/estimation/ekf_tuning.py)
    output_velocity_consistent: 0
  controller:
    name: feedback_linearization_hinf
    # Input-output feedback linearization (eqs. 30-35) leaves six double integrators G = I6/s^2;
    # H-infinity loop shaping (Glover-McFarlane) synthesized at start-up for Gs = W2 G W1:
    # W2 = w2 I6 with the paper's w2 = 105 (s + 0.6) / (s + 8)^2, W1 = w1 I6 our low-pass.
    w2_num: [105.0, 63.0]
    w2_den: [1.0, 16.0, 64.0]
    w1_num: [30.0]                              # 30 / (s + 30): unit DC gain, corner well above the
    w1_den: [1.0, 30.0]                         # ~2 rad/s crossover, filters the servo commands
    margin_fraction: 0.95                       # central controller at gamma = gamma_min / 0.95
  observer:
    # Paper 001 has no observer. Its loop is soft at low frequency (K(0) = 0.56 1/s^2 with the paper's
    # w2: a 0.16 rad/s^2 disturbance leaves 0.3 rad), so the motors' 20 ms lag and the servos' travel
    # at every change of acceleration move the attitude by up to 0.1 rad on a mission leg. With paper
    # 000's NDOB on, the same leg holds 0.005 rad. On by default; --ndob off (NDOB_EN 0) flies the
    # paper's design bare, as the p001-hover scenario does.
    name: ndob
    enabled: true
    gains: [30.0, 30.0, 30.0, 30.0, 30.0, 30.0]
    max_estimate: [5.0, 5.0, 8.0, 10.0, 10.0, 10.0]
  allocator:
    name: tilt_inverse_map                      # rho -> (omega, alpha), ERRATA's inverse map
    low_speed_rad_s: 30.0                       # below this an arm keeps its tilt (its angle is undefined)
  guidance:
    position_bandwidth_rad_s: 3.0
    attitude_bandwidth_rad_s: 4.0
    max_speed_m_s: 2.0
    max_accel_m_s2: 3.0
    # the servos tilt the thrust to accelerate sideways: the lateral force may change only as fast
    # as they turn (4.4 rad/s on ~4 N per arm ~ 15 m/s^3 on 1.2 kg); beyond it the allocation is
    # rate-limited and the vehicle yaws away
    max_jerk_m_s3: 8.0
    max_rate_rad_s: 1.0
    max_ang_accel_rad_s2: 3.0
    takeoff_altitude_m: 2.5
    takeoff_speed_m_s: 1.5
    land_speed_m_s: 0.7
    max_tilt_setpoint_rad: 0.6
  failsafe:
    offboard_loss_timeout_s: 1.0  # PX4's COM_OF_LOSS_T default
    # crash and flip detection (autopilot/failsafes.py): disarm, STATUSTEXT, ON_GROUND
    crash_check: true                  # FS_CRASH_CHECK (ArduPilot's)
    crash_angle_deg: 30.0              # FS_CRASH_ANG: thrust axis off the commanded one (ArduPilot's 30 deg)
    crash_speed_m_s: 1.0               # FS_CRASH_SPD: "not moving" below this
    crash_position_error_m: 1.0        # FS_CRASH_POS: off the position reference (below it, at the ground)
    crash_time_s: 2.0                  # FS_CRASH_T (ArduPilot's 2 s)
    flip_roll_deg: 60.0                # FD_FAIL_R (PX4's): flipped at the ground
    flip_pitch_deg: 60.0               # FD_FAIL_P
    flip_roll_time_s: 0.3              # FD_FAIL_R_TTRI
    flip_pitch_time_s: 0.3             # FD_FAIL_P_TTRI
    # ground-station link loss: no GCS HEARTBEAT for this long (after one was heard) -> action
    gcs_loss_timeout_s: 10.0           # COM_DL_LOSS_T (PX4's 10 s)
    gcs_loss_action: 2                 # NAV_DLL_ACT: 0 none, 1 hold, 2 return, 3 land

simulation:
  physics_rate_hz: 1000
  sensor_noise:
    accel_std_mps2: 0.02
    gyro_std_rad_s: 0.002
    mag_std_gauss: 0.001
    baro_std_m: 0.02
    gps_std_m: 0.01
  # realistic sensors (simulator/sensors.py: datasheet defaults of an ICM-42688-P IMU, LIS3MDL
  # compass, MS5611 barometer, u-blox M8N GPS at 10 Hz with 120 ms latency); they replace
  # sensor_noise. The `ekf` estimator (EST_TYPE 2) flies on them; ground_truth ignores them.
  sensors: {}
  disturbance:
    profile: paper000_eq40
    windows_s: []
