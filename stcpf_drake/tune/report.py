"""A study's report: trials.csv, the Pareto front (pareto.csv, a scenario.yaml for each of
its points, pareto.png) and the front as text, from the study's trials."""
from __future__ import annotations

import contextlib
import dataclasses
import io
from pathlib import Path

from pydrake.common.yaml import yaml_load

from ..results import _atomic_write
from ..sweep import FAILED, _rewrite, read_table
from ..tables import aligned
from .spec import MISSING, REFERENCES, Tune, describe, objective


@dataclasses.dataclass
class TuneResult:
    """What a study wrote: its folder, trials, front and references."""

    out: Path
    trials: list[dict]              # trials.csv's rows
    pareto: list[dict]              # pareto.csv's rows
    references: dict                # name -> summary
    interrupted: bool = False


def dominates(a, b) -> bool:
    """a is no worse than b in every objective and better in one (all minimised)."""
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def _params(frozen, tune: Tune) -> dict:
    return {p.key: frozen.params.get(p.key) for p in tune.params}


def trial_rows(tune: Tune, study) -> list[dict]:
    """trials.csv: a row a trial."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        values = t.values if t.values is not None else [None] * len(tune.objectives)
        broken = [k for k, v in t.constraints.items() if v > 0]
        rows.append({"number": t.number, "state": t.state.name, **_params(t, tune),
                     **dict(zip(tune.objectives, values)),
                     "feasible": "" if t.values is None else str(not broken).lower(),
                     "violates": " ".join(broken), "status": t.user_attrs.get("status", ""),
                     "reason": t.user_attrs.get("reason") or ""})
    return rows


def write_outputs(tune: Tune, out: Path, study, references: dict) -> TuneResult:
    """trials.csv, pareto.csv, pareto/trial_<n>/scenario.yaml and pareto.png."""
    rows = trial_rows(tune, study)
    columns = list(rows[0]) if rows else ["number", "state"] + [p.key for p in tune.params] \
        + tune.objectives + ["feasible", "violates", "status", "reason"]
    _rewrite(out / "trials.csv", columns, rows)
    front = sorted(study.best_trials, key=lambda t: tuple(t.values))
    by_number = {r["number"]: r for r in rows}
    pareto = []
    folder = out / "pareto"
    for t in front:
        place = folder / f"trial_{t.number:04d}"
        place.mkdir(parents=True, exist_ok=True)
        described = ", ".join(f"{n} = {v:.4g}" for n, v in zip(tune.objectives, t.values))
        text = tune.scenario_text(_params(t, tune), description=(
            f"Pareto point of a tune of {Path(tune.base).stem}: trial {t.number}, "
            f"{described}"))
        _atomic_write(place / "scenario.yaml", text.encode())
        pareto.append({**by_number[t.number], "scenario": str(place.relative_to(out) /
                                                              "scenario.yaml")})
    kept = {f"trial_{t.number:04d}" for t in front}
    for old in folder.glob("trial_*") if folder.is_dir() else []:
        if old.name not in kept and (old / "scenario.yaml").is_file():
            (old / "scenario.yaml").unlink()
            with contextlib.suppress(OSError):
                old.rmdir()
    _rewrite(out / "pareto.csv", [c for c in columns if c not in ("violates", "feasible")]
             + ["scenario"], pareto)
    figure_pareto(tune, rows, pareto, references, out / "pareto.png")
    return TuneResult(out, read_table(out / "trials.csv"), read_table(out / "pareto.csv"),
                      references)


def _short_names(keys: list[str]) -> dict[str, str]:
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(keys, last)}


def own_values(tune: Tune) -> dict:
    """The searched keys' values in the scenario as given."""
    plain = yaml_load(data=tune.scenario_text())
    out = {}
    for p in tune.params:
        value = plain
        for part in p.key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        out[p.key] = value
    return out


