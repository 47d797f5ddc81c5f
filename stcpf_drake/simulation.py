"""Runs a scenario's Diagram in Drake's Simulator and collects what happened.

`simulate(scenario)` builds the Diagram, advances it to `duration` and returns a `Run`:
the broadcasts of every UAV, the logged time series, the final state, the Simulator's
statistics and how the run ended. A Drake user who drives the Simulator directly takes
the same pieces: `build(scenario)` (builder.py) gives the Diagram and its readers,
`make_simulator(built)` a Simulator configured for it (integrator, the accuracy its
witnesses need) and `advance(simulator, built, t)` advances it as `simulate`
does.

Step hints: a self-triggered broadcaster foresees its next trigger from its own state
(the `schedule` gives the team's earliest foreseen event, deliveries included). `advance`
ends Simulator steps 0.45 isolation window before and after it, so Drake's witness
isolation starts from a bracket inside one window instead of bisecting a whole step many
times over. The witness functions still decide every event; `hints=False` (or a plain
`simulator.AdvanceTo`) gives the same events, each up to a window later.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from .builder import Built, Coordination, build, isolation_window
from .scenario import Scenario, validate


@dataclasses.dataclass
class Run:
    """What one simulation produced. UAV i is index i - 1 in every list."""

    scenario: Scenario
    status: str                      # "completed", "stopped" (chattering), "failed" (a fault
                                     # or an error inside the run) or "interrupted" (Ctrl-C
                                     # or a kill)
    message: str                     # why it ended early ("" if completed)
    t_end: float                     # simulated time reached, s
    wall_time: float                 # s, the Simulator's advance only
    broadcasts: list[np.ndarray]     # per UAV: (k, 2) array of (t_k, gamma(t_k)); None if continuous
    final_gamma: np.ndarray          # gamma_i at t_end (of a run that failed in a system the
                                     # clocks read: at the last log sample)
    series: dict[str, np.ndarray]    # "t" (T,), and (N, T) arrays, see `Built.series`
    dwell_imposed: list[float | None]  # time a chattering dwell began, per UAV
    statistics: dict[str, int]
    physics: dict[str, np.ndarray] | None = None   # see `Built.physics`; None without transport

    @property
    def n(self) -> int:
        return self.scenario.n


class MissedEvent(RuntimeError):
    """A foreseen event that did not happen: stepping on towards it would crawl."""


class RunMonitor:
    """The Simulator monitor of an `advance`: ends a step at the foreseen event it was
    aimed at (`stop_at`), so that the next step starts there, and reports `progress`
    after the steps that pass each hundredth of the way (a transport's faults are the
    cables' to find, at every plant step). Progress never changes where steps end, so a
    run with it gives the events of a run without."""

    REACHED = "reached the foreseen event"

    def __init__(self, diagram, progress=None, t_final: float = 0.0, t0: float = 0.0):
        self._diagram = diagram
        self.stop_at = None
        self._progress, self._t_final = progress, t_final
        self._every = (t_final - t0) / 100.0
        self._next = t0 + self._every

    def __call__(self, root_context):
        t = root_context.get_time()
        if self._progress is not None and t >= self._next:
            self._progress(t, self._t_final)
            self._next = t + self._every
        if t == self.stop_at:
            return EventStatus.ReachedTermination(self._diagram, self.REACHED)
        return EventStatus.Succeeded()


def make_simulator(built: Built) -> Simulator:
    """A Simulator for a built scenario: its SimulatorConfig applied and the context
    accuracy that the witnesses need set (`ApplySimulatorConfig` does not)."""
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(built.scenario.simulator, simulator)
    simulator.get_mutable_context().SetAccuracy(built.scenario.simulator.accuracy)
    return simulator


def advance(simulator: Simulator, built: "Built | Coordination", t_final: float, *,
            hints: bool = True, progress: Callable[[float, float], None] | None = None):
    """Advances `simulator` to t_final as `simulate` does and returns the last
    SimulatorStatus; raises MissedEvent if a foreseen event does not happen. `built`:
    what `build` gave, or the `Coordination` that `add_coordination` added to the
    Diagram the simulator runs.

    With hints, every foreseen event h is approached by a step to h - lead and then
    taken by a step to h + lead (lead = 0.45 isolation window): Drake's isolation of the
    witness first tries the midpoint, h itself, where the witness is <= 0, so the event
    fires at h; the step ends there (`RunMonitor.stop_at`) and the next one starts from
    the event (applied there at once), two steps an event. `progress(t, t_final)` is
    called as the run passes each hundredth of the way and at the end; it does not
    change the steps. Without progress the monitor is installed only for the steps
    that end at an event, so the other steps call no Python on its account."""
    context = simulator.get_mutable_context()
    t0 = context.get_time()
    monitor = RunMonitor(simulator.get_system(), progress, t_final, t0)
    always = progress is not None
    if always:
        simulator.set_monitor(monitor)
    coordination = built.coordination if isinstance(built, Built) else built
    lead = 0.45 * isolation_window(coordination.scenario)   # the bracket fits in one window
    port = coordination.hint_port() if hints else None
    sub = port.get_system().GetMyContextFromRoot(context) if port is not None else None
    status = None

    def to(t, stop_at=None):
        monitor.stop_at = stop_at
        install = stop_at is not None and not always
        if install:
            simulator.set_monitor(monitor)
        reached = simulator.AdvanceTo(min(t, t_final))
        if install:
            simulator.clear_monitor()
        monitor.stop_at = None
        if not reached.succeeded() and reached.message() == RunMonitor.REACHED:
            reached = simulator.AdvancePendingEvents()     # the event, now
        return reached

    while context.get_time() < t_final:
        t = context.get_time()
        hint = port.Eval(sub)[0] if port is not None else math.inf
        if hint < t - lead:
            raise MissedEvent(
                f"the event foreseen at t = {hint:.9f} s has not happened by t = {t:.9f} s")
        if math.isinf(hint):
            status = to(t_final)
        elif hint - lead > t + 1e-3 * lead:
            status = to(hint - lead)
        else:
            end = max(hint, t) + lead
            status = to(end, stop_at=(t + end) / 2)      # the midpoint isolation tries first
        if not status.succeeded():
            break
    if progress is not None:
        progress(context.get_time(), t_final)
    return status


def simulate(scenario: Scenario, *, hints: bool = True,
             progress: Callable[[float, float], None] | None = None, meshcat=None,
             winch=None) -> Run:
    """Runs a scenario. `progress(t, duration)` is called as the run advances; given a
    Meshcat (and a transport scenario), the flight is recorded there for replay; `winch`
    drives the cables' rest lengths (see physics.assembly.add_physics).

    Whatever happens inside the run ends in a Run: an error raised by a system or the
    Simulator is a `failed` status with its message, with everything logged up to then."""
    validate(scenario)
    built = build(scenario, meshcat, winch)
    diagram = built.diagram
    visualizer = diagram.GetSubsystemByName("meshcat_visualizer") \
        if diagram.HasSubsystemNamed("meshcat_visualizer") else None
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    if visualizer is not None:
        visualizer.StartRecording(set_transforms_while_recording=False)
    wall = time.perf_counter()
    status, error, interrupted = None, None, False
    try:
        simulator.Initialize()
        status = advance(simulator, built, scenario.duration, hints=hints, progress=progress)
    except KeyboardInterrupt:
        interrupted = True
    except Exception as caught:     # noqa: BLE001 - a run ends in a Run, never a traceback
        error = caught
    wall = time.perf_counter() - wall
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    if interrupted:
        verdict, message = "interrupted", f"interrupted at t = {context.get_time():.3f} s"
    elif error is not None:
        verdict = "failed"
        message = f"{type(error).__name__} at t = {context.get_time():.9f} s: {error}"
    elif status is not None and not status.succeeded():
        # a fault: the monitor's, or the cables' own stop on a break (chattering: "stopped")
        who = status.system()
        verdict = "failed" if who is not None and who.get_name() in (
            diagram.get_name(), "cables") else "stopped"
        message = status.message()
    else:
        verdict, message = "completed", ""
    integrator = simulator.get_integrator()
    series = built.series(context)
    coordination = built.coordination
    try:
        final_gamma = coordination.final_gamma(context)
    except Exception:     # noqa: BLE001 - the system that failed the run fails again here
        if error is None:
            raise
        final_gamma = series["gamma"][:, -1]     # gamma_i at the last log sample
    return Run(
        scenario=scenario,
        status=verdict,
        message=message,
        t_end=context.get_time(),
        wall_time=wall,
        broadcasts=coordination.broadcasts(context),
        final_gamma=final_gamma,
        series=series,
        dwell_imposed=coordination.dwell_imposed(context),
        physics=built.physics(context),
        statistics={
            "simulator_steps": simulator.get_num_steps_taken(),
            "integrator_steps": integrator.get_num_steps_taken(),
            "derivative_evaluations": integrator.get_num_derivative_evaluations(),
            "unrestricted_updates": simulator.get_num_unrestricted_updates(),
        })


__all__ = ["MissedEvent", "Run", "advance", "isolation_window", "make_simulator", "simulate"]
