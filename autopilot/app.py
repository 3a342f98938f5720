"""The autopilot: one fixed-rate tick that runs the whole pipeline.

    control (the critical path, what the simulator waits for):
    sim messages -> estimator -> state -> commander, missions
    navigator -> trajectory setpoint -> controller (+ NDOB estimate) -> wrench U
    -> allocator -> actuator setpoint -> output map -> 16 channels -> HIL_ACTUATOR_CONTROLS
    serve (after the answer, while the simulator integrates the period):
    telemetry of the period -> GCS messages (drained at this loop boundary) -> commander / navigator goals

The same tick runs in lockstep (driven by HIL_SENSOR) and on the wall clock (driven by a timer).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any

import autopilot.gcs.services  # noqa: F401  (fills HANDLERS, COMMANDS, STREAMS, TICK_HOOKS)
import autopilot.stages  # noqa: F401  (fills the registries)
from airframes import Airframe
from autopilot.commander import Commander
from autopilot.control.base import NO_DISTURBANCE, Disturbance
from autopilot.gcs.handlers import HANDLERS
from autopilot.gcs.link import COMPID, SYSID, GcsLink
from autopilot.gcs.manual_control import ManualControl
from autopilot.gcs.mode_style import ModeStyles
from autopilot.gcs.telemetry import TelemetryScheduler, peer_variants
from autopilot.gcs.tick_hooks import TICK_HOOKS
from autopilot.guidance.circle_motion import make_circle_motion
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.guidance.navigator import Navigator
from autopilot.health import HealthMonitor
from autopilot.mission.fence import Geofence
from autopilot.mission.legs import Speeds, fly_to
from autopilot.mission.rally import RallyPoints
from autopilot.mission.service import MissionService
from autopilot.modes import FlightMode
from autopilot.output_map import DISARMED_CHANNELS, OutputMap
from autopilot.params import build_param_store
from autopilot.params.protocol import ParamService
from autopilot.registry import ALLOCATORS, CONTROLLERS, ESTIMATORS, OBSERVERS
from autopilot.stage_checks import check_stages
from autopilot.types import ZERO_WRENCH, AllocationResult, TrajectorySetpoint, VehicleState, Wrench
from mavlink_dialect import mavlink as ml

DEFAULT_HOME = (47.397742, 8.545594, 0.0)  # lat, lon (deg), alt (m AMSL): PX4 SITL's, at sea level


class Autopilot:
    sysid = SYSID
    compid = COMPID

    def __init__(self, airframe: Airframe, gcs: GcsLink, seed: int = 0,
                 home: tuple[float, float, float] = DEFAULT_HOME, observer_enabled: bool | None = None,
                 controller_name: str | None = None, params_file: Path | None = None,
                 estimator_name: str | None = None) -> None:
        cfg = airframe.autopilot
        self.airframe = airframe
        self.gcs = gcs
        self.sysid = gcs.sysid  # tri-autopilot --sysid: GcsLink packs every frame with it
        self.home = home
        self.reproducible = False  # tri-autopilot --reproducible: no wall-clock value reaches the outputs
        self.loop_rate_hz = cfg.loop_rate_hz
        self.dt = 1.0 / cfg.loop_rate_hz
        self._seed = seed
        self.estimator = self.make_estimator(estimator_name or cfg.estimator["name"])
        self.controller = CONTROLLERS.create(controller_name or cfg.controller["name"], airframe, cfg.controller)
        check_stages(self.controller, self.estimator)
        obs_cfg = dict(cfg.observer)
        if observer_enabled is not None:
            obs_cfg["enabled"] = observer_enabled
        self.observer = OBSERVERS.create(cfg.observer["name"], airframe, obs_cfg)
        self.allocator = ALLOCATORS.create(cfg.allocator["name"], airframe, cfg.allocator)
        self.health = HealthMonitor(airframe, self._notify)  # actuator health from TRI_ACTUATOR_STATE
        self.output = OutputMap(airframe)
        self._neutral_channels = self.output.channels_neutral  # motors 0, tilts at 0 rad
        self.channel_kinds = {o.channel: o.kind for o in airframe.outputs}
        self.navigator = Navigator(cfg.guidance)
        self.commander = Commander(self.navigator, cfg.guidance, cfg.failsafe,
                                   airframe.vehicle.gear_height_m, self._notify, airframe.capabilities)
        self.commander.health = self.health  # its verdict (uncontrollable, reason) drives the failsafes
        self.commander.estimator = self.estimator  # arming checks, GPS and position-loss failsafes
        self.commander.ardupilot_names = self._asker_speaks_ardupilot  # how its refusals name the modes
        self.last_truth: Any = None  # the simulator's TRI_LOCAL_TRUTH, relayed to ground stations
        self.last_gps: Any = None  # the simulator's HIL_GPS: GPS_RAW_INT (gcs/gps_telemetry.py)
        self.mission = MissionService(self)  # missions, RTL, orbit, reposition
        self.fence = Geofence(self)  # the uploaded geofence and its breach action (mission/fence.py)
        self.terminated = False  # flight termination (gcs/commands.py terminate): no arming until a reboot
        self.reboot_requested = False  # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN accepted: the runner reboots (reboot.py)
        self.circles = make_circle_motion(airframe, self.commander, self._notify)  # None: it can hover
        self.rally = RallyPoints(self)  # where a return lands (mission/rally.py): after the mission and circles
        self.telemetry = TelemetryScheduler()
        self.counters: Counter[str] = Counter()
        self.last_reject_notice_t = -1e9
        self.sim_outbox: list[Any] = []
        self._feedback_inbox: list[Any] = []  # TRI_ACTUATOR_STATE since the last serve()
        self.announced_mode: FlightMode | None = None  # the CURRENT_MODE last sent (gcs/standard_modes.py)

        self.time_usec = 0
        self.t = 0.0
        self.state: VehicleState = self.estimator.estimate(0.0)
        self.trajectory: TrajectorySetpoint | None = None
        self.disturbance: Disturbance = NO_DISTURBANCE
        self.last_allocation: AllocationResult | None = None
        self.applied: Wrench = ZERO_WRENCH
        self.controls: list[float] = list(DISARMED_CHANNELS)
        self.actuator_feedback: Any = None
        self.load_permille = 0.0
        self._pending_position: PositionGoal | None = None
        self._pending_attitude: AttitudeGoal | None = None
        self.gcs_outbox: list[Any] = []  # answers to this tick's requests, sent after its COMMAND_ACKs
        self.current_message: Any = None  # the ground-station message being handled
        self.mode_styles = ModeStyles()  # PX4 or ArduPilot mode numbers, per client
        g = cfg.guidance
        self.manual = ManualControl(float(g["max_speed_m_s"]), float(g["takeoff_speed_m_s"]),
                                    float(g["land_speed_m_s"]))  # sticks (gcs/manual_control.py)
        # parameters last: they bind to the stages above; the overlay (None: none) applies through them,
        # except what a command-line flag decided
        self.params = ParamService(build_param_store(self, params_file))
        self.params.store.load_overlay(skip={n for n, flag in (("CTRL_TYPE", controller_name),
                                                               ("NDOB_EN", observer_enabled),
                                                               ("EST_TYPE", estimator_name)) if flag is not None})

    # --- properties the telemetry reads ----------------------------------------------------

    @property
    def time_boot_ms(self) -> int:
        return (self.time_usec // 1000) & 0xFFFFFFFF

    @property
    def estimator_valid(self) -> bool:
        return bool(self.estimator.valid)

    @property
    def estimator_healthy(self) -> bool:
        return bool(getattr(self.estimator, "healthy", self.estimator.valid))

    def landed_state(self) -> int:
        st = self.commander.status
        if not st.flying:
            return ml.MAV_LANDED_STATE_ON_GROUND
        if self.commander.taking_off:
            return ml.MAV_LANDED_STATE_TAKEOFF
        if st.mode == FlightMode.AUTO_LAND or self.commander.landing:
            return ml.MAV_LANDED_STATE_LANDING
        return ml.MAV_LANDED_STATE_IN_AIR

    def make_estimator(self, name: str) -> Any:
        """A new estimator of that registered name (home with its altitude: the EKF's baro datum).
        One that can split its period (``settle_later``, the EKF) leaves what the control step does not
        read for serve(); any other (the truth, a plug-in) does all its work as its messages come."""
        cfg = self.airframe.autopilot.estimator
        est = ESTIMATORS.create(name, self.airframe, cfg, seed=self._seed, home_lat_lon=self.home)
        if hasattr(est, "settle_later"):
            est.settle_later = True
        return est

    def select_estimator(self, name: str) -> None:
        """EST_TYPE, disarmed: the new estimator starts from nothing (the EKF aligns again)."""
        new = self.make_estimator(name)
        check_stages(self.controller, new)
        self.estimator = new
        self.commander.estimator = self.estimator
        self.state = self.estimator.estimate(self.t)

    def _asker_speaks_ardupilot(self) -> bool:
        """The ground station whose message is being handled speaks ArduPilot's modes (as learnt so far, the
        message in hand included: a mode command teaches its style before it is carried out)."""
        msg = self.current_message
        return msg is not None and self.mode_styles.speaks_ardupilot(msg)

    def _notify(self, severity: int, text: str) -> None:
        self.gcs.statustext(severity, text)

    # --- offboard goals --------------------------------------------------------------------

    def offboard_position_goal(self, goal: PositionGoal) -> None:
        c = self.commander
        c.last_setpoint_t = self.t
        self._pending_position = goal
        if c.status.mode != FlightMode.OFFBOARD:
            return
        if c.guided:
            c.guided_target()
        if c.guided and goal.pos_ned is not None and goal.vel_ned is None and goal.acc_ned is None:
            # ArduPilot's GUIDED goto (MAVProxy `position`, DroneKit simple_goto): a straight leg at the
            # guided speed (DO_CHANGE_SPEED), held at the target until the next one
            fly_to(self.navigator, goal.pos_ned, Speeds(*c.guided_speeds), goal.yaw)
        else:
            if c.guided:
                self.navigator.set_speed_limits(None)
            self.navigator.set_position_goal(goal)

    def offboard_attitude_goal(self, goal: AttitudeGoal) -> None:
        self.commander.last_setpoint_t = self.t
        self._pending_attitude = goal
        if self.commander.status.mode == FlightMode.OFFBOARD:
            self.navigator.set_attitude_goal(goal)

    def forward_to_sim(self, msg: Any) -> None:
        self.sim_outbox.append(msg)

    # --- sim link input --------------------------------------------------------------------

    def on_sim_message(self, msg: Any) -> bool:
        """Feed one simulator message; True when it is the tick (HIL_SENSOR)."""
        kind = msg.get_type()
        if kind == "HIL_SENSOR":
            self.estimator.on_hil_sensor(msg)  # the last of the batch: the IMU step of this tick
            return True
        if kind == "HIL_STATE_QUATERNION":
            self.estimator.on_hil_state_quaternion(msg)
        elif kind == "TRI_LOCAL_TRUTH":
            self.estimator.on_local_truth(msg)
            self.last_truth = msg
        elif kind == "HIL_GPS":
            self.estimator.on_hil_gps(msg)
            self.last_gps = msg
        elif kind == "TRI_ACTUATOR_STATE":
            self.actuator_feedback = msg
            self.estimator.on_actuator_state(msg)
            self._feedback_inbox.append(msg)  # the health monitor's, in serve(): off the critical path
        elif kind == "TRI_SIM_STATUS":
            if self.reproducible:
                msg.real_time_factor = 0.0  # a wall-clock ratio: not part of a reproducible flight
            self.gcs.send(msg)  # relay the simulator's fault status to ground stations
        return False

    # --- the tick --------------------------------------------------------------------------

    def handle_gcs(self) -> None:
        for msg in self.gcs.receive():
            handler = HANDLERS.get(msg.get_type())
            if handler is None:
                continue
            self.current_message = msg  # who is asking: a command handler may need the sender
            try:
                handler(self, msg)
            except Exception as e:  # the loop never dies of input
                self.counters["handler_errors"] += 1
                self.gcs.statustext(ml.MAV_SEVERITY_ERROR, f"{msg.get_type()} dropped: {type(e).__name__}")
            finally:
                self.current_message = None  # failsafes and the vehicle's own changes answer no one
        for reply in self.gcs_outbox:
            self.gcs.send(reply)
        self.gcs_outbox.clear()

    def tick(self, time_usec: int) -> list[float]:
        """One whole period: the control step, then the services (as real time and the tests run it)."""
        self.control(time_usec)
        self.serve(time_usec)
        return self.controls

    def control(self, time_usec: int) -> list[float]:
        """The critical path of the period, from the sensors of time_usec to the 16 channels: what the
        simulator waits for. Lockstep answers with them before serve() runs (telemetry and ground-station
        input then overlap the simulator's integration)."""
        # dt from the integer microsecond clock: one value per period (differences of float seconds
        # took seven), so the same seed and inputs give the same flight bit for bit
        step_us = time_usec - self.time_usec
        self.time_usec = time_usec
        self.t = time_usec * 1e-6
        self.gcs.clock_us = time_usec
        dt = min(step_us * 1e-6, 0.1) if step_us > 0 else self.dt

        self.state = self.estimator.estimate(self.t)
        self.commander.state = self.state

        st = self.commander.status
        if st.armed and st.flying:
            self.trajectory = self.navigator.step(dt)
            if self.commander.observer_active(self.state):
                self.disturbance = self.observer.update(self.t, self.state, self.applied)
            else:
                self.observer.reset(self.state)
                self.disturbance = NO_DISTURBANCE
            wrench = self.controller.update(self.t, self.state, self.trajectory, self.disturbance)
            self.health.hand_to(self.allocator)  # the health (and the verdict on it) once per tick
            alloc = self.allocator.allocate(wrench, self.state)
            self.last_allocation = alloc
            self.applied = alloc.achieved
            self.controls = self.output.channels(alloc.setpoint)
        else:
            # disarmed, or armed on the ground waiting for a take-off: motors stopped, tilts home
            self.trajectory = None
            self.controller.reset()
            self.observer.reset(self.state)
            self.disturbance = NO_DISTURBANCE
            self.applied = ZERO_WRENCH
            self.allocator.reset()
            self.last_allocation = None
            self.controls = list(self._neutral_channels)
        if not math.isfinite(sum(self.controls)):  # defence in depth: never emit NaN (NaN and inf propagate)
            self.counters["nonfinite_outputs"] += 1
            self.controls = list(DISARMED_CHANNELS)
        return self.controls

    def serve(self, time_usec: int) -> None:
        """The rest of the period, after its control step, in this order: telemetry of the period's
        state; the ground-station traffic drained at this loop boundary; the actuator-health monitor on
        the period's feedback; the commander (modes, failsafes) and the missions on the period's state;
        the services' tick hooks. What they decide (a new goal, a failsafe, a disarm) reaches the next
        control step, one period later than the state it was decided on, as in any loop where the
        decisions run after the actuation they steer. What it sends leaves in one datagram per station."""
        settle = getattr(self.estimator, "settle", None)
        if settle is not None:
            settle()  # the EKF's covariance and fusion: after the actuators left, before anything reports it
        batching = self.gcs.begin_batch()
        try:
            self._serve(time_usec)
        finally:
            self.gcs.end_batch(batching)

    def _serve(self, time_usec: int) -> None:
        for name, build in self.telemetry.due(time_usec):
            msg = build(self)
            if msg is not None:
                self.gcs.send_variants(msg, peer_variants(self, name, msg))
        mode_before = self.commander.status.mode
        self.handle_gcs()
        if self.commander.status.mode == FlightMode.OFFBOARD and mode_before != FlightMode.OFFBOARD:
            self._enter_offboard()
        for msg in self._feedback_inbox:
            self.health.on_actuator_state(msg)
        self._feedback_inbox.clear()
        self.commander.update(self.t, self.state)
        self.mission.tick(self.t)
        for hook in TICK_HOOKS:
            hook(self)

    def _enter_offboard(self) -> None:
        live = self.commander.offboard_stream_alive(self.t)  # GUIDED may enter long after the last setpoint
        if self._pending_position is not None and live:
            self.navigator.set_position_goal(self._pending_position)
        else:
            self.navigator.hold_here(self.state)
        if self._pending_attitude is not None and live:
            self.navigator.set_attitude_goal(self._pending_attitude)

    def actuator_fields(self, time_usec: int, lockstep: bool) -> tuple[int, list[float], int, int]:
        """HIL_ACTUATOR_CONTROLS's constructor arguments (time_usec, controls, mode, flags): the answer of the
        period, packed from them without a message object (FramePacker.pack_fields)."""
        mode = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.commander.status.armed:
            mode |= ml.MAV_MODE_FLAG_SAFETY_ARMED
        return time_usec, self.controls, mode, 1 if lockstep else 0

    def actuator_message(self, time_usec: int, lockstep: bool) -> Any:
        return ml.MAVLink_hil_actuator_controls_message(*self.actuator_fields(time_usec, lockstep))
