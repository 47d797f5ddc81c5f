"""Wind: a steady wind carrying a frozen field of gusts, and the drag it puts on each body
and on each cable (which the cables' system adds to the forces of a plant step: the plant
is read once a step).

The gusts are the low-altitude Dryden model of MIL-F-8785C (MIL-HDBK-1797): intensities
sigma_u = sigma_v (horizontal) and sigma_w = sigma_u (0.177 + 0.000823 h)^0.4 (vertical),
scales L_u = L_v = h / (0.177 + 0.000823 h)^1.2 and L_w = h (h in feet), u along the mean
wind. Each component is a homogeneous Gaussian field g_c(p) of covariance
sigma_c^2 exp(-|r| / L_c) over separations r in space, frozen in the mean wind U (Taylor's
hypothesis): a body at p sees U + sum_c e_c g_c(p - U t). Along the wind this is Dryden's
longitudinal form (a first-order spectrum, time constant L_c / |U| at a fixed point); two
bodies r apart see gusts correlated by exp(-|r| / L_c). The field is a sum of random
Fourier modes (spectral synthesis; Rahimi and Recht 2007), drawn once from the seed: it has
no duration, and every body samples the same field where it is.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .quadrotor import GRAVITY

FOOT = 0.3048
AIR_DENSITY = 1.225         # kg/m^3, ISA sea level
GUST_MODES = 64             # Fourier modes of each gust component
SMALLEST_EDDY = 1.0         # m: no shorter mode (a body averages smaller eddies out)
DRYDEN_HEIGHTS = (10.0 * FOOT, 1000.0 * FOOT)     # where the low-altitude model holds, m


def dryden_low_altitude(height: float) -> tuple[float, float, float]:
    """The low-altitude Dryden scales at `height` (m; MIL-F-8785C, MIL-HDBK-1797):
    L_u = L_v and L_w (m), and the vertical intensity as a share of the horizontal,
    sigma_w / sigma_u."""
    h = height / FOOT
    a = 0.177 + 0.000823 * h
    return h / a ** 1.2 * FOOT, height, a ** 0.4


@dataclasses.dataclass(frozen=True)
class GustField:
    """The wind w(p, t) = mean + sum_c axes[:, c] amplitudes[c] sum_n
    cos(wavenumbers[c, n] . (p - mean t) + phases[c, n]), c = u, v, w: the mean wind, the
    gust directions (u along the mean wind's horizontal part, else x; w up) and each
    component's modes (`wind_at`). `arrays()` is what the cables' step is given."""

    mean: np.ndarray            # (3,)
    axes: np.ndarray            # (3, 3), columns e_u, e_v, e_w
    wavenumbers: np.ndarray     # (3, modes, 3), rad/m
    phases: np.ndarray          # (3, modes)
    amplitudes: np.ndarray      # (3,): sigma_c sqrt(2 / modes)

    @classmethod
    def of(cls, config) -> "GustField":
        """The field of a WindConfig: `gust_intensity` (sigma_u), `gust_height`, `seed`.
        Each component's wave vectors are drawn from the spectrum of exp(-|r| / L), the
        trivariate Student t of one degree of freedom scaled by 1 / L (k = z / (L |g|),
        z, g standard normal), redrawn above 2 pi / SMALLEST_EDDY; the phases uniformly."""
        mean = np.asarray(config.mean, dtype=float)
        horizontal = np.array([mean[0], mean[1], 0.0])
        norm = np.linalg.norm(horizontal)
        e_u = horizontal / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])
        e_w = np.array([0.0, 0.0, 1.0])
        axes = np.column_stack([e_u, np.cross(e_w, e_u), e_w])
        sigma = config.gust_intensity
        modes = GUST_MODES if sigma > 0.0 else 0
        scale, vertical_scale, ratio = dryden_low_altitude(config.gust_height)
        rng = np.random.default_rng(config.seed)
        wavenumbers = np.empty((3, modes, 3))
        for c, length in enumerate((scale, scale, vertical_scale)):
            wavenumbers[c] = fourier_modes(rng, modes, length)
        phases = rng.uniform(0.0, 2.0 * math.pi, (3, modes))
        amplitudes = sigma * np.array([1.0, 1.0, ratio]) * math.sqrt(2.0 / max(modes, 1))
        return cls(mean, axes, wavenumbers, phases, amplitudes)

    @classmethod
    def calm(cls) -> "GustField":
        """Still air: no mean wind and no gusts."""
        return cls(np.zeros(3), np.eye(3), np.empty((3, 0, 3)), np.empty((3, 0)), np.zeros(3))

    def arrays(self) -> tuple:
        return self.mean, self.axes, self.wavenumbers, self.phases, self.amplitudes

    def at(self, p, t: float) -> np.ndarray:
        """w at the point p (world, m) at time t (s)."""
        return np.array(wind_at(p[0], p[1], p[2], t, self.arrays()))


def fourier_modes(rng, modes: int, length: float) -> np.ndarray:
    """`modes` wave vectors (modes, 3) of a field of covariance exp(-|r| / length),
    none shorter than SMALLEST_EDDY."""
    out = np.empty((modes, 3))
    todo = np.arange(modes)
    while todo.size:
        k = rng.standard_normal((todo.size, 3)) / (length * np.abs(
            rng.standard_normal(todo.size)))[:, None]
        out[todo] = k
        todo = todo[np.linalg.norm(k, axis=1) > 2.0 * math.pi / SMALLEST_EDDY]
    return out


def wind_at(p0, p1, p2, t, wind):
    """The wind (three floats) at the point (p0, p1, p2) at time t of the field `wind`
    (`GustField.arrays()`)."""
    mean, axes, wavenumbers, phases, amplitudes = wind
    s0, s1, s2 = p0 - mean[0] * t, p1 - mean[1] * t, p2 - mean[2] * t
    w0, w1, w2 = mean[0], mean[1], mean[2]
    for c in range(wavenumbers.shape[0]):
        g = 0.0
        for n in range(wavenumbers.shape[1]):
            k = wavenumbers[c, n]
            g += math.cos(k[0] * s0 + k[1] * s1 + k[2] * s2 + phases[c, n])
        g *= amplitudes[c]
        w0 += g * axes[0, c]
        w1 += g * axes[1, c]
        w2 += g * axes[2, c]
    return w0, w1, w2


def level_flight_drag_area(mass: float, tilt_deg: float, speed: float) -> float:
    """The drag area (kg/m) at which a UAV of `mass` tilted `tilt_deg` in level flight
    (thrust m g / cos(tilt)) is held at `speed` in still air: m g tan(tilt) = area v^2."""
    return mass * GRAVITY * math.tan(math.radians(tilt_deg)) / speed ** 2


def cable_drag_area(wind, cable) -> float:
    """rho Cd D / 2 (kg/m^2): a metre of the cable's cross-flow drag area, of the
    WindConfig's `cable_drag_coefficient` and the CableConfig's diameter."""
    return 0.5 * AIR_DENSITY * wind.cable_drag_coefficient * cable.diameter


@dataclasses.dataclass(frozen=True)
class Drag:
    """Where the wind pulls: per body, where its world position and velocity sit in the
    plant's state (`position`, `velocity`), where its force goes in the generalized forces
    (`force`), and its drag area (kg/m: rho Cd A / 2)."""

    position: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    area: np.ndarray

    @classmethod
    def of(cls, bodies, areas, nq: int) -> "Drag":
        return cls(np.array([body.q + 4 for body in bodies], dtype=np.int64),
                   np.array([nq + body.v + 3 for body in bodies], dtype=np.int64),
                   np.array([body.v + 3 for body in bodies], dtype=np.int64),
                   np.array(areas, dtype=float))


def add_drag(x, t, wind, position, velocity, force, area, winds, tau):
    """Adds to the generalized forces `tau` the drag F = area |w - v| (w - v) at each body's
    origin (`Drag`'s rows), w the field `wind` there at time t (`wind_at`), from the plant's
    state `x`; each body's wind into the rows of `winds`."""
    for k in range(len(area)):
        p, i, f = position[k], velocity[k], force[k]
        w0, w1, w2 = wind_at(x[p], x[p + 1], x[p + 2], t, wind)
        winds[k, 0], winds[k, 1], winds[k, 2] = w0, w1, w2
        rx, ry, rz = w0 - x[i], w1 - x[i + 1], w2 - x[i + 2]
        c = area[k] * math.sqrt(rx * rx + ry * ry + rz * rz)
        tau[f] += c * rx
        tau[f + 1] += c * ry
        tau[f + 2] += c * rz


def cable_drag(rx, ry, rz, ux, uy, uz, area):
    """The cross-flow drag (three floats, N) on a straight cable along the unit vector u,
    the air moving at r relative to it: area |r_n| r_n, r_n = r - (r . u) u the flow
    across it (the independence principle of yawed cylinders, Hoerner 1965), `area` the
    cable's rho Cd D L / 2 (kg/m)."""
    along = rx * ux + ry * uy + rz * uz
    nx, ny, nz = rx - along * ux, ry - along * uy, rz - along * uz
    c = area * math.sqrt(nx * nx + ny * ny + nz * nz)
    return c * nx, c * ny, c * nz
