"""Tuning: the Pareto set of communication against synchronisation over scenario keys.

A study searches chosen scenario keys over ranges (uniform, or log-uniform) with an
Optuna multi-objective sampler for the trials no other trial dominates, in two or more
objectives read from each run's summary (the summary.json of `stcpf-drake run`): by
default the team's broadcasts (`broadcasts_total`) and `max_disagreement`, the trade-off
of Remark 2; for a transport, the broadcasts and the formation-keeping error after
lift-off (`transport.formation_error_m.rms`, its worst UAV). Trials that break a
constraint (`zeno`: the law's Zeno condition holds, `completed`: the run's status is
completed) are kept but never on the front.

A trial runs as a sweep's point does (sweep.run_yaml), in local worker processes or on a
Dask cluster. The study lives in FOLDER/study.db (SQLite): a rerun continues it, running
only the trials still missing to --trials (and those an interruption left unfinished,
with their own parameters); Ctrl-C or SIGTERM keeps every finished trial. A trial whose
parameters the scenario refuses, or whose run raises, is a failed trial (its reason
recorded); the study goes on.

The folder then holds trials.csv (a row a trial: its number, state, parameters, each
objective under its summary key, feasibility, the run's status and reason), pareto.csv
(the front's rows), pareto.png (the front among every trial, with the scenario's own
parameters, 10 Hz periodic broadcasting and the continuous protocol marked, from
references.json), and pareto/trial_<n>/scenario.yaml for each Pareto point, ready for
`stcpf-drake run`.

The tune file's keys and the tables' columns: docs/studies.md. The study is specified in
spec.py, run by runner.py and reported by report.py.
"""
from __future__ import annotations

from .report import TuneResult, dominates, figure_pareto, front_text, own_values, trial_rows
from .report import write_outputs
from .runner import open_study, run_references, run_tune
from .spec import (CONSTRAINTS, DEFAULT_OBJECTIVES, MISSING, PARAM_FORM, REFERENCES, SAMPLERS,
                   TRANSPORT_OBJECTIVES, TUNE_KEYS, Param, Tune, is_tune_file, load_tune,
                   numbers, objective, parse_param, violations)

__all__ = ["CONSTRAINTS", "DEFAULT_OBJECTIVES", "MISSING", "PARAM_FORM", "REFERENCES",
           "SAMPLERS", "TRANSPORT_OBJECTIVES", "TUNE_KEYS", "Param", "Tune", "TuneResult",
           "dominates", "figure_pareto", "front_text", "is_tune_file", "load_tune", "numbers",
           "objective", "open_study", "own_values", "parse_param", "run_references",
           "run_tune", "trial_rows", "violations", "write_outputs"]
