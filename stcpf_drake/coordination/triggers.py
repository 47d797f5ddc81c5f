"""Triggering laws of the broadcaster, eq. (5) and beside it, and the Zeno bound (14).

A threshold law gives the threshold that |e_i| must reach before UAV i broadcasts again,
from the absolute time t, the time t_k of its last broadcast and what UAV i knows (a
`RowView`: its degree l_ii and, for a law that asks, the packets it holds): the protocol
`ThresholdLaw`. The built-in laws (`RestartingClock`, `AsPrinted`, `Seyboth`) follow it
and also give their closed form c0 + A exp(-c (t - o)), which the foresight marches on
exactly (`kernels.march`); a law of the user's may give its threshold alone, with a bound on its
rate for an exact search (`march_bounded`) or a scan (`scan`). `GroupThreshold` binds a
law to the rows of a group. Laws work on floats and numpy arrays alike, so the
broadcaster's witness, its foresight and the analysis of a logged run share one
definition.
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import os
import sys
import typing
import warnings

import numpy as np

from . import kernels
from .flows import error_at, threshold_and_rate
from .packet import LANDING


class LawError(RuntimeError):
    """A threshold law that raised, or gave NaN, during a run."""


@dataclasses.dataclass(frozen=True)
class RowView:
    """What UAV i knows when its threshold is asked, from the packets it holds.

    uav: its id (1-based); degree: l_ii (a float, or an array of them where a state-free
    law is evaluated over many rows at once); own: its last packet (gamma_i(t_k), t_k, k);
    inbox: (|N_i|, 5) its neighbours' packets (gamma_j(t_k), t_k, k, arrival, area: see
    `packet.estimate_area`), k = 0 where none has come yet. own and inbox are filled for
    a law with `uses_packets = True` only (else own is zeros and inbox empty). Between two
    packets the view is fixed.
    """

    uav: int
    degree: typing.Any
    own: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    inbox: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 5)))

    def estimate(self, t):
        """gamma-hat_i(t) = gamma_i(t_k) + (t - t_k), 0 before the first packet."""
        gamma_k, t_k, count = self.own
        return (gamma_k + (np.asarray(t) - t_k)) if count > 0 else 0.0 * np.asarray(t)

    def neighbour_estimates(self, t) -> np.ndarray:
        """gamma-hat_j(t) of each neighbour (0 where UAV i has heard nothing), (|N_i|, ...)."""
        heard = self.inbox[:, 2] > 0
        offset = np.where(heard, self.inbox[:, 0] - self.inbox[:, 1], 0.0)
        return offset.reshape((-1,) + (1,) * np.ndim(t)) \
            + heard.reshape((-1,) + (1,) * np.ndim(t)) * np.asarray(t)

    def disagreement_affine(self) -> tuple[float, float]:
        """[a, b] of z_i(t) = a + b t, z_i = sum_{j in N_i} (gamma-hat_i - gamma-hat_j): the
        disagreement UAV i sees (eq. 4: mu_i = -k z_i), affine between two packets."""
        gamma_k, t_k, count = self.own
        sent = float(count > 0)
        heard = self.inbox[:, 2] > 0
        offsets = np.where(heard, self.inbox[:, 0] - self.inbox[:, 1], 0.0)
        return (float(self.degree * sent * (gamma_k - t_k) - offsets.sum()),
                float(self.degree * sent - heard.sum()))

    def disagreement(self, t):
        """z_i(t), see `disagreement_affine`."""
        a, b = self.disagreement_affine()
        return a + b * np.asarray(t)

    def disagreement_rate(self) -> float:
        """dz_i/dt, constant between two packets."""
        return self.disagreement_affine()[1]


@typing.runtime_checkable
class ThresholdLaw(typing.Protocol):
    """A triggering law of eq. (5)'s kind: UAV i broadcasts when |e_i| reaches
    `threshold(t, t_k, view)` (t >= t_k the absolute time, t_k its last broadcast, `view`
    a `RowView`). A scenario names one by import path, `coordination.trigger: !OwnLaw
    {law: "module:Class", params: {...}}`, `params` its constructor's keywords.

    Required: `threshold(t, t_k, view)` -> float (array-valued where t, t_k or
    view.degree are arrays, as numpy gives; a law that is not is evaluated element by
    element for the analysis). It must be finite: NaN or an exception fails the run,
    naming the law and the time.

    Optional, read with getattr:
    - `name`: shown in messages (default: the import path);
    - `uses_packets = True`: the threshold reads view.own and view.inbox (e.g. the
      disagreement z_i, `RowView.disagreement`); the broadcaster then takes the inbox,
      foresees again when a packet arrives and logs the threshold it applied;
    - `form(t_k, view)` -> (c0, A, c, o): the threshold is exactly c0 + A exp(-c (t - o))
      for t >= t_k, c >= 0: the foresight's closed-form march (`kernels.march`);
    - `min_rate(t_k, view)` -> m: a lower bound on d threshold / dt for t >= t_k while the
      view holds (m = -L for a Lipschitz constant L; 0 for a non-decreasing law): the
      foresight's exact search (`march_bounded`), which cannot step over a crossing;
    - `scan_step` (s): without form or min_rate, the foresight scans the witness at this
      step (default SCAN_STEP) and bisects the first sign change: a crossing that comes
      and goes within one step can be missed (the broadcast then comes where the next
      scan point finds |e_i| above the threshold, or never).
    The witness threshold - |e_i| decides every event; a broadcast is dated by bisection
    of it (by its tangent's root for a closed form).
    """

    def threshold(self, t, t_k, view: RowView): ...


class ClosedForm(typing.NamedTuple):
    """One row's threshold c0 + A exp(-c (s - o)) after its broadcast (a law's `form`):
    what the foresight marches on exactly (`kernels.march`), with a `LawRow`'s calls."""

    c0: float
    big_a: float
    c: float
    o: float

    def __call__(self, s) -> float:
        """The threshold at s."""
        return threshold_and_rate(self, s)[0]

    def crossing(self, t, t_k, e, a, b) -> float:
        """Where w = threshold - |e_i| crossed zero before t, within [t_k, t]: the root of
        its tangent at t (`kernels._crossing`)."""
        return kernels._crossing(0.0, tuple(self), t, t_k, e, a, b)


