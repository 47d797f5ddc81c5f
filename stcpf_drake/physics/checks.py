"""Checks of a scenario's `transport` section, before any Drake system is built."""
from __future__ import annotations

import math

import numpy as np

from ..scenario import CABLE_MODELS, Reel
from .cables import coupling_radius, largest_stable_step
from .plant import (CORNER_RADIUS, initial_positions, mission_path, payload_attachments,
                    resting_height, rope)
from .quadrotor import GRAVITY, QuadrotorModel
from .reel import length_points

MAX_BEADS = 200

CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
PAYLOAD_STARTS = ("ground", "hanging")
REPLAY_CAMERAS = ("follow", "fixed")


def check_cable(scenario, check, positive):
    """The cable's model and its length schedule: positive, within the rope's length."""
    t = scenario.transport
    cable = t.cable
    check(cable.model in CABLE_MODELS, "transport.cable.model", cable.model,
          f"allowed: {', '.join(CABLE_MODELS)}")
    length = cable.length
    if isinstance(length, Reel):
        for key in ("start", "rate", "begin", "end"):
            value = getattr(length, key)
            check(isinstance(value, (int, float)) and not math.isnan(value)
                  and (key == "end" or math.isfinite(value)), f"transport.cable.length.{key}",
                  value, "must be a number")
        positive("transport.cable.length.start", length.start)
        check(length.begin >= 0.0, "transport.cable.length.begin", length.begin,
              "must be >= 0 s")
        check(length.end > length.begin, "transport.cable.length.end", length.end,
              f"must be after begin ({length.begin} s)")
    elif isinstance(length, list):
        check(len(length) > 0, "transport.cable.length", length,
              "a schedule needs at least one [t, L] point")
        for i, point in enumerate(length):
            check(len(point) == 2 and all(math.isfinite(v) for v in point),
                  f"transport.cable.length[{i}]", point, "a point is [t, L]: a time in s and "
                  "a length in m, both finite")
            check(point[0] >= 0.0 and (i == 0 or point[0] >= length[i - 1][0]),
                  f"transport.cable.length[{i}]", point,
                  "times must be >= 0 and in increasing order")
    else:
        positive("transport.cable.length", length)
    points = length_points(cable, scenario.duration)
    rope_length = cable.initial_length if cable.rope_length is None else cable.rope_length
    if cable.rope_length is not None:
        positive("transport.cable.rope_length", cable.rope_length)
    for when, L in points:
        check(L > 0.0, "transport.cable.length", length,
              f"asks for a length of {L:g} m at t = {when:g} s: a cable must be longer than 0")
        check(L <= rope_length, "transport.cable.length", length,
              f"asks for {L:g} m at t = {when:g} s, more than the rope's {rope_length:g} m "
              "(transport.cable.rope_length; null: the length at t = 0)")
    if cable.model == "beads":
        check(isinstance(cable.segments, int) and 1 <= cable.segments <= MAX_BEADS,
              "transport.cable.segments", cable.segments,
              f"the number of beads: an integer from 1 to {MAX_BEADS}")
        positive("transport.cable.density", cable.density)
        check(t.plant.time_step > 0.0, "transport.plant.time_step", t.plant.time_step,
              "the beads are stepped with the plant: cable.model beads needs a discrete plant "
              "(time_step > 0)")


def check_stability(scenario, check):
    """The pull of a cable is applied for a whole plant step: at the shortest length the
    schedule asks, a cable and its share of the payload must be stable at that step."""
    t, cable = scenario.transport, scenario.transport.cable
    h = t.plant.time_step
    if h > 0.0:
        shortest = min(L for _, L in length_points(cable, scenario.duration))
        beads = cable.segments if cable.model == "beads" else 0
        share = t.payload.mass / scenario.n
        if coupling_radius(rope(t), shortest, beads, share, h) > 1.0:
            what = f"{beads} beads" if beads else "a massless cable"
            check(False, "transport.plant.time_step", h,
                  f"{what} of {shortest:g} m (the shortest the length schedule asks) with its "
                  f"share of the payload ({share:.3g} kg) is unstable at this step: the pull "
                  "of a cable is applied for a whole plant step; it needs a plant step of at "
                  f"most {largest_stable_step(rope(t), shortest, beads, share):.4g} s "
                  "(or a longer, softer cable)")