def figure_pareto(tune: Tune, rows: list[dict], pareto: list[dict], references: dict,
                  path: Path):
    """pareto.png: every trial with objectives (feasible, infeasible), the front, and
    the reference runs; a panel per pair of objectives."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    names = tune.objectives
    pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names))]
    fig, axes = plt.subplots(1, len(pairs), figsize=(7.5 * len(pairs), 5.2), squeeze=False)
    done = [r for r in rows if r["state"] == "COMPLETE"]
    front_numbers = {r["number"] for r in pareto}
    short = _short_names([p.key for p in tune.params])
    own = ", ".join(f"{short[k]} = {v:g}" for k, v in own_values(tune).items()
                    if isinstance(v, (int, float)))
    marks = {"own": ("*", "k", 16), "periodic": ("s", "tab:green", 9),
             "continuous": ("D", "tab:purple", 8)}
    for ax, (i, j) in zip(axes[0], pairs):
        x, y = names[i], names[j]
        for feasible, style in ((False, dict(marker="x", color="0.6", ls="",
                                             label="trial breaking a constraint")),
                                (True, dict(marker="o", color="tab:blue", ls="", alpha=0.5,
                                            label="trial"))):
            pick = [r for r in done if (r["feasible"] == "true") == feasible
                    and r["number"] not in front_numbers]
            if pick:
                ax.plot([r[x] for r in pick], [r[y] for r in pick], **style)
        front = sorted(pareto, key=lambda r: r[x])
        if front:
            ax.plot([r[x] for r in front], [r[y] for r in front], "o", color="tab:red",
                    ms=7, label=f"Pareto front ({len(front)} trials)")
            if len(names) == 2:
                ax.step([r[x] for r in front], [r[y] for r in front], where="post",
                        color="tab:red", lw=1)
        for name, (marker, color, size) in marks.items():
            label = REFERENCES[name][0] + (f" ({own})" if name == "own" else "")
            summary = references.get(name) or {}
            if summary.get("status") == FAILED:
                continue
            vx, vy = objective(summary, x), objective(summary, y)
            vx, vy = (None if v is MISSING else v for v in (vx, vy))
            if vx is not None and vy is not None:
                ax.plot([vx], [vy], marker=marker, color=color, ms=size, ls="",
                        label=label)
            elif vy is not None:
                ax.axhline(vy, color=color, ls=":", label=f"{label} (no {x})")
            elif vx is not None:
                ax.axvline(vx, color=color, ls=":", label=f"{label} (no {y})")
        for axis, key in ((ax.xaxis, x), (ax.yaxis, y)):
            seen = [float(r[key]) for r in done] + [
                v for s in references.values() if s.get("status") != FAILED
                for v in [objective(s, key)] if isinstance(v, float)]
            positive = [v for v in seen if v > 0]
            if positive and len(positive) == len(seen) and max(positive) > 10 * min(positive):
                (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
                axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    searched = ", ".join(f"{short[p.key]} in [{p.low:g}, {p.high:g}]"
                         + (" (log)" if p.log else "") for p in tune.params)
    fig.suptitle(f"{Path(tune.base).stem}: {len(rows)} trials, {len(pareto)} on the Pareto "
                 f"front (all objectives minimised)\n{searched}", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    _atomic_write(path, buffer.getvalue())


def front_text(tune: Tune, result: TuneResult) -> str:
    """The Pareto front as aligned text, and where the scenario's own parameters stand."""
    keys = [p.key for p in tune.params]
    short = _short_names(keys)
    lines = [[r["number"]] + [f"{float(r[k]):.4g}" for k in keys]
             + [f"{float(r[o]):.4g}" for o in tune.objectives] for r in result.pareto]
    text = aligned(["trial"] + [short[k] for k in keys] + tune.objectives, lines)
    own = result.references.get("own") or {}
    values = [objective(own, o) for o in tune.objectives]
    if all(isinstance(v, float) for v in values):
        beaten = [r for r in result.pareto
                  if dominates([float(r[o]) for o in tune.objectives], values)]
        text += (f"its own parameters ({describe(own_values(tune))}): "
                 + ", ".join(f"{o} {v:.4g}" for o, v in zip(tune.objectives, values))
                 + (f"; dominated by {len(beaten)} of the {len(result.pareto)} Pareto points "
                    f"(trial{'s' if len(beaten) > 1 else ''} "
                    f"{', '.join(r['number'] for r in beaten)})" if beaten else
                    "; no Pareto point dominates it") + "\n")
