<?xml version="1.0"?>
<!--
  trirotor-sil MAVLink dialect (see DESIGN.md section 6).

  Adds what common.xml cannot express for tilting tri-rotor airframes: per-rotor commanded versus
  measured actuator state, control-allocation status, disturbance estimate, controller status and
  simulator fault injection / truth.

  Message ids 23000-23007 are a private block that clashes with no message in pymavlink's all.xml
  or anything it includes (tests/test_dialect.py checks this by parsing the XML, not by a list).

  Names are an interface: other modules code against them. Do not rename; append new fields only as
  <extensions> and new messages with new ids.

  After editing, regenerate the Python module with:  python -m mavlink_dialect.generate
-->
<mavlink>
  <!-- development.xml = common.xml + the standard-modes messages (AVAILABLE_MODES, CURRENT_MODE) that QGC asks for -->
  <include>development.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="TRI_FAULT_TYPE">
      <description>Simulator fault / disturbance injected by TRI_SIM_FAULT. Bit n of TRI_SIM_STATUS.faults_active is set while fault type n is active.</description>
      <entry value="0" name="TRI_FAULT_CLEAR_ALL">
        <description>Clear every injected fault (index, value and enable are ignored). Restores nominal motors, servos, no wind and the disturbance profile off.</description>
      </entry>
      <entry value="1" name="TRI_FAULT_DISTURBANCE_PROFILE">
        <description>Switch the airframe's lumped disturbance profile (paper 000 eq. 40) on (enable=1) or off (enable=0). value: the sim time (s) taken as t = 0 of the profile when switching on (0: the sim clock), so a scenario can replay the paper's time axis. index is ignored.</description>
      </entry>
      <entry value="2" name="TRI_FAULT_MOTOR_EFFICIENCY">
        <description>Scale one rotor's thrust: index = rotor (0-based), value = efficiency 0..1 (1 = nominal, 0 = dead motor). enable=0 restores the nominal efficiency.</description>
      </entry>
      <entry value="3" name="TRI_FAULT_SERVO_STUCK">
        <description>Stick one servo: index = output channel (0-based), enable=1 = stuck at its current angle, enable=0 = released. value is ignored.</description>
      </entry>
      <entry value="4" name="TRI_FAULT_WIND">
        <description>Constant wind: value = wind speed in m/s blowing from north (i.e. towards south), enable=1 on, enable=0 off. index is ignored.</description>
      </entry>
      <entry value="5" name="TRI_FAULT_GPS_LOSS">
        <description>The GPS receiver loses its fix (HIL_GPS fix_type 0, no position) while enable=1; enable=0 gives it back. index and value are ignored.</description>
      </entry>
      <entry value="6" name="TRI_FAULT_MAG_DISTURBANCE">
        <description>A magnetic disturbance added to every magnetometer reading while enable=1: value = field strength in gauss, index = body FRD axis it points along (0 x, 1 y, 2 z). enable=0 removes it.</description>
      </entry>
      <entry value="7" name="TRI_FAULT_BARO_STEP">
        <description>A step of value metres on the barometric altitude while enable=1 (a gust on the static port); enable=0 removes it. index is ignored.</description>
      </entry>
    </enum>
    <enum name="TRI_CONTROLLER_TYPE">
      <description>Flight controller law running in the autopilot.</description>
      <entry value="1" name="TRI_CONTROLLER_FEEDBACK_LINEARIZATION">
        <description>Feedback-linearization controller.</description>
      </entry>
      <entry value="2" name="TRI_CONTROLLER_PID">
        <description>Cascaded PID controller.</description>
      </entry>
      <entry value="3" name="TRI_CONTROLLER_HINF_LOOP_SHAPING">
        <description>H-infinity loop-shaping controller.</description>
      </entry>
      <entry value="4" name="TRI_CONTROLLER_OUTPUT_ZEROING">
        <description>Output-zeroing controller.</description>
      </entry>
    </enum>
    <enum name="MAV_CMD">
      <!-- 47000-47099: trirotor-sil commands, a block no MAV_CMD in pymavlink's all.xml uses (tests/test_dialect.py checks) -->
      <entry value="47000" name="MAV_CMD_TRI_DO_SET_ATTITUDE" hasLocation="false" isDestination="false">
        <description>Set the body attitude held from now on, independently of the position (over-actuated airframes). In a mission it holds on the following legs until the next such item or a landing; as a command it applies in the current mode. Roll and pitch beyond the airframe's tilt limit are refused.</description>
        <param index="1" label="Roll" units="deg">Roll angle.</param>
        <param index="2" label="Pitch" units="deg">Pitch angle.</param>
        <param index="3" label="Yaw" units="deg">Yaw angle (heading, 0 = north). NaN: keep the current yaw goal.</param>
        <param index="4">Empty.</param>
        <param index="5">Empty.</param>
        <param index="6">Empty.</param>
        <param index="7">Empty.</param>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="23000" name="TRI_LOCAL_TRUTH">
      <description>Simulator ground truth of the vehicle's local position and velocity (NED, relative to the simulation origin). Sent by the simulator; never an estimate.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (simulation time since start).</field>
      <field type="float" name="x" units="m">True X position (north), NED.</field>
      <field type="float" name="y" units="m">True Y position (east), NED.</field>
      <field type="float" name="z" units="m">True Z position (down), NED.</field>
      <field type="float" name="vx" units="m/s">True X velocity (north), NED.</field>
      <field type="float" name="vy" units="m/s">True Y velocity (east), NED.</field>
      <field type="float" name="vz" units="m/s">True Z velocity (down), NED.</field>
      <field type="uint8_t" name="on_ground">1 if the vehicle is in contact with the ground, 0 otherwise.</field>
      <extensions/>
      <field type="float[4]" name="q">True attitude quaternion (w, x, y, z), body FRD to NED. The autopilot relays this message to ground stations (stream TRI_LOCAL_TRUTH), so the estimate (LOCAL_POSITION_NED, ATTITUDE, ODOMETRY) can be compared with the truth.</field>
      <field type="float" name="rollspeed" units="rad/s">True body roll rate (about body x, FRD). With q, this message carries the whole ground-truth state every period; HIL_STATE_QUATERNION (integer position and velocity) then only comes every 25th period.</field>
      <field type="float" name="pitchspeed" units="rad/s">True body pitch rate (about body y, FRD).</field>
      <field type="float" name="yawspeed" units="rad/s">True body yaw rate (about body z, FRD).</field>
    </message>
    <message id="23001" name="TRI_ACTUATOR_STATE">
      <description>Per-arm actuator state, commanded versus measured. Index i of every array is arm/rotor i. Entries for joints the airframe does not have are NaN.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="float[3]" name="rotor_speed_cmd" units="rad/s">Commanded rotor speed per arm.</field>
      <field type="float[3]" name="rotor_speed" units="rad/s">Measured rotor speed per arm.</field>
      <field type="float[3]" name="thrust_cmd" units="N">Commanded rotor thrust per arm.</field>
      <field type="float[3]" name="thrust" units="N">Measured (or simulated) rotor thrust per arm.</field>
      <field type="float[3]" name="tilt_a_cmd" units="rad">Commanded tilt angle of the first tilt joint per arm, NaN where the airframe has no such joint.</field>
      <field type="float[3]" name="tilt_a" units="rad">Measured tilt angle of the first tilt joint per arm, NaN where the airframe has no such joint.</field>
      <field type="float[3]" name="tilt_b_cmd" units="rad">Commanded tilt angle of the second tilt joint per arm, NaN where the airframe has no such joint.</field>
      <field type="float[3]" name="tilt_b" units="rad">Measured tilt angle of the second tilt joint per arm, NaN where the airframe has no such joint.</field>
      <field type="float[3]" name="motor_torque_cmd" units="N.m">Commanded motor torque per arm, NaN where unused.</field>
    </message>
    <message id="23002" name="TRI_ALLOCATION_STATUS">
      <description>Control-allocation status: the body wrench asked of the allocator versus the wrench the chosen actuator outputs produce.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="float[6]" name="wrench_requested">Requested body wrench, body FRD: force X, Y, Z [N] then moment L, M, N [N.m]. Mixed units, hence no units attribute.</field>
      <field type="float[6]" name="wrench_achieved">Achieved body wrench, body FRD: force X, Y, Z [N] then moment L, M, N [N.m]. Mixed units, hence no units attribute.</field>
      <field type="uint16_t" name="saturated" display="bitmask">Bitmask over output channels: bit n set = output channel n is at a limit.</field>
      <field type="uint16_t" name="active" display="bitmask">Bitmask over output channels: bit n set = output channel n is in use.</field>
      <field type="uint8_t" name="iterations">Number of allocator solver iterations used for this solution.</field>
      <field type="uint8_t" name="feasible">1 if the requested wrench was achievable within actuator limits, 0 otherwise.</field>
    </message>
    <message id="23003" name="TRI_DISTURBANCE_ESTIMATE">
      <description>Lumped disturbance estimate from the autopilot's disturbance observer.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="float[6]" name="d">Estimated disturbance as body accelerations: on u, v, w [m/s/s] then on p, q, r [rad/s/s]. Mixed units, hence no units attribute.</field>
      <field type="uint8_t" name="enabled">1 if the disturbance observer is enabled (its estimate is fed back), 0 otherwise.</field>
    </message>
    <message id="23004" name="TRI_CONTROLLER_STATUS">
      <description>Flight-controller tracking errors and robustness margin.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="float[3]" name="pos_err" units="m">Position error X, Y, Z (NED), estimate minus setpoint.</field>
      <field type="float[3]" name="vel_err" units="m/s">Velocity error X, Y, Z (NED), estimate minus setpoint.</field>
      <field type="float[3]" name="att_err" units="rad">Attitude error roll, pitch, yaw, estimate minus setpoint.</field>
      <field type="float" name="robust_margin">Robust stability margin of the active controller (e.g. H-infinity loop-shaping epsilon), dimensionless; NaN when not applicable.</field>
      <field type="uint8_t" name="controller" enum="TRI_CONTROLLER_TYPE">Active controller law.</field>
    </message>
    <message id="23005" name="TRI_SIM_FAULT">
      <description>Command to the simulator: inject or clear a fault / disturbance. Meaning of index, value and enable depends on the fault type (see TRI_FAULT_TYPE).</description>
      <field type="uint8_t" name="target_system">System ID of the simulator.</field>
      <field type="uint8_t" name="target_component">Component ID of the simulator.</field>
      <field type="uint8_t" name="fault" enum="TRI_FAULT_TYPE">Fault type.</field>
      <field type="uint8_t" name="index">Rotor or output channel the fault applies to (0-based), where the fault type uses it.</field>
      <field type="float" name="value">Fault value (efficiency 0..1, wind speed in m/s, ...), where the fault type uses it.</field>
      <field type="uint8_t" name="enable">1 = inject / enable, 0 = remove / disable.</field>
    </message>
    <message id="23006" name="TRI_SIM_STATUS">
      <description>Simulator status: active faults and the disturbance actually applied (truth).</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (simulation time since start).</field>
      <field type="uint32_t" name="faults_active" display="bitmask">Bitmask: bit n set = fault type n (TRI_FAULT_TYPE) is active.</field>
      <field type="uint8_t" name="disturbance_active">1 if the disturbance profile is being applied, 0 otherwise.</field>
      <field type="float[6]" name="disturbance">Applied disturbance (truth) as body accelerations: on u, v, w [m/s/s] then on p, q, r [rad/s/s], same as TRI_DISTURBANCE_ESTIMATE.d. Mixed units, hence no units attribute.</field>
      <field type="float" name="real_time_factor">Simulation time advanced per wall-clock time (1 = real time), dimensionless.</field>
    </message>
    <message id="23007" name="TRI_CIRCLE_STATUS">
      <description>Circle motion by discrete output zeroing (paper 002): the controller's outputs and the revolution-angle plan. Sent only by an airframe that flies circle motion.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="float[3]" name="h" units="m">Output functions h = position - reference (eq. 24), NED: x, y, z.</field>
      <field type="float" name="e" units="rad">Rotation minus revolution angle, e = Psi - (Theta + pi), wrapped: 0 when the front faces the centre (eq. 22).</field>
      <field type="float" name="e_dot" units="rad/s">Its rate, Psi' - Theta' (eq. 23).</field>
      <field type="float" name="theta_d_dot" units="rad/s">Planned revolution rate now, the derivative of the plan of eq. (36); positive clockwise seen from above.</field>
      <field type="float" name="u_v" units="rad/s">End rate of the current plan, the virtual input of eq. (38).</field>
      <field type="float" name="radius" units="m">Radius of the circle asked for; NaN when no circle is flown.</field>
      <field type="uint8_t" name="step">0: no circle; 1: the 1st step alone (position on the circle); 2: the 2nd step too (the front turned to the centre).</field>
    </message>
    <message id="23008" name="TRI_ACTUATOR_HEALTH">
      <description>Actuator health as the autopilot estimates it from TRI_ACTUATOR_STATE (commanded versus measured rotor speed or torque, servo angle), as the allocator uses it, and what the allocation gives up because of it.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot / simulation start).</field>
      <field type="uint64_t" name="changed_usec" units="us">Time of the last change of this health (same clock); 0 if it never changed.</field>
      <field type="float[16]" name="efficiency">Per output channel: a motor's efficiency, delivered over commanded thrust (speed motors) or torque (torque motors), 1 healthy, 0 dead; NaN for channels that drive no motor.</field>
      <field type="float[16]" name="stuck_angle" units="rad">Per output channel: the angle a stuck tilt servo is stuck at; NaN for a servo that moves and for channels that drive no servo.</field>
      <field type="uint16_t" name="stuck" display="bitmask">Bitmask over output channels: bit n set = the servo on channel n is stuck.</field>
      <field type="uint16_t" name="dead" display="bitmask">Bitmask over output channels: bit n set = the motor on channel n is dead.</field>
      <field type="uint8_t" name="axes_given_up" display="bitmask">Bitmask over the body wrench axes X, Y, Z, L, M, N (bits 0..5): the current allocation does not achieve the requested wrench on this axis (see TRI_ALLOCATION_STATUS).</field>
      <field type="uint8_t" name="axes_lost" display="bitmask">Bitmask over the body wrench axes X, Y, Z, L, M, N (bits 0..5): with this health, the best allocation of the level hover wrench misses this axis.</field>
      <field type="uint8_t" name="uncontrollable">1 if the allocation cannot balance the vehicle any more with this health (an axis of its first priority, vertical thrust, roll or pitch, is lost at hover), 0 otherwise.</field>
    </message>
    <!-- PROTOCOL_VERSION is mavlink/mavlink's (minimal.xml, later common.xml), absent from the ArduPilot copy of the
         XML that pymavlink ships; copied here field for field so its CRC extra (217) matches QGC and MAVSDK. -->
    <message id="300" name="PROTOCOL_VERSION">
      <description>Version and capability of protocol version. This message can be requested with MAV_CMD_REQUEST_MESSAGE and is used as part of the handshaking to establish which MAVLink version should be used on the network. Every node should respond to a request for PROTOCOL_VERSION to enable the handshaking. Library implementers should consider adding this into the default decoding state machine to allow the protocol core to respond directly.</description>
      <field type="uint16_t" name="version">Currently active MAVLink version number * 100: v1.0 is 100, v2.0 is 200, etc.</field>
      <field type="uint16_t" name="min_version">Minimum MAVLink version supported</field>
      <field type="uint16_t" name="max_version">Maximum MAVLink version supported (set to the same value as version by default)</field>
      <field type="uint8_t[8]" name="spec_version_hash">The first 8 bytes (not characters printed in hex!) of the git hash.</field>
      <field type="uint8_t[8]" name="library_version_hash">The first 8 bytes (not characters printed in hex!) of the git hash.</field>
    </message>
    <!-- EKF_STATUS_REPORT is ArduPilot's (ardupilotmega.xml), copied here field for field (its CRC extra, 71, is
         ArduPilot's: tests/test_dialect.py compares it) so that a ground station speaking ArduPilot's numbers gets
         the EKF health it waits for (DroneKit's is_armable, MAVProxy's and Mission Planner's EKF indicator); the
         flags are EKF_STATUS_FLAGS' values, which the autopilot defines where it builds the message. -->
    <message id="193" name="EKF_STATUS_REPORT">
      <description>EKF Status message including flags and variances.</description>
      <field type="uint16_t" name="flags">Flags.</field>
      <field type="float" name="velocity_variance">Velocity variance.</field>
      <field type="float" name="pos_horiz_variance">Horizontal Position variance.</field>
      <field type="float" name="pos_vert_variance">Vertical Position variance.</field>
      <field type="float" name="compass_variance">Compass variance.</field>
      <field type="float" name="terrain_alt_variance">Terrain Altitude variance.</field>
      <extensions/>
      <field type="float" name="airspeed_variance">Airspeed variance.</field>
    </message>
  </messages>
</mavlink>
