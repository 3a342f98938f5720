"""tri-sim: the physics process (vehicle model, actuators, environment, sensors, sim link).

Layout, one concern per module: ``rigid_body`` (6-DOF RK4), ``rotor_kinematics`` (wrench from
the airframe geometry), ``actuators`` (BLDC and servos), ``environment`` (ground, disturbance,
wind), ``sensors``, ``vehicle`` (the composition), ``messages`` (outgoing MAVLink),
``faults`` (TRI_SIM_FAULT), ``sim_link`` (transport + framing), ``lockstep`` (the loop) and
``main`` (the ``tri-sim`` command).
"""
