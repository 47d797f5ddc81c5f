"""Checks of a scenario's `transport` section, before any Drake system is built."""
from __future__ import annotations

import math

import numpy as np

from .plant import initial_positions, mission_path, payload_attachments
from .quadrotor import GRAVITY, QuadrotorModel

CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
PAYLOAD_STARTS = ("ground", "hanging")
REPLAY_CAMERAS = ("follow", "fixed")


def check_transport(scenario, check, positive, non_negative):
    t = scenario.transport
    n = scenario.n
    check(len(t.formation) == n, "transport.formation", f"{len(t.formation)} offsets",
          f"give one offset r_i per UAV ({n}, one per team.start_times), or none with "
          "team.generate for a regular polygon")
    for i, r in enumerate(t.formation):
        check(len(r) == 3 and all(math.isfinite(v) for v in r), f"transport.formation[{i}]",
              r, "an offset is [x, y, z] in metres")
    q, p, cable = t.quadrotor, t.payload, t.cable
    for key, value in (("quadrotor.mass", q.mass), ("quadrotor.wheelbase", q.wheelbase),
                       ("quadrotor.max_takeoff_mass", q.max_takeoff_mass),
                       ("quadrotor.thrust_to_weight", q.thrust_to_weight),
                       ("payload.mass", p.mass), ("payload.radius", p.radius),
                       ("cable.length", cable.length), ("cable.diameter", cable.diameter),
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
    check(p.attach_radius <= p.radius, "transport.payload.attach_radius", p.attach_radius,
          f"must lie on the payload (radius {p.radius} m)")
    check(len(t.wind.mean) == 3 and all(math.isfinite(v) for v in t.wind.mean),
          "transport.wind.mean", t.wind.mean, "a wind velocity is [x, y, z] in m/s")
    check(p.start in PAYLOAD_STARTS, "transport.payload.start", p.start,
          f"allowed: {', '.join(PAYLOAD_STARTS)}")
    check(t.replay_camera in REPLAY_CAMERAS, "transport.replay_camera", t.replay_camera,
          f"allowed: {', '.join(REPLAY_CAMERAS)}")
    check(t.plant.contact_model in CONTACT_MODELS, "transport.plant.contact_model",
          t.plant.contact_model, f"allowed: {', '.join(CONTACT_MODELS)}")
    model = QuadrotorModel.from_config(q)
    team_weight = (n * q.mass + p.mass) * GRAVITY
    capacity = n * 4 * model.max_rotor_thrust
    check(team_weight < capacity, "transport.payload.mass", p.mass,
          f"the team cannot lift it: {n} UAVs of {q.mass} kg and the payload weigh "
          f"{team_weight:.0f} N, the rotors give at most {capacity:.0f} N "
          "(quadrotor.thrust_to_weight x max_takeoff_mass)")
    below = np.array([0.0, 0.0, -q.attachment])
    start = np.asarray(mission_path(t).position(0.0))
    uavs = [start + np.asarray(r, dtype=float) for r in t.formation]
    resting = np.array([0.0, 0.0, p.radius])
    for i, (uav, attach) in enumerate(zip(uavs, payload_attachments(t))):
        a = uav + below
        b = resting + attach
        horizontal = math.hypot(a[0] - b[0], a[1] - b[1])
        check(cable.length > horizontal, "transport.cable.length", cable.length,
              f"shorter than the {horizontal:.2f} m from UAV {i + 1}'s formation offset to its "
              "attachment on the payload: the payload could never leave the ground")
        check(uav[2] > t.min_altitude, "transport.path.start_altitude", t.path.start_altitude,
              f"UAV {i + 1} would start below transport.min_altitude ({t.min_altitude} m)")
        if p.start == "ground":
            distance = float(np.linalg.norm(a - b))
            highest = b[2] + math.sqrt(cable.length ** 2 - horizontal ** 2) + q.attachment
            check(distance <= cable.length, "transport.path.start_altitude",
                  t.path.start_altitude,
                  f"cable {i + 1} would start stretched ({distance:.2f} m > {cable.length} m) "
                  f"over the payload on the ground; start at most {highest:.2f} m high")
    if p.start == "hanging":
        z = initial_positions(t)[1][2]
        check(z > p.radius, "transport.path.start_altitude", t.path.start_altitude,
              f"too low for the payload to hang: it would be {z - p.radius:.2f} m into the "
              "ground; use payload.start: ground or fly higher")
