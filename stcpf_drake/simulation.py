"""Runs a scenario's Diagram in Drake's Simulator and collects what happened.

`simulate(scenario)` builds the Diagram, advances it to `duration` and
returns a `Run`: the broadcasts of every UAV, the logged time series, the
final state, the Simulator's statistics and how the run ended.

Step hints: a self-triggered broadcaster foresees its next trigger from its
own state (output `next_trigger`; the `schedule` gives the team's earliest).
The run loop ends Simulator steps 0.45 isolation window before and after the
earliest foreseen trigger (or network delivery), so Drake's witness isolation
starts from a bracket inside one window instead of bisecting a whole step
many times over. The witness functions still decide every event;
`hints=False` runs plain `AdvanceTo(duration)` and gives the same events
(tests hold the two together).
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, EventStatus

from .builder import build_diagram, make_threshold, telemetry_fields
from .control.flight import FLIGHT_TELEMETRY
from .physics.assembly import collect_physics as physics_log, fault_monitor
from .coordination.consensus import mu_at
from .coordination.packet import COUNT, GAMMA_K, T_K, estimate
from .scenario import Scenario, validate


@dataclasses.dataclass
class Run:
    """What one simulation produced. UAV i is index i - 1 in every list."""

    scenario: Scenario
    status: str                      # "completed", "stopped" (chattering), "failed" (a fault)
                                     # or "interrupted" (Ctrl-C or a kill)
    message: str                     # why it ended early ("" if completed)
    t_end: float                     # simulated time reached, s
    wall_time: float                 # s, AdvanceTo only
    broadcasts: list[np.ndarray]     # per UAV: (k, 2) array of (t_k, gamma(t_k)); None if continuous
    final_gamma: np.ndarray          # gamma_i at t_end
    series: dict[str, np.ndarray]    # "t" (T,), and (N, T) arrays, see `collect_series`
    dwell_imposed: list[float | None]  # time a chattering dwell began, per UAV
    statistics: dict[str, int]
    physics: dict[str, np.ndarray] | None = None   # see `collect_physics`; None without transport

    @property
    def n(self) -> int:
        return self.scenario.n


def isolation_window(scenario: Scenario) -> float:
    """The witness isolation window of Drake's Simulator for this scenario, s: 0.01 *
    accuracy, times max_step_size for an integrator run at a fixed step (as the Euler
    schemes and RK2 always are)."""
    sim = scenario.simulator
    fixed = not sim.use_error_control or sim.integration_scheme in FIXED_STEP_SCHEMES
    return 0.01 * sim.accuracy * (sim.max_step_size if fixed else 1.0)


def _uav(diagram: Diagram, i: int):
    return diagram.GetSubsystemByName(f"uav{i}")


def _telemetry(scenario: Scenario, diagram: Diagram, context):
    """The team log's sample times and a function field(uav, name) -> (size, T) array."""
    fields = telemetry_fields(scenario)
    offsets = dict(zip(fields, np.cumsum([0] + list(fields.values()))))
    stride = sum(fields.values())
    log = diagram.GetSubsystemByName("log").FindLog(context)
    data = log.data()

    def field(uav: int, name: str) -> np.ndarray:
        start = (uav - 1) * stride + offsets[name]
        return data[start:start + fields[name]]
    return log.sample_times(), field


def collect_series(scenario: Scenario, diagram: Diagram, context) -> dict[str, np.ndarray]:
    """The logged signals of every UAV on the log's sample times.

    gamma, mu, gamma_hat (the UAV's own broadcast estimate), error (e_i),
    threshold (of eq. 5; NaN where the protocol has none), started.
    """
    t, field = _telemetry(scenario, diagram, context)
    has_error = "error" in telemetry_fields(scenario)
    out = {key: [] for key in ("gamma", "mu", "gamma_hat", "error", "threshold", "started")}
    graph = scenario.graph()
    for i in range(1, scenario.n + 1):
        gamma_k, t_k, count = field(i, "packet")[[GAMMA_K, T_K, COUNT]]
        out["gamma"].append(field(i, "gamma")[0])
        mu = field(i, "mu_affine")
        out["mu"].append(mu_at((mu[0], mu[1]), t))
        out["gamma_hat"].append(estimate(gamma_k, t_k, count, t))
        out["started"].append(field(i, "started")[0])
        out["error"].append(field(i, "error")[0] if has_error else np.zeros_like(t))
        if scenario.coordination.protocol == "self_triggered":
            law = make_threshold(scenario, float(len(graph.neighbours(i))))
            out["threshold"].append(np.where(count > 0, law(t, t_k), np.nan))
        else:
            out["threshold"].append(np.full_like(t, np.nan))
    series = {key: np.array(value) for key, value in out.items()}
    series["t"] = np.asarray(t)
    return series


def collect_physics(scenario: Scenario, diagram: Diagram, context) -> dict[str, np.ndarray]:
    """The logged physics (`physics.assembly.collect_physics`) with, on the UAV logs' times
    "t_uav", each UAV's "desired_position", "velocity_command" (N, 3, T) and "rotor_thrusts"
    (N, 4, T)."""
    out = physics_log(scenario, diagram, context)
    out["t_uav"], field = _telemetry(scenario, diagram, context)
    for name in FLIGHT_TELEMETRY:
        key = "desired_position" if name == "position" else name
        out[key] = np.array([field(i, name) for i in range(1, scenario.n + 1)])
    return out


FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")


def _run_loop(advance, context, duration, foresight, lead, chunk):
    """Advances to `duration` in chunks of at most `chunk` s, ending steps around
    foreseen triggers (see the module's docstring)."""
    status = None
    while context.get_time() < duration:
        t = context.get_time()
        if not foresight:
            status = advance(t + chunk)
        else:
            hint = min(port.Eval(sub)[0] for port, sub in foresight)
            if hint < t - lead:
                # a foreseen broadcast that did not fire; stepping on towards it would crawl
                raise RuntimeError(
                    f"the broadcast foreseen at t = {hint:.9f} s has not fired by "
                    f"t = {t:.9f} s: its crossing was missed; lower simulator.max_step_size")
            if math.isinf(hint):
                status = advance(t + 1.0)
            else:
                hint = max(hint, t + lead)
                if hint - lead > t:
                    status = advance(hint - lead)
                if status is None or status.succeeded():
                    status = advance(hint + lead)
        if not status.succeeded():
            break
    return status


def simulate(scenario: Scenario, *, hints: bool = True,
             progress: Callable[[float, float], None] | None = None, meshcat=None,
             winch=None) -> Run:
    """Runs a scenario. `progress(t, duration)` is called as the run advances; given a
    Meshcat (and a transport scenario), the flight is recorded there for replay; `winch`
    drives the cables' rest lengths (see physics.assembly.add_physics)."""
    validate(scenario)
    diagram = build_diagram(scenario, meshcat, winch)
    visualizer = diagram.GetSubsystemByName("meshcat_visualizer") \
        if diagram.HasSubsystemNamed("meshcat_visualizer") else None
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    context.SetAccuracy(scenario.simulator.accuracy)   # witnesses need it (not set by the config)
    duration = scenario.duration
    faults = []
    if scenario.transport is not None:
        simulator.set_monitor(fault_monitor(scenario, diagram, faults))
    lead = 0.45 * isolation_window(scenario)   # the bracket fits in one window
    foresight = []
    if hints and diagram.HasSubsystemNamed("schedule"):
        schedule = diagram.GetSubsystemByName("schedule")
        foresight.append((schedule.GetOutputPort("next_broadcast"),
                          schedule.GetMyContextFromRoot(context)))
    elif hints:
        for i in range(1, scenario.n + 1):
            broadcaster = _uav(diagram, i).GetSubsystemByName("broadcaster")
            if broadcaster.HasOutputPort("next_trigger"):
                foresight.append((broadcaster.GetOutputPort("next_trigger"),
                                  broadcaster.GetMyContextFromRoot(context)))
    network = diagram.GetSubsystemByName("network")
    if foresight and network.HasOutputPort("next_delivery"):
        foresight.append((network.GetOutputPort("next_delivery"),
                          network.GetMyContextFromRoot(context)))

    def advance(t_target):
        status = simulator.AdvanceTo(min(t_target, duration))
        if progress is not None:
            progress(context.get_time(), duration)
        return status

    if visualizer is not None:
        visualizer.StartRecording(set_transforms_while_recording=False)
    wall = time.perf_counter()
    simulator.Initialize()
    status, interrupted = None, False
    try:
        status = _run_loop(advance, context, duration, foresight, lead,
                           duration if progress is None else max(duration / 100.0, 1.0))
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - wall
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    stopped = status is not None and not status.succeeded()
    if interrupted:
        verdict, message = "interrupted", f"interrupted at t = {context.get_time():.3f} s"
    elif stopped:
        # a fault: the monitor's, or the cables' own stop on a break (chattering: "stopped")
        broke = status.system() is not None and status.system().get_name() == "cables"
        verdict = "failed" if faults or broke else "stopped"
        message = status.message()
    else:
        verdict, message = "completed", ""
    broadcasts, dwell, final_gamma = [], [], []
    for i in range(1, scenario.n + 1):
        uav = _uav(diagram, i)
        final_gamma.append(uav.GetOutputPort("gamma").Eval(uav.GetMyContextFromRoot(context))[0])
        broadcaster = uav.GetSubsystemByName("broadcaster")
        sub = broadcaster.GetMyContextFromRoot(context)
        broadcasts.append(broadcaster.broadcasts(sub) if hasattr(broadcaster, "broadcasts")
                          else None)
        imposed = None
        if broadcaster.HasOutputPort("guard"):
            value = broadcaster.GetOutputPort("guard").Eval(sub)[1]
            imposed = None if math.isnan(value) else float(value)
        dwell.append(imposed)
    integrator = simulator.get_integrator()
    return Run(
        scenario=scenario,
        status=verdict,
        message=message,
        t_end=context.get_time(),
        wall_time=wall,
        broadcasts=broadcasts,
        final_gamma=np.array(final_gamma),
        series=collect_series(scenario, diagram, context),
        dwell_imposed=dwell,
        physics=collect_physics(scenario, diagram, context) if scenario.transport else None,
        statistics={
            "simulator_steps": simulator.get_num_steps_taken(),
            "integrator_steps": integrator.get_num_steps_taken(),
            "derivative_evaluations": integrator.get_num_derivative_evaluations(),
            "unrestricted_updates": simulator.get_num_unrestricted_updates(),
        })


__all__ = ["Run", "collect_physics", "collect_series", "fault_monitor",
           "isolation_window", "simulate"]
