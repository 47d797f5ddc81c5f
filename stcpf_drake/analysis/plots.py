"""Figures in the spirit of the paper's Fig. 4 (gamma_i) and Fig. 5 (broadcast instants)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..coordination.config import ControlTick, Ideal, OwnLaw, SelfTriggered
from ..simulation import Run
from .metrics import gamma_between_samples

_LABELS = {"self_triggered": "self-triggered", "periodic": "periodic", "continuous": "continuous"}


def _protocol(run: Run) -> str:
    c = run.scenario.coordination
    name = _LABELS[c.name]
    if isinstance(c, SelfTriggered):
        law = c.trigger.law if isinstance(c.trigger, OwnLaw) else c.trigger.name.replace("_", " ")
        tick = f", checked every {c.check.tick:g} s" if isinstance(c.check, ControlTick) else ""
        name = f"{name} ({law}{tick})"
    if not isinstance(run.scenario.network, Ideal):
        name += ", lossy network"
    return name


def _gamma_drawn(run: Run, zoom: tuple[float, float], points: int = 1500):
    """The times and gamma_i a figure draws: the log's samples and, where gamma_i is exact
    between them (`metrics.gamma_between_samples`), a grid of the figure's resolution over
    the run and over the zoom, so that no panel is blank where the Simulator took a long
    step."""
    t = run.series["t"]
    if not len(t):
        return t, run.series["gamma"]
    lo, hi = t[0], t[-1]
    grid = np.concatenate([np.linspace(lo, hi, points),
                           np.linspace(max(zoom[0], lo), min(zoom[1], hi), points)])
    grid = np.unique(grid[(grid >= lo) & (grid <= hi)])
    gamma = gamma_between_samples(run, grid)
    if gamma is None:
        return t, run.series["gamma"]
    order = np.argsort(np.concatenate([t, grid]), kind="stable")
    return (np.concatenate([t, grid])[order],
            np.concatenate([run.series["gamma"], gamma], axis=1)[:, order])


def figure_gamma(run: Run, reference: Run | None = None, zoom: tuple[float, float] | None = None):
    """Fig. 4: gamma_i(t) under the run's protocol beside the continuous one (dashed), and,
    over the consensus phase (default: the last third of the run), each gamma_i minus the
    team average, where Remark 2's difference between the protocols shows."""
    t_end = run.scenario.duration
    zoom = zoom or (t_end * 2 / 3, t_end)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [3, 2]})
    for r, style in ((run, "-"), (reference, "--")):
        if r is None:
            continue
        t, gamma = _gamma_drawn(r, zoom)
        keep = (t >= zoom[0]) & (t <= zoom[1])
        for i in range(r.n):
            network = " (ideal network)" if r is reference and \
                not isinstance(run.scenario.network, Ideal) else ""
            axes[0].plot(t, gamma[i], style, color=f"C{i % 10}", lw=1.4,
                         label=f"$\\gamma_{{{i + 1}}}$ {_protocol(r)}{network}")
            axes[1].plot(t[keep], gamma[i, keep] - gamma[:, keep].mean(axis=0), style,
                         color=f"C{i % 10}", lw=1.4)
    axes[0].set_xlim(0.0, t_end)
    axes[1].set_xlim(*zoom)
    for ax in axes:
        ax.set_xlabel("absolute mission time t (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"local mission time $\gamma_i$")
    axes[0].set_title("local mission times")
    axes[1].set_ylabel(r"$\gamma_i - \bar\gamma$")
    axes[1].set_title(f"consensus phase, {zoom[0]:.1f}-{zoom[1]:.1f} s"
                      + ("\n(dashed: continuous)" if reference is not None else ""))
    if run.n <= 6:
        axes[0].legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def figure_broadcasts(run: Run):
    """Fig. 5: the broadcast instants of every UAV, with their counts."""
    fig, ax = plt.subplots(figsize=(9, min(14.0, 1.0 + 0.6 * run.n)))
    for i, events in enumerate(run.broadcasts):
        if events is None:
            continue
        ax.vlines(events[:, 0], i + 0.65, i + 1.35, color=f"C{i % 10}", lw=1.2)
        ax.text(run.scenario.duration * 1.005, i + 1, f"{len(events)}", va="center", fontsize=9)
    ax.text(run.scenario.duration * 1.005, run.n + 0.5, "count", va="bottom", fontsize=8)
    ax.set_yticks(range(1, run.n + 1), [f"UAV {i}" for i in range(1, run.n + 1)])
    ax.set_xlim(0.0, run.scenario.duration)
    ax.set_ylim(0.4, run.n + 0.6)
    ax.set_xlabel("absolute mission time t (s)")
    ax.set_title(f"broadcast instants, {_protocol(run)}")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return fig