def form_at(closed_form, t_k) -> ClosedForm:
    """The form (c0, A, c, o) after a broadcast at t_k of a law's closed form (c0, A, c,
    o, r) (`GroupThreshold.row_forms`) for one row."""
    c0, big_a, c, o, r = (float(f) for f in closed_form)
    return ClosedForm(c0, big_a, c, o + r * float(t_k))


@dataclasses.dataclass(frozen=True)
class RestartingClock:
    """alpha / sqrt(l_ii) exp(-beta (t - t_k) / 2): eq. (5) on the clock of eq. (14),
    restarted at every broadcast (law "restarting_clock")."""

    alpha: float
    beta: float
    name: typing.ClassVar[str] = "restarting_clock"

    def threshold(self, t, t_k, view):
        return self.alpha / np.sqrt(view.degree) * np.exp(-0.5 * self.beta * (t - t_k))

    def form(self, t_k, view):
        return form_at(self.closed_form(view.degree), t_k)

    def closed_form(self, degrees):
        return 0.0, self.alpha / np.sqrt(degrees), 0.5 * self.beta, 0.0, 1.0


@dataclasses.dataclass(frozen=True)
class AsPrinted:
    """alpha / sqrt(l_ii) exp(-beta t / 2): eq. (5) as printed, t absolute (law
    "as_printed")."""

    alpha: float
    beta: float
    name: typing.ClassVar[str] = "as_printed"

    def threshold(self, t, t_k, view):
        return self.alpha / np.sqrt(view.degree) * np.exp(-0.5 * self.beta * np.asarray(t))

    def form(self, t_k, view):
        return form_at(self.closed_form(view.degree), t_k)

    def closed_form(self, degrees):
        return 0.0, self.alpha / np.sqrt(degrees), 0.5 * self.beta, 0.0, 0.0


@dataclasses.dataclass(frozen=True)
class Seyboth:
    """Seyboth et al. 2013 (ref. [18]): c0 + c1 exp(-rate t), t absolute (law "seyboth")."""

    c0: float
    c1: float
    rate: float
    name: typing.ClassVar[str] = "seyboth"

    def threshold(self, t, t_k, view):
        return self.c0 + self.c1 * np.exp(-self.rate * np.asarray(t, dtype=float))

    def form(self, t_k, view):
        return form_at(self.closed_form(view.degree), t_k)

    def closed_form(self, degrees):
        return self.c0, self.c1, self.rate, 0.0, 0.0


