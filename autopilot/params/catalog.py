"""Builds the autopilot's parameter table from its airframe and its live stages.

Order (= param_index): system, controller choice, every known controller's gains, observer,
allocator, estimator, guidance, failsafe, sticks, geofence. The count is fixed for a run, as QGC expects.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from autopilot.params.estimator import ekf_params
from autopilot.params.spec import ParamSpec
from autopilot.params.stages import STAGE_PARAMS, Target, spec
from autopilot.params.store import ParamStore
from autopilot.params.vehicle import (
    failsafe_params,
    geofence_params,
    guidance_params,
    manual_control_params,
    system_params,
)
from autopilot.registry import CONTROLLERS, ESTIMATORS
from autopilot.stage_checks import check_stages

if TYPE_CHECKING:
    from autopilot.app import Autopilot


def _controller_params(ap: Autopilot, store: list[ParamStore]) -> list[ParamSpec]:
    section = ap.airframe.autopilot.controller
    by_type: dict[int, str] = {}
    gains: list[ParamSpec] = []
    for name in CONTROLLERS.names():
        try:
            probe: Any = CONTROLLERS.create(name, ap.airframe, section)
        except (ValueError, KeyError, TypeError):
            continue  # needs a section this airframe does not have: not selectable here
        cls = type(probe)
        if isinstance(ap.controller, cls):
            probe = ap.controller
        by_type[int(probe.type_id)] = name
        builder = STAGE_PARAMS.get(("controller", name))
        if builder is not None:
            def target(cls: type = cls) -> Any:
                return ap.controller if type(ap.controller) is cls else None

            gains += builder(ap, probe, section, target)
    gain_names = [s.name for s in gains]

    def choose(v: float) -> None:
        name = by_type.get(int(v))
        if name is None:
            known = ", ".join(f"{k} {n}" for k, n in sorted(by_type.items()))
            raise ValueError(f"no controller of type {int(v)} (known: {known})")
        if int(ap.controller.type_id) != int(v):
            new = CONTROLLERS.create(name, ap.airframe, section)
            check_stages(new, ap.estimator)  # refused with its reason: nothing changes
            ap.controller = new
            store[0].reapply(gain_names)  # the new controller starts from the file: give it the set gains

    ids = sorted(by_type)
    choice = spec("CTRL_TYPE", float(ap.controller.type_id), float(ids[0]), float(ids[-1]),
                  "Controller: " + ", ".join(f"{k} {n}" for k, n in sorted(by_type.items())),
                  choose, integer=True, disarmed_only=True, source="controller.name")
    return [choice, *gains]


def _estimator_params(ap: Autopilot) -> list[ParamSpec]:
    """EST_TYPE (the registered estimators with a type_id: 0 ground_truth, 2 ekf) and each
    estimator's own parameters, bound to it only while it runs."""
    by_type = {int(f.type_id): n for n in ESTIMATORS.names()
               if (f := ESTIMATORS.factory(n)) is not None and hasattr(f, "type_id")}

    def choose(v: float) -> None:
        name = by_type.get(int(v))
        if name is None:
            known = ", ".join(f"{k} {n}" for k, n in sorted(by_type.items()))
            raise ValueError(f"no estimator of type {int(v)} (known: {known})")
        if getattr(ap.estimator, "type_id", None) != int(v):
            ap.select_estimator(name)

    ids = sorted(by_type)
    choice = spec("EST_TYPE", float(getattr(ap.estimator, "type_id", ids[0])), float(ids[0]), float(ids[-1]),
                  "State estimator: " + ", ".join(f"{k} {n}" for k, n in sorted(by_type.items()))
                  + " (a new one aligns again before arming is allowed)",
                  choose, integer=True, disarmed_only=True, source="estimator.name")
    # every estimator's own parameters (EST_TYPE may switch to any), bound to it while it runs
    section = ap.airframe.autopilot.estimator
    stage_specs: list[ParamSpec] = []
    for name in ESTIMATORS.names():
        builder, factory = STAGE_PARAMS.get(("estimator", name)), ESTIMATORS.factory(name)
        if builder is None or factory is None:
            continue
        probe = ap.estimator if type(ap.estimator) is factory else ap.make_estimator(name)

        def live(f: Any = factory) -> Any:
            return ap.estimator if type(ap.estimator) is f else None

        stage_specs += builder(ap, probe, section, live)
    return [choice, *stage_specs, *ekf_params(ap)]


def _stage(ap: Autopilot, family: str, target: Target) -> list[ParamSpec]:
    section: dict[str, Any] = getattr(ap.airframe.autopilot, family)
    builder = STAGE_PARAMS.get((family, str(section["name"])))
    return [] if builder is None else builder(ap, target(), section, target)


def build_param_store(ap: Autopilot, overlay_path: Path | None) -> ParamStore:
    holder: list[ParamStore] = []
    specs = [
        *system_params(ap),
        *_controller_params(ap, holder),
        *_stage(ap, "observer", lambda: ap.observer),
        *_stage(ap, "allocator", lambda: ap.allocator),
        *_estimator_params(ap),
        *guidance_params(ap),
        *failsafe_params(ap),
        *manual_control_params(ap),
        *geofence_params(ap),
    ]
    store = ParamStore(specs, overlay_path, is_armed=lambda: ap.commander.status.armed)
    holder.append(store)
    return store
