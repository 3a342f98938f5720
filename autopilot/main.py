"""tri-autopilot: the autopilot process.

    tri-autopilot --airframe tilt_tri_2dof --sim tcp:127.0.0.1:4560
    tri-autopilot --mavlink udpout:127.0.0.1:14550 --mavlink udpin:0.0.0.0:14560 --tlog flight.tlog
    tri-autopilot --sysid 2 --zenoh tcp/10.0.0.1:7447          # on the bus too (UDP ground stations stay)
    tri-autopilot --sim zenoh:tcp/10.0.0.1:7447 --sysid 2      # the simulator on another host, via a router

Endpoints (autopilot/transports/endpoints.py): --mavlink udpout:/udpin:/tcpin:HOST:PORT, zenoh:SPEC or
none; --sim tcp:HOST:PORT or zenoh:SPEC. --zenoh SPEC puts the vehicle on the bus: every frame it sends
on tri/<sysid>/mavlink/out, frames for it from tri/<sysid>/mavlink/in, decoded state as JSON on
tri/<sysid>/state/... (autopilot/gcs/bus_state.py); SPEC is a router's tcp/HOST:PORT, peer:LOCATOR,
listen:LOCATOR, peer or config:FILE (mavlink_dialect/zenoh_bus.py).

Lockstep (default): each HIL_SENSOR from the simulator is one tick, answered by one
HIL_ACTUATOR_CONTROLS with the same stamp. --realtime: the loop runs on its own
absolute-deadline timer at the airframe's rate and uses the latest simulator data.

Simulator link lost (reset, closed, silent or garbage; see autopilot/sim_client.py and, for when
silence counts as lost, autopilot/timing.py): a failsafe, not a crash. The autopilot says why on
stderr and in a CRITICAL STATUSTEXT ("simulator link lost: ..."), disarms, sends HEARTBEAT
(MAV_STATE_EMERGENCY if it was flying, else CRITICAL) and SYS_STATUS (sensors unhealthy), keeps the
ground-station link for --sim-loss-grace seconds (HEARTBEAT and SYS_STATUS at 1 Hz, every command
DENIED), prints its summary and exits with code 3. It does not reconnect: a new simulator starts a
new flight, so start a new pair (tri-sil stops both when one dies).

exit codes:
  0  stopped by SIGINT / SIGTERM (also when the simulator closes the link during that stop), or the
     simulator ended the run at its --duration (given here as --sim-duration)
  1  the simulator could not be reached at start
  2  bad arguments, airframe, parameters or signing key
  3  simulator link lost mid-run
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from airframes import AirframeError, available_airframes, load_airframe, with_loop_rate
from autopilot.app import DEFAULT_HOME, Autopilot
from autopilot.gcs.link import SYSID, GcsLink
from autopilot.gcs.signing import LinkSigning, SigningKeyError, load_key
from autopilot.gcs.telemetry import STREAMS
from autopilot.gcs.tick_hooks import TICK_HOOKS
from autopilot.output_map import DISARMED_CHANNELS
from autopilot.params import default_overlay_path
from autopilot.reboot import rebooted
from autopilot.sim_client import CLOSED, RESET, SimClient, SimLinkError, SimLinkLost
from autopilot.timing import LOCKSTEP_FLOOR_S, REALTIME_FLOOR_S, SIM_LOSS_GRACE_S, DeadlineStats
from autopilot.transports.base import Transport, Unreachable
from autopilot.transports.endpoints import check_gcs_endpoint, check_sim_endpoint, gcs_transport, sim_transport
from autopilot.transports.udp import UdpTransport
from mavlink_dialect import mavlink as ml
from mavlink_dialect.period_costs import PeriodCosts
from mavlink_dialect.realtime import (
    GcOutOfTheLoop,
    freeze_start_up,
    refreeze,
    request_realtime_priority,
    wait_until,
)

if TYPE_CHECKING:
    from mavlink_dialect.zenoh_bus import Buses

DEFAULT_GCS_TARGETS = [("127.0.0.1", 14550), ("127.0.0.1", 14540)]
EXIT_STOPPED, EXIT_NO_SIMULATOR, EXIT_BAD_CONFIG, EXIT_SIM_LINK_LOST = 0, 1, 2, 3
POLL_S = 0.1  # longest blocking wait in lockstep, so that a stop request is seen promptly
GRACE_POLL_S = 0.02
BUSY_SECTIONS = ("sim_input", "control", "answer", "services")  # the load of SYS_STATUS: all but waiting


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tri-autopilot", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--airframe", default="tilt_tri_2dof",
                   help=f"airframe: {', '.join(available_airframes())}, or the path of an airframe YAML")
    p.add_argument("--loop-rate", type=float, default=None, help="override the airframe's control / lockstep rate (Hz)")
    p.add_argument("--sim", default="tcp:127.0.0.1:4560", help="simulator link, tcp:HOST:PORT or zenoh:SPEC")
    p.add_argument("--mavlink", action="append", default=None, metavar="ENDPOINT",
                   help="ground-station endpoint udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT or "
                        "zenoh:SPEC (repeatable), or none; default: send to 127.0.0.1:14550 and :14540 as "
                        "PX4 SITL does")
    p.add_argument("--sysid", type=int, default=SYSID, help=f"MAVLink system id, 1..255 (default {SYSID})")
    p.add_argument("--zenoh", default=None, metavar="SPEC",
                   help="also on the zenoh bus: frames on tri/<sysid>/mavlink/out and /in, decoded state on "
                        "tri/<sysid>/state/...; SPEC: a router's tcp/HOST:PORT (or peer:, listen:, peer, config:)")
    p.add_argument("--zenoh-state-rate", type=float, default=10.0, metavar="HZ",
                   help="decoded state on the bus, per second of vehicle time (0: none; default 10)")
    p.add_argument("--mavlink-port", type=int, default=18570,
                   help="local UDP port of the default ground-station link (0: ephemeral)")
    p.add_argument("--tlog", default=None, help="write the ground-station link to this .tlog")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--realtime", action="store_true", help="free-running wall-clock loop (no lockstep)")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="with --realtime: SCHED_FIFO priority N (1-99) and locked memory, where permitted")
    p.add_argument("--ndob", choices=["on", "off", "airframe"], default="airframe",
                   help="disturbance observer on/off (default: as the airframe file says)")
    p.add_argument("--home", type=float, nargs=3, metavar=("LAT", "LON", "ALT"), default=list(DEFAULT_HOME),
                   help="home position; ALT in m AMSL (default 0, so take-off altitudes read the same "
                        "as AMSL or relative to home)")
    p.add_argument("--controller", default=None, help="controller by name instead of the airframe's "
                   "(feedback_linearization, pid)")
    p.add_argument("--estimator", default=None, help="state estimator by name instead of the airframe's "
                   "(ekf, ground_truth); a parameter overlay's EST_TYPE does not override it")
    p.add_argument("--params-file", default=os.environ.get("TRI_PARAMS_FILE"), metavar="PATH",
                   help="parameter overlay to load at start and write on PARAM_SET (default: $TRI_PARAMS_FILE, "
                        "else <airframe>.params.yaml beside the airframe file)")
    p.add_argument("--signing-key-file", default=None, metavar="PATH",
                   help="MAVLink 2 signing key (32 bytes raw or 64 hex digits): sign everything sent, "
                        "ignore unsigned commands and setpoints")
    p.add_argument("--sim-loss-grace", type=float, default=SIM_LOSS_GRACE_S, metavar="SECONDS",
                   help="after losing the simulator, keep the ground-station link this long before exiting "
                        f"with code 3 (default {SIM_LOSS_GRACE_S:g})")
    p.add_argument("--sim-timeout", type=float, default=None, metavar="SECONDS",
                   help="least silence from the simulator (no HIL_SENSOR) that counts as a lost link "
                        f"(default {LOCKSTEP_FLOOR_S:g} in lockstep, {REALTIME_FLOOR_S:g} with --realtime; the "
                        "limit is never below 3 control periods, in lockstep 3 of the simulator's measured pace)")
    p.add_argument("--sim-duration", type=float, default=None, metavar="SECONDS",
                   help="the simulator's own --duration (tri-sil passes it): the link closing then is the "
                        "planned end of the run (exit 0), not a loss")
    p.add_argument("--reproducible", action="store_true",
                   help="no wall-clock value in the outputs (SYS_STATUS.load 0, the link-loss check on vehicle "
                        "time alone, the simulator's real-time factor 0): with a script: ground station, the "
                        "same seed gives the same tlog byte for byte")
    p.add_argument("--quiet", action="store_true")
    return p


def gcs_specs(args: argparse.Namespace) -> list[str]:
    """The ground-station endpoints: --mavlink (or PX4's default, or none), and the bus of --zenoh."""
    specs = [s for s in (args.mavlink or ["default"]) if s != "none"]
    if args.zenoh and f"zenoh:{args.zenoh}" not in specs:
        specs.append(f"zenoh:{args.zenoh}")
    return specs


def check_args(args: argparse.Namespace) -> None:
    """Every endpoint and number checked before anything opens (ValueError says what is wrong)."""
    if not 1 <= args.sysid <= 255:
        raise ValueError(f"--sysid {args.sysid}: expected 1..255")
    if args.mavlink and "none" in args.mavlink and len(args.mavlink) > 1:
        raise ValueError("--mavlink none cannot be combined with other --mavlink endpoints")
    for spec in gcs_specs(args):
        if spec != "default":
            check_gcs_endpoint(spec)
    check_sim_endpoint(args.sim)
    if not args.zenoh_state_rate >= 0.0:
        raise ValueError("--zenoh-state-rate must be >= 0")


def uses_zenoh(args: argparse.Namespace) -> bool:
    return args.sim.startswith("zenoh:") or any(s.startswith("zenoh:") for s in gcs_specs(args))


def make_transports(args: argparse.Namespace, buses: Buses | None = None) -> list[Transport]:
    out: list[Transport] = []
    for spec in gcs_specs(args):
        if spec == "default":
            out.append(UdpTransport(("127.0.0.1", args.mavlink_port), DEFAULT_GCS_TARGETS, name="default"))
        else:
            out.append(gcs_transport(spec, 0, args.sysid, buses))
    return out


def planned_end(ap: Autopilot, lost: SimLinkLost, sim_duration_s: float | None, realtime: bool) -> bool:
    """The simulator closed the link at the end of its --duration: the run is over, nothing is lost.
    In lockstep the last tick is one period before that end; in real time the two processes' clocks
    start a few milliseconds apart."""
    if sim_duration_s is None or lost.cause not in (CLOSED, RESET):
        return False
    slack = 0.5 if realtime else 2 * ap.dt
    return ap.t >= sim_duration_s - slack


class Runner:
    def __init__(self, ap: Autopilot, sim: SimClient, quiet: bool, silence_floor_s: float | None = None,
                 rebuild: Callable[[], Autopilot] | None = None) -> None:
        self.ap, self.sim, self.quiet = ap, sim, quiet
        self.rebuild = rebuild  # a new Autopilot as the first was built: what a reboot starts (autopilot/reboot.py)
        self.silence_floor_s = silence_floor_s
        self.stop = False
        self.ticks = 0
        self.resent = 0
        self.stats: DeadlineStats | None = None
        self.lost: SimLinkLost | None = None
        self._last_stamp = -1
        self._lockstep = True
        self.costs = PeriodCosts()  # wall time per section of the lockstep period, printed at exit

    def _answer(self, time_usec: int, lockstep: bool) -> None:
        self.sim.send_fields(ml.MAVLink_hil_actuator_controls_message, *self.ap.actuator_fields(time_usec, lockstep))
        for m in self.ap.sim_outbox:
            self.sim.send(m)
        self.ap.sim_outbox.clear()

    def run_lockstep(self) -> None:
        self.sim.watch(self.ap.dt, lockstep=True, floor_s=self.silence_floor_s)
        freeze_start_up()  # the collections then walk only what the loop makes (mavlink_dialect/realtime.py)
        try:
            self._lockstep_periods()
        finally:
            gc.unfreeze()

    def _lockstep_periods(self) -> None:
        costs = self.costs
        self.sim.costs = costs
        costs.restart()
        busy_before = 0.0
        while not self.stop:
            for msg in self.sim.receive(POLL_S):
                if self.ap.on_sim_message(msg):
                    stamp = int(msg.time_usec)
                    if stamp == self._last_stamp:
                        # the simulator re-sent a tick it got no answer to: answer again, don't step
                        self.sim.send(self.ap.actuator_message(stamp, lockstep=True))
                        self.resent += 1
                        continue
                    self._last_stamp = stamp
                    costs.lap("sim_input")
                    self.ap.control(stamp)
                    costs.lap("control")
                    self._answer(stamp, lockstep=True)  # the simulator integrates while we serve
                    costs.lap("answer")
                    self.ap.serve(stamp)
                    self._reboot_if_asked()
                    costs.lap("services")
                    costs.period_done()
                    self.ticks += 1
                    if not self.ap.reproducible:
                        busy = sum(costs.totals.get(k, 0.0) for k in BUSY_SECTIONS) - busy_before
                        busy_before += busy
                        self.ap.load_permille = min(1000.0, busy / self.ap.dt * 1000)

    def run_realtime(self) -> DeadlineStats:
        self._lockstep = False
        period = self.ap.dt
        self.sim.watch(period, lockstep=False, floor_s=self.silence_floor_s)
        stats = DeadlineStats(period)
        self.stats = stats  # kept on the runner: the summary survives a link loss mid-loop
        gc_guard = GcOutOfTheLoop()  # collections only between periods with slack (mavlink_dialect/realtime.py)
        start = time.monotonic()
        k = 0
        try:
            while not self.stop:
                k += 1
                deadline = start + k * period
                wait_until(deadline, stop=lambda: self.stop)  # absolute: no drift; the last 0.4 ms polled
                woke = time.monotonic()
                stats.record(woke - deadline)
                for msg in self.sim.receive():
                    self.ap.on_sim_message(msg)
                now_us = int((woke - start) * 1e6)
                self._last_stamp = now_us
                self.ap.control(now_us)
                self._answer(now_us, lockstep=False)  # the simulator's next period gets it soonest
                self.ap.serve(now_us)
                self._reboot_if_asked()
                self.ticks += 1
                late = time.monotonic() - deadline
                if late > period:  # overran into the next period: skip ahead
                    stats.missed += 1
                    k = int((time.monotonic() - start) / period)
                else:
                    gc_guard.between_periods(period - late)
        finally:
            stats.gc_collections = gc_guard.collections
            gc_guard.close()
        return stats

    def _reboot_if_asked(self) -> None:
        """Between two periods, after the answer to the reboot command has left (autopilot/reboot.py)."""
        old = self.ap
        if not old.reboot_requested:
            return
        old.reboot_requested = False
        if old.commander.status.armed:  # armed by a command after the reboot's, in the same period
            old.gcs.statustext(ml.MAV_SEVERITY_WARNING, "reboot cancelled: armed since it was asked")
            return
        if self.rebuild is None:
            old.gcs.statustext(ml.MAV_SEVERITY_ERROR, "reboot failed: this autopilot was not started by tri-autopilot")
            return
        try:
            self.ap = rebooted(old, self.rebuild)
        except Exception as e:  # noqa: BLE001  (the loop never dies of a command: the old autopilot flies on)
            old.gcs.statustext(ml.MAV_SEVERITY_ERROR, f"reboot failed: {type(e).__name__}: {e}")
            return
        del old
        refreeze()  # the old autopilot's objects were frozen at start-up: only this frees them
        if not self.quiet:
            print(f"tri-autopilot: rebooted at t={self.ap.t:.2f} s", file=sys.stderr, flush=True)

    # --- simulator link lost: a failsafe ---------------------------------------------------

    def fail_safe(self, lost: SimLinkLost, grace_s: float) -> None:
        """Announce the loss, stop commanding, keep the ground stations informed for grace_s, return."""
        self.lost = lost
        ap, gcs = self.ap, self.ap.gcs
        status = ml.MAV_STATE_EMERGENCY if ap.commander.status.flying else ml.MAV_STATE_CRITICAL
        text = f"simulator link lost: {lost.reason}"
        print(f"tri-autopilot: {text}; disarmed, exiting in {grace_s:g} s with code {EXIT_SIM_LINK_LOST}",
              file=sys.stderr, flush=True)
        gcs.statustext(ml.MAV_SEVERITY_CRITICAL, text)
        if ap.commander.status.armed:
            ap.commander.disarm(ap.t, force=True)
        ap.controls = list(DISARMED_CHANNELS)
        ap.sim_outbox.clear()
        # a stalled simulator may still read: its last command is motors off (a dead one gets nothing)
        self.sim.try_send(ap.actuator_message(max(self._last_stamp, 0), self._lockstep))
        self._final_telemetry(status)
        start = time.monotonic()
        clock0 = gcs.clock_us
        next_beat = start + 1.0
        while not self.stop and time.monotonic() - start < grace_s:
            if not self._lockstep:  # the autopilot's clock is the wall clock here: it goes on
                gcs.clock_us = clock0 + int((time.monotonic() - start) * 1e6)
            for msg in gcs.receive():
                if msg.get_type() in ("COMMAND_LONG", "COMMAND_INT") and msg.target_system in (0, gcs.sysid):
                    gcs.send(ml.MAVLink_command_ack_message(msg.command, ml.MAV_RESULT_DENIED, 0, 0,
                                                            msg.get_srcSystem(), msg.get_srcComponent()))
            if time.monotonic() >= next_beat:
                self._final_telemetry(status)
                next_beat += 1.0
            time.sleep(GRACE_POLL_S)
        gcs.statustext(ml.MAV_SEVERITY_NOTICE, "autopilot stopping: simulator link lost")

    def _final_telemetry(self, status: int) -> None:
        """HEARTBEAT and SYS_STATUS as the streams build them, showing the failure."""
        ap = self.ap
        heartbeat = STREAMS["HEARTBEAT"][1](ap)
        if heartbeat is not None:
            heartbeat.system_status = status
            ap.gcs.send(heartbeat)
        sys_status = STREAMS["SYS_STATUS"][1](ap)
        if sys_status is not None:
            sys_status.onboard_control_sensors_health = 0  # every sensor came from the simulator
            sys_status.load = 0
            ap.gcs.send(sys_status)


class Interrupted(Exception):
    """SIGINT / SIGTERM before the loop runs (connecting to the simulator): stop, closing what is open."""


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        airframe = with_loop_rate(load_airframe(args.airframe), args.loop_rate)
        check_args(args)
        signing = LinkSigning(load_key(args.signing_key_file) if args.signing_key_file else None)
    except (AirframeError, SigningKeyError, ValueError, OSError) as e:
        print(f"tri-autopilot: {e}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    if not args.sim_loss_grace >= 0.0 or (args.sim_timeout is not None and not args.sim_timeout > 0.0):
        print("tri-autopilot: --sim-loss-grace must be >= 0 and --sim-timeout > 0", file=sys.stderr)
        return EXIT_BAD_CONFIG
    runners: list[Runner] = []

    def on_signal(signum: int, frame: Any) -> None:
        if not runners:
            raise Interrupted()
        runners[0].stop = True

    # before any session opens: an open zenoh session would keep the interpreter alive
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    buses = None
    if uses_zenoh(args):
        from mavlink_dialect.zenoh_bus import Buses

        buses = Buses(log=lambda text: print(f"tri-autopilot: {text}", file=sys.stderr, flush=True))
    try:
        return _run(args, airframe, signing, buses, runners)
    except Interrupted:
        print("tri-autopilot: stopped before the loop started", file=sys.stderr, flush=True)
        return EXIT_STOPPED
    finally:
        if buses is not None:
            buses.close()


def _run(args: argparse.Namespace, airframe: Any, signing: LinkSigning, buses: Buses | None,
         runners: list[Runner]) -> int:
    try:
        transports = make_transports(args, buses)
    except (ValueError, OSError) as e:
        print(f"tri-autopilot: {e}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    tlog = open(args.tlog, "wb") if args.tlog else None  # noqa: SIM115 (closed by GcsLink.close)
    gcs = GcsLink(transports, tlog, signing, sysid=args.sysid)
    ndob: Any = None if args.ndob == "airframe" else args.ndob == "on"
    params_file = Path(args.params_file) if args.params_file else default_overlay_path(airframe.source)

    def build() -> Autopilot:
        """The autopilot of these arguments: at the start, and again at each reboot (autopilot/reboot.py)."""
        new = Autopilot(airframe, gcs, seed=args.seed, home=tuple(args.home), observer_enabled=ndob,
                        controller_name=args.controller, params_file=params_file, estimator_name=args.estimator)
        if args.reproducible:
            new.reproducible = True
            new.commander.failsafes.wall_clock = lambda: new.t  # the ground station's clock is vehicle time
        return new

    try:
        built = [build()]  # (in a list that _fly empties: a reboot's old autopilot must have no other holder)
    except ValueError as e:  # an unknown stage name or a bad gain in the airframe file
        print(f"tri-autopilot: {e}", file=sys.stderr)
        gcs.close()
        return EXIT_BAD_CONFIG
    for t in transports:
        if isinstance(t, UdpTransport):
            print(f"tri-autopilot: mavlink {t.name} on udp port {t.local_port}", flush=True)
        elif t.name.startswith(("zenoh:", "tcpin:")):
            print(f"tri-autopilot: mavlink {t.name} (sysid {args.sysid})", flush=True)
    bus_state = None
    if args.zenoh and buses is not None:
        from autopilot.gcs.bus_state import BusState

        dropped = [t for t in transports if t.name == f"zenoh:{args.zenoh}"]
        bus_state = BusState(buses.get(args.zenoh), args.sysid, args.zenoh_state_rate,
                             dropped=lambda: sum(getattr(t, "dropped", 0) for t in dropped))
        TICK_HOOKS.append(bus_state)
    try:
        return _fly(args, airframe, built, gcs, buses, runners, params_file, build)
    finally:
        if bus_state is not None:
            TICK_HOOKS.remove(bus_state)


def _fly(args: argparse.Namespace, airframe: Any, built: list[Autopilot], gcs: GcsLink, buses: Buses | None,
         runners: list[Runner], params_file: Path, build: Callable[[], Autopilot]) -> int:
    ap = built.pop()
    try:
        sim = SimClient(sim_transport(args.sim, args.sysid, buses))
    except Unreachable as e:
        print(f"tri-autopilot: cannot reach the simulator at {args.sim}: {e}", file=sys.stderr)
        gcs.close()
        return EXIT_NO_SIMULATOR
    except BaseException:
        gcs.close()
        raise
    runner = Runner(ap, sim, args.quiet, args.sim_timeout, rebuild=build)
    runners.append(runner)
    if not args.quiet:
        print(f"tri-autopilot: {airframe.name}, {'real time' if args.realtime else 'lockstep'}, "
              f"loop {ap.loop_rate_hz:.0f} Hz, sim {args.sim}, sysid {args.sysid}", flush=True)
        print(f"tri-autopilot: parameters {params_file} ({len(ap.params.store.changed())} differ from the airframe), "
              f"signing {'on' if gcs.signing.enabled else 'off'}", flush=True)
    del ap  # the runner's from here on: a reboot replaces it (autopilot/reboot.py)
    rc = EXIT_STOPPED
    try:
        if args.realtime:
            priority = request_realtime_priority(args.rt_priority)
            if not args.quiet or args.rt_priority is not None:
                print(f"tri-autopilot: real-time loop at {priority}", flush=True)
            runner.run_realtime()
        else:
            runner.run_lockstep()
    except SimLinkError as e:
        ap = runner.ap  # (a reboot replaced it)
        lost = e if isinstance(e, SimLinkLost) else SimLinkLost(CLOSED, str(e))
        if runner.stop:  # asked to stop, and the simulator went first (Ctrl-C reaches both)
            print(f"tri-autopilot: simulator link ended while stopping: {lost.reason}", file=sys.stderr)
        elif planned_end(ap, lost, args.sim_duration, args.realtime):
            print(f"tri-autopilot: the simulator ended the run at t={ap.t:.2f} s (its --duration)", file=sys.stderr)
        else:
            rc = EXIT_SIM_LINK_LOST
            runner.fail_safe(lost, args.sim_loss_grace)
    finally:
        sim.close()
        gcs.close()
    ap = runner.ap
    wd = sim.watchdog
    link = f"lost ({runner.lost.cause})" if runner.lost is not None else "ok"
    summary = (f"tri-autopilot: stopped after {runner.ticks} ticks, t={ap.t:.2f} s, "
               f"gcs rx {gcs.rx_frames} frames ({gcs.rx_bad} bad), setpoints rejected "
               f"{ap.counters['setpoints_rejected']}, sim link {link}, longest wait for the simulator "
               f"{wd.longest_silence_s * 1e3:.1f} ms (limit {wd.limit_s * 1e3:.0f} ms, "
               f"{wd.over_three_periods} waits over 3 periods), "
               f"{sim.bad_frames} bad sim frames")
    bus_dropped = sum(getattr(t, "dropped", 0) for t in gcs.transports)
    if any(t.name.startswith("zenoh:") for t in gcs.transports):
        summary += f", bus frames dropped {bus_dropped}"
    if runner.stats is not None:
        summary += f", {runner.stats.summary()}"
    # one write per line (see simulator/main.py): the simulator writes its summary to the same log now
    lines = summary + "\n" + (f"tri-autopilot: {runner.costs.report()}\n" if runner.costs.periods else "")
    sys.stderr.write(lines)
    sys.stderr.flush()
    return rc


if __name__ == "__main__":
    sys.exit(main())