def law_path(law) -> str:
    """The "module:Class" import path of a law class."""
    return f"{law.__module__}:{law.__qualname__}"


def import_law(path: str, folders=()):
    """The class at the import path "module:Class" (a ValueError saying why not). The
    `folders` (those of the scenario file that names it) and then the current directory
    are searched after sys.path."""
    module_name, _, attribute = path.partition(":")
    if not module_name or not attribute:
        raise ValueError("expected an import path \"module:Class\"")
    searched = []
    for folder in [*folders, os.getcwd(), None]:
        try:
            module = importlib.import_module(module_name)
            break
        except ModuleNotFoundError as error:
            if error.name != module_name.split(".")[0] or folder is None:
                where = f" on the Python path or in {', '.join(searched)}" if searched else ""
                raise ValueError(f"no module named {module_name!r}{where} ({error})"
                                 if error.name == module_name.split(".")[0] else
                                 f"importing {module_name!r} failed: {error}") from None
            if folder not in sys.path:
                sys.path.append(folder)
            searched.append(folder)
        except Exception as error:     # noqa: BLE001 - a module that raises while imported
            raise ValueError(f"importing {module_name!r} failed: {type(error).__name__}: "
                             f"{error}") from None
    found = module
    for part in attribute.split("."):
        if not hasattr(found, part):
            raise ValueError(f"module {module_name!r} has no {attribute!r}") from None
        found = getattr(found, part)
    return found


def check_law_class(law) -> list[str]:
    """Why `law` cannot be a threshold law (missing methods), or []."""
    if not inspect.isclass(law):
        return [f"it is a {type(law).__name__}, not a class"]
    missing = [name for name in ("threshold",) if not callable(getattr(law, name, None))]
    return [f"it has no method {name}(t, t_k, view)" for name in missing]


def law_parameters(law) -> tuple[list[str], list[str], bool]:
    """(required, optional, takes any keyword) of a law class's constructor."""
    try:
        signature = inspect.signature(law)
    except (TypeError, ValueError):
        return [], [], True
    required, optional, anything = [], [], False
    for p in signature.parameters.values():
        if p.kind == p.VAR_KEYWORD:
            anything = True
        elif p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            (required if p.default is p.empty else optional).append(p.name)
    return required, optional, anything


class LawRow:
    """A user law's threshold for one row from its last broadcast t_k and its view:
    calls checked (an exception or NaN is a LawError naming the law, the UAV and the
    time), the foresight's search and the dating of a crossing."""

    def __init__(self, law, name: str, t_k: float, view: RowView):
        self._law, self._name, self._t_k, self._view = law, name, float(t_k), view
        self._min_rate = ()                       # not asked yet
        self.step = float(getattr(law, "scan_step", SCAN_STEP))

    @property
    def min_rate(self) -> float | None:
        """The law's lower bound on its rate from t_k on (None: it gives none)."""
        if self._min_rate == ():
            bound = getattr(self._law, "min_rate", None)
            self._min_rate = None if bound is None else min(0.0, self._checked(
                lambda: bound(self._t_k, self._view), self._t_k, "min_rate"))
        return self._min_rate

    def _checked(self, call, t, what="threshold"):
        try:
            value = float(call())
        except LawError:
            raise
        except Exception as error:     # noqa: BLE001 - any failure of the law is named
            raise LawError(f"the trigger law {self._name} raised {type(error).__name__} "
                           f"in {what}(t = {t:.9f} s) for UAV {self._view.uav}: {error}"
                           ) from error
        if value != value:
            raise LawError(f"the trigger law {self._name} gave NaN in {what}(t = {t:.9f} s) "
                           f"for UAV {self._view.uav}")
        return value

    def __call__(self, s) -> float:
        """The threshold at s."""
        return self._checked(lambda: self._law.threshold(s, self._t_k, self._view), s)

    def march(self, s, t, e, a, b, horizon, steps=None):
        """The foresight's search from s: `march_bounded` with the law's min_rate, else
        `scan`; (s, crossed) as `kernels.march`."""
        if self.min_rate is not None:
            return march_bounded(self, self.min_rate, s, t, e, a, b, horizon,
                                 steps or BOUNDED_STEPS)
        return scan(self, self.step, s, t, e, a, b, horizon, steps or BOUNDED_STEPS)

    def crossing(self, t, t_k, e, a, b) -> float:
        """Where w = threshold - |e_i| crossed zero before t (w(t) <= 0), by bisection:
        from a bracket reached back from t by doubling steps (down to t_k)."""
        gap = lambda s: self(s) - abs(error_at(s, t, e, a, b))   # noqa: E731
        hi, h = t, 1e-12 * max(1.0, abs(t))
        lo = max(t - h, t_k)
        while lo > t_k and gap(lo) <= 0.0:
            hi, h = lo, 2.0 * h
            lo = max(t - h, t_k)
        for _ in range(200):
            if hi - lo <= 4e-16 * max(1.0, abs(t)):
                break
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if gap(mid) > 0.0 else (lo, mid)
        return hi


