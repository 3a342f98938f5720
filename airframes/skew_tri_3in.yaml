# Paper 002 (Kataoka, Sekiguchi, Sampei): three rotors on three mutually orthogonal skew axes, no
# servos; the inputs are the three motor torques. No hover equilibrium; it flies "circle motion".
# The model is derived in docs/models/skew_tri_3in.md. Body axes: FRD with z down through the
# diagonal of the paper's frame, so the paper's "posture upward" ((1,1,1) up) is level and its
# rotation angle Psi is the yaw; forward is the horizontal direction of rotor 1's arm. Rotor i sits
# on one axis of the paper's frame at 0.15 m and thrusts along the next (eq. 1-2, ERRATA).
# Table III gives m = 0.30 kg, |r_i| = 0.15 m, g = 9.8; the rest is ours (docs/models/skew_tri_3in.md).
name: skew_tri_3in
description: Three-input skew tri-rotor (paper 002), motor torques only, circle motion

capabilities:
  hover: false
  independent_attitude: false
  circle_motion: true
  no_hover_reason: "no hover equilibrium on this airframe (3 inputs)"

vehicle:
  mass_kg: 0.30
  inertia_kgm2: [1.6e-3, 1.6e-3, 1.6e-3]        # J_r, rotors locked: isotropic (three equal orthogonal arms)
  gravity_mps2: 9.8
  gear_height_m: 0.10
  angular_damping_nms: [0.05, 0.05, 0.05]      # D_r, viscous body drag (the paper's assumption 4)

motor:
  kind: torque                                  # channel -1..1 = torque / max_torque, both directions
  thrust_coefficient: 1.7e-6                    # k_p: T = k_p sgn(w) w^2 (eq. 2)
  rotor_inertia_kgm2: 2.0e-5                    # J_p
  rotor_viscosity_nms: 2.8e-4                   # D_p: the air's torque -D_p w on the rotor
  max_torque_nm: 0.5
  torque_slew_nm_s: 50.0
  max_speed_rad_s: 2000.0                       # normalisation of telemetry; the drag bounds the speed

rotors:
  - name: rotor1
    position_frd_m: [0.1224745, 0.0, -0.0866025]
    thrust_axis_frd: [-0.4082483, -0.7071068, -0.5773503]
    propellers: [1]
  - name: rotor2
    position_frd_m: [-0.0612372, -0.1060660, -0.0866025]
    thrust_axis_frd: [-0.4082483, 0.7071068, -0.5773503]
    propellers: [1]
  - name: rotor3
    position_frd_m: [-0.0612372, 0.1060660, -0.0866025]
    thrust_axis_frd: [0.8164966, 0.0, -0.5773503]
    propellers: [1]

outputs:
  - {channel: 0, actuator: rotor1.motor}
  - {channel: 1, actuator: rotor2.motor}
  - {channel: 2, actuator: rotor3.motor}

autopilot:
  loop_rate_hz: 250
  estimator:
    # ekf (EST_TYPE 2) on the simulated sensors, as PX4 flies on EKF2; ground_truth (EST_TYPE 0,
    # tri-sil --estimator ground_truth) on the simulator's truth, with optional added noise:
    name: ekf
    position_noise_m: 0.0
    attitude_noise_rad: 0.0
  controller:
    name: discrete_output_zeroing
    lq_q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 100.0, 1.0, 1.0]   # Table IV
    lq_r: [1.0, 1.0, 1.0]
    update_interval_s: 1.0                      # t_{k+1} - t_k
    kp: 0.01                                    # eq. (38)
    ki: 0.001
    first_step_s: 5.0                           # 1st step only for the first 5 s of a circle
  observer:
    name: none
  allocator:
    name: rotor_torque
  guidance:
    position_bandwidth_rad_s: 1.5
    attitude_bandwidth_rad_s: 2.0
    max_speed_m_s: 1.0
    max_accel_m_s2: 1.5
    max_rate_rad_s: 1.0
    max_ang_accel_rad_s2: 3.0
    takeoff_altitude_m: 3.0
    takeoff_speed_m_s: 0.8
    land_speed_m_s: 0.5
    max_tilt_setpoint_rad: 0.0                  # its attitude is not commandable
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
    gcs_loss_action: 2                 # NAV_DLL_ACT: 0 none, 1 hold (its circle), 2 return (circle home, land), 3 land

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
    profile: none
    windows_s: []