def check_transport(scenario, check, positive, non_negative):
    t = scenario.transport
    n = scenario.n
    check_cable(scenario, check, positive)
    check(len(t.formation) == n, "transport.formation", f"{len(t.formation)} offsets",
          f"give one offset r_i per UAV ({n}, one per team.start_times), or none with "
          "team.generate for a regular polygon")
    for i, r in enumerate(t.formation):
        check(len(r) == 3 and all(math.isfinite(v) for v in r), f"transport.formation[{i}]",
              r, "an offset is [x, y, z] in metres")
    q, p, cable = t.quadrotor, t.payload, t.cable
    length = cable.initial_length
    for key, value in (("quadrotor.mass", q.mass), ("quadrotor.wheelbase", q.wheelbase),
                       ("quadrotor.max_takeoff_mass", q.max_takeoff_mass),
                       ("quadrotor.thrust_to_weight", q.thrust_to_weight),
                       ("payload.mass", p.mass),
                       ("cable.diameter", cable.diameter),
                       ("cable.youngs_modulus", cable.youngs_modulus),
                       ("cable.breaking_strain", cable.breaking_strain),
                       ("path.radius", t.path.radius),
                       ("control.period", t.control.period),
                       ("control.inner_period", t.control.inner_period),
                       ("control.position_gain", t.control.position_gain),
                       ("control.max_speed", t.control.max_speed),
                       ("control.velocity_gain", t.control.velocity_gain),
                       ("control.attitude_frequency", t.control.attitude_frequency),
                       ("control.attitude_damping", t.control.attitude_damping),
                       ("control.max_tilt_deg", t.control.max_tilt_deg),
                       ("wind.gust_time_constant", t.wind.gust_time_constant)):
        positive(f"transport.{key}", value)
    for key, value in (("quadrotor.yaw_moment_ratio", q.yaw_moment_ratio),
                       ("quadrotor.attachment", q.attachment),
                       ("payload.attach_radius", p.attach_radius),
                       ("cable.damping_ratio", cable.damping_ratio),
                       ("control.velocity_integral_gain", t.control.velocity_integral_gain),
                       ("wind.gust_intensity", t.wind.gust_intensity),
                       ("wind.uav_drag_area", t.wind.uav_drag_area),
                       ("wind.payload_drag_area", t.wind.payload_drag_area),
                       ("plant.time_step", t.plant.time_step)):
        non_negative(f"transport.{key}", value)
    check(q.max_takeoff_mass > q.mass, "transport.quadrotor.max_takeoff_mass",
          q.max_takeoff_mass, f"must exceed the quadrotor's mass ({q.mass} kg)")
    check(t.control.max_tilt_deg < 80, "transport.control.max_tilt_deg", t.control.max_tilt_deg,
          "must be below 80 degrees")
    check(t.control.inner_period <= t.control.period, "transport.control.inner_period",
          t.control.inner_period, f"must not exceed control.period ({t.control.period} s)")
    check(len(p.size) == 3 and all(math.isfinite(v) and v > 2 * CORNER_RADIUS for v in p.size),
          "transport.payload.size", p.size,
          f"the box's edges [x, y, z] in metres, each finite and more than {2 * CORNER_RADIUS:g}")
    half = min(p.size[0], p.size[1]) / 2.0
    check(p.point_mass or p.attach_radius <= half, "transport.payload.attach_radius",
          p.attach_radius, f"must lie on the payload's top face: at most {half:g} m, half its "
          "shorter edge (transport.payload.size)")
    check(len(t.wind.mean) == 3 and all(math.isfinite(v) for v in t.wind.mean),
          "transport.wind.mean", t.wind.mean, "a wind velocity is [x, y, z] in m/s")
    check(p.start in PAYLOAD_STARTS, "transport.payload.start", p.start,
          f"allowed: {', '.join(PAYLOAD_STARTS)}")
    check(t.replay_camera in REPLAY_CAMERAS, "transport.replay_camera", t.replay_camera,
          f"allowed: {', '.join(REPLAY_CAMERAS)}")
    check(t.plant.contact_model in CONTACT_MODELS, "transport.plant.contact_model",
          t.plant.contact_model, f"allowed: {', '.join(CONTACT_MODELS)}")
    model = QuadrotorModel.from_config(q)
    ropes = n * cable.density * cable.initial_length if cable.model == "beads" else 0.0
    team_weight = (n * q.mass + p.mass + ropes) * GRAVITY
    capacity = n * 4 * model.max_rotor_thrust
    check(team_weight < capacity, "transport.payload.mass", p.mass,
          f"the team cannot lift it: {n} UAVs of {q.mass} kg, the payload"
          f"{f' and {ropes:.2f} kg of rope' if ropes else ''} weigh "
          f"{team_weight:.0f} N, the rotors give at most {capacity:.0f} N "
          "(quadrotor.thrust_to_weight x max_takeoff_mass)")
    below = np.array([0.0, 0.0, -q.attachment])
    start = np.asarray(mission_path(t).position(0.0))
    uavs = [start + np.asarray(r, dtype=float) for r in t.formation]
    resting = np.array([0.0, 0.0, resting_height(t)])
    for i, (uav, attach) in enumerate(zip(uavs, payload_attachments(t))):
        a = uav + below
        b = resting + attach
        horizontal = math.hypot(a[0] - b[0], a[1] - b[1])
        check(length > horizontal, "transport.cable.length", cable.length,
              f"shorter than the {horizontal:.2f} m from UAV {i + 1}'s formation offset to its "
              "attachment on the payload: the payload could never leave the ground")
        check(uav[2] > t.min_altitude, "transport.path.start_altitude", t.path.start_altitude,
              f"UAV {i + 1} would start below transport.min_altitude ({t.min_altitude} m)")
        if p.start == "ground":
            distance = float(np.linalg.norm(a - b))
            highest = b[2] + math.sqrt(length ** 2 - horizontal ** 2) + q.attachment
            check(distance <= length, "transport.path.start_altitude",
                  t.path.start_altitude,
                  f"cable {i + 1} would start stretched ({distance:.2f} m > {length:g} m) "
                  f"over the payload on the ground; start at most {highest:.2f} m high")
    if p.start == "hanging":
        z = initial_positions(t)[1][2]
        rest = resting_height(t)
        check(z > rest, "transport.path.start_altitude", t.path.start_altitude,
              f"too low for the payload to hang: it would be {rest - z:.2f} m into the "
              "ground; use payload.start: ground or fly higher")
    check_stability(scenario, check)