class GroupThreshold:
    """A threshold law bound to the rows of a group: `form(t_k, row, view=None)` gives the
    law's closed form (c0, A, c, o) where it has one, else a `LawRow`; calling it gives
    the threshold of rows at t (the analysis of a run, the control tick's check).
    `degrees`, `uavs`: per row."""

    def __init__(self, law, degrees, uavs=None, name: str | None = None):
        self.law = law
        self.degrees = np.atleast_1d(np.asarray(degrees, dtype=float))
        self.uavs = list(range(1, len(self.degrees) + 1)) if uavs is None else \
            [int(u) for u in uavs]
        self.name = name or getattr(law, "name", None) or law_path(type(law))
        self.uses_packets = bool(getattr(law, "uses_packets", False))
        self.closed = callable(getattr(law, "form", None))
        self.views = [RowView(u, float(d)) for u, d in zip(self.uavs, self.degrees)]
        self._row_forms = None if not hasattr(law, "closed_form") else tuple(
            np.ascontiguousarray(np.broadcast_to(np.asarray(f, dtype=float), len(self.degrees)))
            for f in law.closed_form(self.degrees))

    def form(self, t_k: float, row: int, view: RowView | None = None):
        """The row's threshold after a broadcast at t_k: a `ClosedForm` for a law that
        has one, else a `LawRow`; either is called for the threshold at a time and gives
        where its witness crossed zero (`crossing`)."""
        view = self.views[row] if view is None else view
        if self.closed:
            return ClosedForm(*(float(f) for f in self.law.form(t_k, view)))
        return LawRow(self.law, self.name, t_k, view)

    def row_forms(self) -> tuple | None:
        """Per row, (c0, A, c, o, r) of a built-in law's closed form, the threshold
        c0 + A exp(-c (t - o - r t_k)) (r = 1: on a clock restarted at each broadcast),
        five arrays; None for a law without `closed_form(degrees)`."""
        return self._row_forms

    def forms(self, t_k: np.ndarray, rows: np.ndarray) -> tuple:
        """The forms (c0, A, c, o) of a closed law for `rows` whose last packets were sent
        at `t_k`, as four arrays (`kernels.foresee_plain`'s): from `row_forms` where the
        law has them, else row by row."""
        if self._row_forms is not None:
            c0, big_a, c, o, r = (f[rows] for f in self._row_forms)
            return c0, big_a, c, o + r * t_k
        return tuple(np.array(f, dtype=float) for f in zip(*(
            self.form(float(tk), int(row)) for tk, row in zip(t_k, rows)))) \
            if len(rows) else (np.zeros(0),) * 4

    def __call__(self, t, t_k, rows=slice(None)):
        """The threshold at t for packets sent at t_k (arrays broadcast together) of the
        rows `rows` (an index, or an array of them broadcast with t), for a law that does
        not read the packets: at once where the law takes arrays, else element by
        element."""
        ids = np.arange(len(self.degrees))[rows]
        shape = np.broadcast(np.asarray(t), np.asarray(t_k), ids).shape
        try:
            # numpy deprecates, then refuses, a float of a one-element array (math.exp of
            # it): taken as refused on every numpy, so a law of floats goes element-wise.
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("error", DeprecationWarning)
                value = self.law.threshold(t, t_k, RowView(np.asarray(self.uavs)[ids],
                                                           self.degrees[ids]))
            return np.broadcast_to(np.asarray(value, dtype=float), shape).copy()
        except Exception:      # noqa: BLE001 - a law written for floats: element by element
            pass
        t, t_k, ids = np.broadcast_arrays(np.asarray(t, dtype=float),
                                          np.asarray(t_k, dtype=float), ids)
        out = np.empty(shape)
        for index in np.ndindex(shape):
            out[index] = self.law.threshold(float(t[index]), float(t_k[index]),
                                            self.views[int(ids[index])])
        return out


