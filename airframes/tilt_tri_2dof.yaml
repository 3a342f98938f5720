# Paper 000 (Wang, Zhu, Zhang 2020): over-actuated tilting tri-rotor, 9 inputs.
# Frames: body FRD (x forward, y right, z down), earth NED. Arm 1 points forward, arms 2 and 3
# at +120 deg and -120 deg (eq. 23 of the paper, checked in tests/test_model_consistency.py).
# Each arm carries a coaxial pair of counter-rotating propellers driven at one speed, so the
# pair's drag torques cancel; its thrust F_i = 2 k_f w_i^2 acts along the tilted rotor axis.
name: tilt_tri_2dof
description: Over-actuated tilting tri-rotor (paper 000), thrust + two tilts per arm

capabilities:                                   # read by commander, guidance and the GCS handlers
  hover: true
  independent_attitude: true                    # 9 inputs: attitude held independently of position
  circle_motion: false

vehicle:
  mass_kg: 1.5
  inertia_kgm2: [0.11586, 0.11584, 0.22980]   # principal, body FRD
  gravity_mps2: 9.81
  gear_height_m: 0.10                          # height of the centre of mass when resting on the ground

motor:                                          # every BLDC of this airframe
  thrust_coefficient: 3.16629e-6                # k_f [N/(rad/s)^2] per propeller: pair at 12000 rpm gives 10 N
  drag_coefficient: 5.0e-8                      # k_t [N m/(rad/s)^2] per propeller
  max_speed_rad_s: 1256.637                     # 12000 rpm
  time_constant_s: 0.01                         # first-order lag of the speed loop (see README: paper PID)
  slew_limit_rad_s2: 25000.0                    # largest speed change per second (0 to full in 50 ms)

servo:                                          # every tilt servo of this airframe
  min_rad: -1.5707963
  max_rad: 1.5707963
  rate_limit_rad_s: 4.3633231                   # 60 deg per 0.24 s, ArduPilot SITL's default
  delay_s: 0.0

rotors:
  - name: arm1
    position_frd_m: [0.413, 0.0, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]           # at zero tilt: up
    propellers: [1, -1]                         # spin direction of each propeller (+1: about the thrust axis)
    tilt_joints:                                # first joint sits on the arm, the second rides on the first
      - {name: alpha, axis_frd: [0.0, -1.0, 0.0]}      # tilts thrust outward along the arm
      - {name: beta, axis_frd: [1.0, 0.0, 0.0]}        # tilts thrust sideways (tangential)
  - name: arm2
    position_frd_m: [-0.2065, 0.3576684918, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]
    propellers: [1, -1]
    tilt_joints:
      - {name: alpha, axis_frd: [0.8660254038, 0.5, 0.0]}
      - {name: beta, axis_frd: [-0.5, 0.8660254038, 0.0]}
  - name: arm3
    position_frd_m: [-0.2065, -0.3576684918, 0.0]
    thrust_axis_frd: [0.0, 0.0, -1.0]
    propellers: [1, -1]
    tilt_joints:
      - {name: alpha, axis_frd: [-0.8660254038, 0.5, 0.0]}
      - {name: beta, axis_frd: [-0.5, -0.8660254038, 0.0]}

# HIL_ACTUATOR_CONTROLS channel map. Motors: 0..1 = speed / max_speed. Servos: -1..1 = angle / max_rad.
outputs:
  - {channel: 0, actuator: arm1.motor}
  - {channel: 1, actuator: arm2.motor}
  - {channel: 2, actuator: arm3.motor}
  - {channel: 3, actuator: arm1.alpha}
  - {channel: 4, actuator: arm2.alpha}
  - {channel: 5, actuator: arm3.alpha}
  - {channel: 6, actuator: arm1.beta}
  - {channel: 7, actuator: arm2.beta}
  - {channel: 8, actuator: arm3.beta}

autopilot:
  loop_rate_hz: 250
  estimator:
    # ekf (EST_TYPE 2) on the simulated sensors, as PX4 flies on EKF2; ground_truth (EST_TYPE 0,
    # tri-sil --estimator ground_truth) on the simulator's truth, with optional added noise:
    name: ekf
    position_noise_m: 0.0
    attitude_noise_rad: 0.0
  controller:
    name: feedback_linearization
    # eq. (22): V_i = yddot_d - sigma_i1 (ydot - ydot_d) - sigma_i2 (y - y_d), order x y z roll pitch yaw
    sigma1: [6.0, 6.0, 2.0, 3.0, 3.0, 3.0]
    sigma2: [12.0, 5.0, 1.0, 3.0, 3.0, 3.0]
  observer:
    name: ndob
    enabled: true
    # lambda_i of eq. (34). The paper uses 10; we use 30 (time constant 33 ms, lambda dt = 0.12 at
    # 250 Hz): with 10, each on/off step of eq. (40) leaves a transient (z +5 cm after switch-off,
    # decaying with the slow z gains) that alone breaks exp1's bounds (README, "Paper 000").
    gains: [30.0, 30.0, 30.0, 30.0, 30.0, 30.0]
    max_estimate: [5.0, 5.0, 8.0, 10.0, 10.0, 10.0] # clamp, m/s^2 and rad/s^2
  allocator:
    name: reversible_mapping_wpinv
    weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # W of eq. (29), per component of C
    low_thrust_N: 0.05                                      # below this, tilts keep their last value
    max_iterations: 40                                      # null-space projections when the pseudo-inverse is infeasible
  guidance:
    position_bandwidth_rad_s: 2.0       # third-order reference model that smooths step setpoints
    attitude_bandwidth_rad_s: 3.0
    max_speed_m_s: 2.0
    max_accel_m_s2: 3.0
    max_rate_rad_s: 1.0
    max_ang_accel_rad_s2: 3.0
    takeoff_altitude_m: 2.5
    takeoff_speed_m_s: 1.5             # PX4's MPC_TKO_SPEED
    land_speed_m_s: 0.7                # PX4's MPC_LAND_SPEED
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
  disturbance:                          # eq. (40) of paper 000: accelerations on u, v, w, p, q, r
    profile: paper000_eq40
    windows_s: []                        # [[start, end], ...] in sim time; a fault command toggles it too
