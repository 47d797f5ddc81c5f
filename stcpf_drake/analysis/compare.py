"""Two runs side by side: what differs in their scenarios, their broadcasts, the times of
their events matched per UAV, and their local mission times gamma_i."""
from __future__ import annotations

from pathlib import Path  # noqa: F401 - in the annotation

import numpy as np
from pydrake.common.yaml import yaml_load

from ..simulation import Run
from ..tables import aligned


def _flat(data, prefix: str = "") -> dict:
    """Dotted keys to values; a variant's tag is the value of its own key
    (`coordination: !Periodic`)."""
    if not isinstance(data, dict):
        return {prefix: data}
    out = {}
    for key, value in data.items():
        out |= {prefix: value} if key == "_tag" else _flat(
            value, f"{prefix}.{key}" if prefix else key)
    return out


def scenario_differences(a: Run, b: Run) -> list[tuple[str, object, object]]:
    """(key, value in a, value in b) for every scenario key whose values differ."""
    fa, fb = (_flat(yaml_load(data=r.scenario.to_yaml())) for r in (a, b))
    return [(k, fa.get(k), fb.get(k)) for k in sorted(fa.keys() | fb.keys())
            if fa.get(k) != fb.get(k)]


def _nearest(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """For each of the sorted times x, the index of the nearest of the sorted times y."""
    if len(y) == 1:
        return np.zeros(len(x), dtype=int)
    j = np.clip(np.searchsorted(y, x), 1, len(y) - 1)
    return np.where(np.abs(x - y[j - 1]) <= np.abs(y[j] - x), j - 1, j)


def match_events(ta: np.ndarray, tb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices (ia, ib) of the events of one UAV paired across two runs: a and b are
    paired when each is the other's nearest in time. Events without a partner (a
    broadcast one run has and the other has not) are left out."""
    if len(ta) == 0 or len(tb) == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    to_b, to_a = _nearest(ta, tb), _nearest(tb, ta)
    ia = np.flatnonzero(to_a[to_b] == np.arange(len(ta)))
    return ia, to_b[ia]


def _common_gamma(a: Run, b: Run, n: int):
    """(gamma_a, gamma_b, how) on the log times both runs have; if they share few (logs of
    every Simulator step), b is interpolated onto a's times within the common span."""
    ta, tb = a.series["t"], b.series["t"]
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    if len(common) >= 0.5 * min(len(ta), len(tb)):
        return a.series["gamma"][:n, ia], b.series["gamma"][:n, ib], \
            f"over their {len(common)} common log times"
    keep = (ta >= max(ta[0], tb[0])) & (ta <= min(ta[-1], tb[-1]))
    gb = np.array([np.interp(ta[keep], tb, g) for g in b.series["gamma"][:n]])
    return a.series["gamma"][:n, keep], gb, \
        f"over {int(keep.sum())} log times of A (B interpolated: they share few)"


def compare_runs(a: "Run | str | Path", b: "Run | str | Path") -> dict:
    """The differences of run b from run a (two Runs, or results folders read with
    `load_run`), in plain JSON types: `scenario` (key, a, b),
    per UAV `broadcasts` [a, b] and `events` (matched, unmatched in a and in b, max and
    median |t_b - t_a| of the matched), `final_gamma` b - a, `max_gamma_difference`
    max |gamma_b - gamma_a| over the log times they share (`gamma_times` says which)."""
    from ..results import load_run
    a, b = (r if isinstance(r, Run) else load_run(r) for r in (a, b))
    n = min(a.n, b.n)
    uavs = []
    for i in range(n):
        ea, eb = a.broadcasts[i], b.broadcasts[i]
        row = {"uav": i + 1, "broadcasts": [None if e is None else int(len(e)) for e in (ea, eb)]}
        if ea is not None and eb is not None:
            ia, ib = match_events(ea[:, 0], eb[:, 0])
            dt = np.abs(eb[ib, 0] - ea[ia, 0])
            row["events"] = {"matched": int(len(ia)), "unmatched_a": int(len(ea) - len(ia)),
                             "unmatched_b": int(len(eb) - len(ib)),
                             "max_dt": float(dt.max()) if len(dt) else None,
                             "median_dt": float(np.median(dt)) if len(dt) else None}
        uavs.append(row)
    ga, gb, how = _common_gamma(a, b, n)
    return {"n": [a.n, b.n], "status": [a.status, b.status], "t_end": [a.t_end, b.t_end],
            "scenario": scenario_differences(a, b), "uavs": uavs,
            "final_gamma": [float(d) for d in b.final_gamma[:n] - a.final_gamma[:n]],
            "max_gamma_difference": [float(d) for d in np.abs(gb - ga).max(axis=1)]
            if ga.shape[1] else [None] * n,
            "gamma_times": how}


def _g(value) -> str:
    return "-" if value is None else str(value) if isinstance(value, int) else f"{value:.3g}"


def comparison_text(c: dict, name_a: str = "A", name_b: str = "B") -> str:
    """The comparison of `compare_runs` as the command line prints it."""
    lines = [f"A: {name_a}: {c['status'][0]}, {c['n'][0]} UAVs, {c['t_end'][0]:g} s",
             f"B: {name_b}: {c['status'][1]}, {c['n'][1]} UAVs, {c['t_end'][1]:g} s"]
    if c["n"][0] != c["n"][1]:
        lines.append(f"the teams differ: UAVs 1 to {min(c['n'])} are compared")
    lines.append("scenario keys that differ:" + ("" if c["scenario"] else " none"))
    lines += [f"  {key}: {va!r} -> {vb!r}" for key, va, vb in c["scenario"]]
    header = ["UAV", "broadcasts A", "B", "B-A", "matched events", "unmatched A", "B",
              "max |t_B - t_A| (s)", "median", "final gamma B-A", "max |gamma_B - gamma_A|"]
    rows = []
    for row, final, spread in zip(c["uavs"], c["final_gamma"], c["max_gamma_difference"]):
        ba, bb = row["broadcasts"]
        e = row.get("events") or dict.fromkeys(
            ("matched", "unmatched_a", "unmatched_b", "max_dt", "median_dt"))
        rows.append([str(row["uav"]), _g(ba), _g(bb),
                     "-" if None in (ba, bb) else f"{bb - ba:+d}",
                     *(_g(e[k]) for k in ("matched", "unmatched_a", "unmatched_b", "max_dt",
                                          "median_dt")), _g(final), _g(spread)])
    return "\n".join(lines) + "\n" + aligned(header, rows) + f"(gamma {c['gamma_times']})\n"
