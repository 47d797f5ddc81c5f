"""Figures in the spirit of the paper's Figs. 7-13 for a transport run."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..physics.plant import mission_path
from ..simulation import Run
from .transport import formation_error, lift_off_time, path_following_error


def figure_path_derivative(run: Run):
    """Fig. 7: the derivative of the mission path against gamma."""
    path = mission_path(run.scenario.transport)
    g = np.linspace(0.0, path.end() + 10.0, 2000)
    d = path.derivative(g)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, label in enumerate(["$\\dot x$", "$\\dot y$", "$\\dot z$"]):
        ax.plot(g, d[k], label=label)
    ax.plot(g, np.hypot(d[0], d[1]), "k--", lw=1, label="$v(\\gamma)$")
    ax.set_xlabel(r"local mission time $\gamma$")
    ax.set_ylabel(r"$d\mathbf{p}_{mission}/d\gamma$ (m/s)")
    ax.set_title("derivative of the mission path")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_path_3d(run: Run):
    """Fig. 8: the desired paths, the flown UAV paths and the payload's."""
    p = run.physics
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for i in range(run.n):
        d = p["desired_position"][i]
        ax.plot(*d, "--", color=f"C{i}", lw=0.8)
        ax.plot(*p["uav_position"][i], color=f"C{i}", lw=1.5, label=f"UAV {i + 1}")
    ax.plot(*p["payload_position"], color="k", lw=1.5, label="payload")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("path of the collaborative transport (dashed: desired)")
    ax.legend()
    fig.tight_layout()
    return fig


def figure_consensus(run: Run):
    """Figs. 9-10: gamma_i and gamma_i - gamma-bar."""
    t, gamma = run.series["t"], run.series["gamma"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for i in range(run.n):
        axes[0].plot(t, gamma[i], color=f"C{i}", label=f"$\\gamma_{i + 1}$")
        axes[1].plot(t, gamma[i] - gamma.mean(axis=0), color=f"C{i}")
    axes[0].set_ylabel(r"$\gamma_i$")
    axes[1].set_ylabel(r"$\gamma_i - \bar\gamma$")
    axes[0].set_title("local mission times")
    axes[1].set_title("consensus of the local mission times")
    for ax in axes:
        ax.set_xlabel("absolute mission time t (s)")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    return fig


def figure_mu(run: Run):
    """Fig. 11: the coordination input mu_i."""
    t, mu = run.series["t"], run.series["mu"]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for i in range(run.n):
        ax.plot(t, mu[i], color=f"C{i}", label=f"$\\mu_{i + 1}$")
    ax.set_xlabel("absolute mission time t (s)")
    ax.set_ylabel(r"$\mu_i$")
    ax.set_title("input of the self-triggered coordinate control")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_errors(run: Run):
    """Fig. 13: formation-keeping error, with the path-following error below it."""
    t = run.physics["t"]
    lift = lift_off_time(run)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i in range(run.n):
        axes[0].plot(t, formation_error(run)[i], color=f"C{i}", label=f"UAV {i + 1}")
        axes[1].plot(t, path_following_error(run)[i], color=f"C{i}")
    axes[0].set_ylabel("formation-keeping error (m)")
    axes[1].set_ylabel("path-following error (m)")
    axes[1].set_xlabel("absolute mission time t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if lift is not None:
            ax.axvline(lift, color="k", ls=":", lw=1)
    axes[0].set_title("formation keeping (dotted: payload lift-off)")
    axes[0].legend()
    fig.tight_layout()
    return fig


def figure_cables(run: Run):
    """The cables: each one's tension at the UAV and at the payload and its rest length over
    time, with the peak at the UAV over every plant step (a marker: the log may miss it),
    and the chain of each (its beads, for a bead cable) seen from the side at six
    instants."""
    p = run.physics
    t = p["t"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for i in range(run.n):
        axes[0].plot(t, p["tension"][i], color=f"C{i}", label=f"cable {i + 1} at the UAV")
        axes[0].plot(t, p["tension_payload"][i], "--", color=f"C{i}", lw=0.8)
        axes[0].plot(p["tension_max_at"][i], p["tension_max"][i], "v", color=f"C{i}", ms=6,
                     label="its peak, every plant step" if i == run.n - 1 else None)
        axes[1].plot(t, p["rest_length"][i], color=f"C{i}")
    chain = p["chain"]
    for k in np.linspace(0, len(t) - 1, 6).astype(int):
        for i in range(run.n):
            nodes = chain[i, :, :, k]
            axes[2].plot(np.hypot(nodes[:, 0] - nodes[-1, 0], nodes[:, 1] - nodes[-1, 1]),
                         nodes[:, 2] - nodes[-1, 2], ".-", color=f"C{i}", lw=0.8, ms=3)
    axes[0].set_ylabel("tension (N; dashed: at the payload)")
    axes[1].set_ylabel("rest length L(t) (m)")
    axes[2].set_xlabel("horizontal distance from the payload's attachment (m)")
    axes[2].set_ylabel("height above it (m)")
    axes[2].set_title("the cables at six instants")
    for ax in axes[:2]:
        ax.set_xlabel("absolute mission time t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig
