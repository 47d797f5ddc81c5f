"""Figures of merit of a transport run (Section V): lift-off, path following, formation
keeping, cable tensions, mission completion and the broadcasts of Table I."""
from __future__ import annotations

import numpy as np

from ..mission.relay import SEGMENT
from ..physics.cables import unit_quaternions
from ..physics.config import cable_bounce
from ..physics.plant import mission_path
from ..simulation import Run

# Table I as printed, row by row, and the experiment it reports: three UAVs starting at
# 37.4, 43.5 and 49.7 s, all finished by 160 s (Section V).
PAPER_TABLE_I = {"durations_s": [110.3, 116.5, 122.6], "broadcasts": [41, 54, 62]}
PAPER_START_TIMES, PAPER_END = (37.4, 43.5, 49.7), 160.0


def clearance(physics: dict, size) -> np.ndarray:
    """The height above the ground of the payload's lowest corner, (T,): its centre's
    height less sum_j |R_zj| size_j / 2, R its rotation (upright: the bottom face's height)
    from the quaternion made unit, whatever its norm."""
    w, x, y, z = unit_quaternions(physics["payload_quaternion"])
    row = np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])
    half = np.asarray(size, dtype=float)[:, None] / 2.0
    return physics["payload_position"][2] - (np.abs(row) * half).sum(axis=0)


def lift_off_time(run: Run, height: float = 0.1) -> float | None:
    """First plant step at which the payload is `height` m clear of the ground (its lowest
    corner: a payload tipped onto an edge or a corner is still on the ground), whatever
    the log period."""
    p = run.physics
    pose = {"payload_position": p["payload_step_position"],
            "payload_quaternion": p["payload_step_quaternion"]}
    above = np.flatnonzero(clearance(pose, run.scenario.transport.payload.size) > height)
    return float(p["step_t"][above[0]]) if len(above) else None


def drift_on_the_ground(physics: dict, rest: float, slack: float = 0.5) -> tuple[float, int]:
    """How far the payload moved on the ground while no cable pulled it: its largest
    horizontal distance from where it was put over the samples at which every cable's
    tension at the payload is below `slack` N, up to the first sample at which it is 1 cm
    off its resting height `rest` (tipped or lifted); and how many samples that is."""
    z = physics["payload_position"][2]
    on_ground = np.cumprod(np.abs(z - rest) < 0.01).astype(bool)
    free = on_ground & (physics["tension_payload"] < slack).all(axis=0)
    xy = physics["payload_position"][:2]
    moved = np.linalg.norm(xy[:, free] - xy[:, :1], axis=0)
    return (float(moved.max()) if moved.size else 0.0), int(free.sum())


def _finite(x) -> float | None:
    """A figure for summary.json: None where it is not a number (JSON has no NaN)."""
    return float(x) if np.isfinite(x) else None


def plan_ends(run: Run) -> np.ndarray:
    """The mission time at which each UAV's plan reaches the end of the path: the path's
    own end, or, where the path arrives during the flight, that of the UAV's plan if it
    came to hold the whole path (inf where it never did)."""
    path = mission_path(run.scenario.transport)
    p = run.physics
    if "path_plan_end" not in p:
        return np.full(run.n, path.end())
    whole = p["path_known"][:, -1] >= path.length - 1e-9
    return np.where(whole, p["path_plan_end"], np.inf)


def finish_times(run: Run) -> list[float | None]:
    """When each UAV's gamma_i reaches the end of the mission path (`plan_ends`)."""
    t, gamma = run.series["t"], run.series["gamma"]
    out = []
    for g, end in zip(gamma, plan_ends(run)):
        done = np.flatnonzero(g >= end)
        out.append(float(t[done[0]]) if len(done) else None)
    return out


def path_following_error(run: Run) -> np.ndarray:
    """|p_i(t) - p_i^d(gamma_i(t))|, (N, T) on the physics log's times."""
    p = run.physics
    return np.linalg.norm(p["uav_position"] - p["desired_position"], axis=1)


def formation_error(run: Run) -> np.ndarray:
    """Formation-keeping error: the distance of each UAV from its place in the formation
    about the team's centroid, |(p_i - p_mean) - (r_i - r_mean)|, (N, T); on a path that
    turns the formation (`transport.path: !Waypoints`), r_i turned with the heading at the
    team's mean mission time, or, on a path that arrives during the flight, where each
    UAV flies its own plan, at the team's mean distance along it: the spread of a team
    whose UAVs hold at different times counts."""
    physics = run.physics
    positions = physics["uav_position"]
    path = mission_path(run.scenario.transport)
    if "path_distance" in physics:
        s = np.interp(physics["t"], physics["t_uav"], physics["path_distance"].mean(axis=0))
        r = path.formation_at(run.scenario.transport.formation, s)
    else:
        mean_gamma = np.interp(physics["t"], run.series["t"],
                               run.series["gamma"].mean(axis=0))
        r = path.formation(run.scenario.transport.formation, mean_gamma)
    relative = positions - positions.mean(axis=0, keepdims=True)
    return np.linalg.norm(relative - (r - r.mean(axis=0)), axis=1)


def payload_swing(uav_position: np.ndarray, payload_position: np.ndarray) -> np.ndarray:
    """The payload's swing, (T,) degrees: the angle from the vertical of the line from the
    payload to the UAVs' centroid (0 under a level formation at rest), from the UAVs'
    positions (N, 3, T) and the payload's (3, T)."""
    d = uav_position.mean(axis=0) - payload_position
    return np.degrees(np.arctan2(np.hypot(d[0], d[1]), d[2]))


def _stats(values: np.ndarray, keep: np.ndarray) -> dict:
    v = values[:, keep]
    return {"max": [float(x) for x in v.max(axis=1)],
            "rms": [float(x) for x in np.sqrt((v ** 2).mean(axis=1))]}


def paper_table_one(scenario) -> list[dict] | None:
    """Table I's row for each UAV of the scenario, or None where the paper does not apply:
    only the paper's team (three UAVs starting at 37.4, 43.5 and 49.7 s, 160 s). Table I's
    durations 110.3 / 116.5 / 122.6 s are 160 s minus the starts of UAVs 3, 2, 1, so its rows
    run opposite to the starts: UAV i is the paper's row 4 - i."""
    starts = scenario.team.start_times
    if len(starts) != len(PAPER_START_TIMES) or scenario.duration != PAPER_END or \
            not np.allclose(starts, PAPER_START_TIMES, rtol=0.0, atol=1e-9):
        return None
    rows = range(len(starts) - 1, -1, -1)
    return [{"row": r + 1, "duration_s": PAPER_TABLE_I["durations_s"][r],
             "broadcasts": PAPER_TABLE_I["broadcasts"][r]} for r in rows]


def table_one(run: Run, rate: float = 10.0) -> list[dict]:
    """Table I: per UAV its mission duration (from its start to the end of the run, as the
    paper counts it: all finished at 160 s), the broadcasts that continuous broadcasting
    at `rate` Hz needs over it, the self-triggered broadcasts and the reduction; beside
    them the paper's row (`paper_table_one`) for a run of the paper's whole experiment."""
    paper = paper_table_one(run.scenario) if run.t_end >= PAPER_END else None
    rows = []
    for i, start in enumerate(run.scenario.team.start_times):
        events = run.broadcasts[i]
        sent = int(len(events)) if events is not None else None
        duration = max(0.0, run.t_end - start)       # 0: a run that ended before its start
        continuous = int(np.floor(duration * rate)) + 1 if run.t_end >= start else 0
        rows.append({"uav": i + 1, "duration_s": duration,
                     "continuous_10Hz": continuous,
                     "self_triggered": sent,
                     "reduction": None if sent is None or continuous == 0
                     else 1.0 - sent / continuous,
                     "paper_row": paper[i]["row"] if paper else None,
                     "paper_duration_s": paper[i]["duration_s"] if paper else None,
                     "paper_broadcasts": paper[i]["broadcasts"] if paper else None})
    return rows


def transport_summary(run: Run) -> dict:
    p = run.physics
    lift = lift_off_time(run)
    keep = p["t"] >= (lift if lift is not None else np.inf)
    n = run.n
    top, low = p["tension_max"], p["tension_min"]      # over every plant step, not the log
    out = {
        "lift_off_time_s": lift,
        "finish_time_s": finish_times(run),
        "payload_final_position": [float(v) for v in p["payload_position"][:, -1]],
        "cable_tension_min_N": float(low[:n].min()),
        "cable_tension_max_N": float(top[:n].max()),
        "cable_tension_max_at_s": _finite(p["tension_max_at"][np.argmax(top[:n])]),
        "cable_tension_at_payload_min_N": float(low[n:].min()),
        "cable_tension_at_payload_max_N": float(top[n:].max()),
        "cable_events": int(len(p["cable_events"])),
        "cable_breaks": [{"cable": i + 1, "time_s": float(t)}
                         for i, t in enumerate(p["cable_broken_at"]) if not np.isnan(t)],
        "table_I": table_one(run),
        "cable_bounce": cable_bounce(run.scenario.transport, n, run.scenario.duration),
    }
    if keep.any():
        out["path_following_error_m"] = _stats(path_following_error(run), keep)
        out["formation_error_m"] = _stats(formation_error(run), keep)
        # over every plant step, as the tensions and the lift-off
        steps = p["step_t"] >= lift
        out["payload_swing_max_deg"] = float(payload_swing(p["uav_step_position"],
                                                           p["payload_step_position"])[steps].max())
    if "path_held" in p:
        out["online_path"] = online_summary(run)
    return out


def online_summary(run: Run) -> dict:
    """What a path that arrives during the flight cost (docs/online_path.md): when each
    UAV got each segment (mission s; None: never), the copies and receipts each UAV sent
    and how many of each were lost; how long each UAV stood still short of the path's end
    once its mission had begun (`held_still_s`: its desired path not moving; the ramps
    down and up around a stop are not in it); and the time each lost (`time_lost_s`: the
    mission time at which its plan reaches the path's end less that of the path known at
    take-off, None where the whole path never reached it)."""
    p = run.physics
    traffic, held = p["path_traffic"], p["path_held"]
    kind, sender, lost = traffic[:, 1], traffic[:, 2].astype(int), traffic[:, 5] > 0
    copies = kind == SEGMENT
    n = run.n
    mission = run.scenario.transport.path.mission()
    t = p["t_uav"]
    speed = np.linalg.norm(np.gradient(p["desired_position"], t, axis=-1), axis=1)
    gamma = np.array([np.interp(t, run.series["t"], g) for g in run.series["gamma"]])
    short = p["path_known"] < mission.length - 1e-6
    still = (speed < 1e-6) & short & (gamma > mission.up)
    dt = np.gradient(t)
    ends = plan_ends(run)
    return {
        "segments": int(held.shape[1]),
        "held_at_s": [[None if not np.isfinite(x) else float(x) for x in row] for row in held],
        "copies_sent": [int(np.sum(copies & (sender == i))) for i in range(1, n + 1)],
        "receipts_sent": [int(np.sum(~copies & (sender == i))) for i in range(1, n + 1)],
        "copies_lost": int(np.sum(copies & lost)),
        "receipts_lost": int(np.sum(~copies & lost)),
        "held_still_s": [float(np.sum(dt[row])) for row in still],
        "time_lost_s": [float(x - mission.plan.end) if np.isfinite(x) else None
                        for x in ends],
    }