class ExponentialThreshold(GroupThreshold):
    """Eq. (5) for the rows of a group of degrees `l_ii`: `RestartingClock` (restarting
    = True, law "restarting_clock") or `AsPrinted`."""

    def __init__(self, alpha: float, beta: float, l_ii, restarting: bool):
        super().__init__((RestartingClock if restarting else AsPrinted)(alpha, beta), l_ii)


class SeybothThreshold(GroupThreshold):
    """`Seyboth` (c0 + c1 exp(-decay t)) for the rows of a group of degrees `l_ii`."""

    def __init__(self, c0: float, c1: float, decay: float, l_ii=(1.0,)):
        super().__init__(Seyboth(c0, c1, decay), l_ii)


SCAN_STEP = 1e-3  # s: a user law's scan step where it gives no bound on its rate
BOUNDED_STEPS = 10_000_000   # steps of a user law's search before a touch counts as a crossing


def march_bounded(threshold, min_rate, s, t, e, a, b, horizon, steps):
    """`march` for a threshold known only by its values (`threshold(s)`) and a lower
    bound `min_rate` on its rate: thr(s + h) >= thr(s) + min_rate h, so with e_i
    quadratic w(s + h) >= w(s) - P h - Q h^2, P = sigma de_i/ds - min_rate, Q = |b| / 2,
    and each step goes to the first root of that bound (or to where e_i would reach
    zero): it cannot pass a crossing. Near one the steps shrink geometrically, as fast as
    min_rate is close to the threshold's rate there (exactly Newton's where it is). Up
    to `steps` steps; returns (s, crossed) as `kernels.march`."""
    q = 0.5 * abs(b)
    for _ in range(steps):
        if s > horizon:
            return math.inf, True
        err = e - (s - t) * (a + 0.5 * b * (s + t))
        slope = -(a + b * s)                                # de_i/ds
        w = threshold(s) - abs(err)
        landing = LANDING * max(1.0, abs(s))
        if w <= 0.0:
            return s + landing, True
        directed = slope if err > 0.0 or (err == 0.0 and slope >= 0.0) else -slope
        p = directed - min_rate
        disc = math.sqrt(p * p + 4.0 * q * w)
        h = 2.0 * w / (p + disc) if p + disc > 0.0 else math.inf
        if directed < 0.0:
            h = min(h, abs(err) / -directed)
        if h == math.inf:
            return math.inf, True                           # w can never fall to zero
        s += max(h, landing)
    return s, False


def scan(threshold, step, s, t, e, a, b, horizon, steps):
    """The first sign change of w = threshold - |e_i| on the grid s, s + step, ... (up to
    `steps` points), bisected to round-off; (s, crossed) as `kernels.march`. Not exact: a
    crossing that comes and goes between two grid points is not seen."""
    def gap(x):
        return threshold(x) - abs(e - (x - t) * (a + 0.5 * b * (x + t)))
    if gap(s) <= 0.0:
        return s + LANDING * max(1.0, abs(s)), True
    for _ in range(steps):
        if s > horizon:
            return math.inf, True
        nxt = s + step
        if gap(nxt) <= 0.0:
            lo, hi = s, nxt
            while hi - lo > 4e-16 * max(1.0, abs(hi)):
                mid = 0.5 * (lo + hi)
                if mid in (lo, hi):
                    break
                lo, hi = (mid, hi) if gap(mid) > 0.0 else (lo, mid)
            return hi + LANDING * max(1.0, abs(hi)), True
        s = nxt
    return s, False


def zeno_bound(*, k: float, alpha: float, beta: float, l_ii: float, n: int,
               sup_v: float) -> float:
    """tau_inf of eq. (14): the positive root of
    tau = alpha / (mu_sup sqrt(l_ii)) exp(-beta tau / 2),
    with mu_sup = sqrt(2 k M / n) + k alpha sqrt(l_ii) and M = sup V (eq. 12).
    """
    mu_sup = math.sqrt(2.0 * k * sup_v / n) + k * alpha * math.sqrt(l_ii)
    a = alpha / (mu_sup * math.sqrt(l_ii))
    lo, hi = 0.0, a          # f(tau) = tau - a exp(-beta tau / 2) is increasing
    for _ in range(200):     # f(0) = -a < 0 <= f(a)
        mid = 0.5 * (lo + hi)
        if mid - a * math.exp(-0.5 * beta * mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
