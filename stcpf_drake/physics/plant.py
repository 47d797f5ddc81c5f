"""The MultibodyPlant of the tethered transport: quadrotors, payload, ground."""
from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
from pydrake.geometry import (AddCompliantHydroelasticProperties, AddContactMaterial,
                              AddRigidHydroelasticProperties, Box, Cylinder,
                              DefaultProximityProperties, HalfSpace, ProximityProperties,
                              SceneGraphConfig, Sphere)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction, MultibodyPlant,
                                     MultibodyPlantConfig, PropellerInfo)
from pydrake.multibody.tree import RigidBody, SpatialInertia, UnitInertia

from ..mission.path import MissionPath, WaypointPath
from .cables import Cable, FloatingBodyIndex, Rope, sag_of, sagging_tension
from .quadrotor import GRAVITY, QuadrotorModel

GROUND_FRICTION = CoulombFriction(0.8, 0.6)
# The payload touches the ground at spheres this small in its corners (see `add_payload`).
CORNER_RADIUS = 1e-3
# Under hydroelastic contact the payload is a compliant box of this modulus (Pa; Drake's
# default): resting on a face, the default payload's 16.7 N sink it about 3 um into the
# rigid ground. A box's pressure field needs no mesh resolution; SceneGraph asks for a
# hint all the same.
PAYLOAD_MODULUS = 1e7
PAYLOAD_RESOLUTION = 0.02


def mission_path(transport) -> MissionPath | WaypointPath:
    """p_mission of `transport.path`: the paper's climb and circle, or the waypoints'."""
    return transport.path.mission()


def online_path(transport) -> bool:
    """Whether the path's waypoints arrive during the flight (`transport.path.online`)."""
    return getattr(getattr(transport.path, "online", None), "during_flight", False)


def payload_attachments(transport) -> list[np.ndarray]:
    """Cable attachment points in the payload frame: the centre for a point mass, else
    `attach_radius` from the top face's centre toward each UAV's formation offset."""
    p = transport.payload
    if p.point_mass:
        return [np.zeros(3) for _ in transport.formation]
    out = []
    for r in transport.formation:
        horizontal = np.array([r[0], r[1], 0.0])
        norm = np.linalg.norm(horizontal)
        direction = horizontal / norm if norm > 0 else np.zeros(3)
        out.append(p.attach_radius * direction + np.array([0.0, 0.0, p.size[2] / 2.0]))
    return out


def resting_height(transport) -> float:
    """The height of the payload's centre resting upright on the ground."""
    return transport.payload.size[2] / 2.0


def hanging_height(transport, uavs: list[np.ndarray]) -> float:
    """The payload's height at rest on taut massless cables below the UAVs (static balance:
    sum_i T_i h_i / d_i - W_i / 2 = m g, T_i the static tension of `sagging_tension`, W_i
    the rope's weight, half of it on the payload), found by bisection."""
    cable = transport.cable
    L, compliance = cable.initial_length, cable.initial_length / axial_stiffness(cable)
    rope_weight = cable.density * GRAVITY
    weight = transport.payload.mass * GRAVITY
    tops = [u + np.array([0.0, 0.0, -transport.quadrotor.attachment]) for u in uavs]
    attach = payload_attachments(transport)

    def net_lift(z):
        lift = 0.0
        for top, a in zip(tops, attach):
            delta = top - (np.array([0.0, 0.0, z]) + a)
            d = np.linalg.norm(delta)
            tension, _ = sagging_tension(d, L, compliance, sag_of(rope_weight, delta[2] / d, d))
            lift += tension * delta[2] / d - 0.5 * rope_weight * L
        return lift - weight
    lo, hi = min(t[2] for t in tops) - 2 * L, min(t[2] for t in tops) - 1e-3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if net_lift(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def initial_positions(transport) -> tuple[list[np.ndarray], np.ndarray]:
    """UAVs at p_i^d(0) = p_mission(0) + r_i; the payload at rest on the ground below, or
    hanging at rest under them."""
    start = mission_path(transport).position(0.0)
    uavs = [start + np.asarray(r, dtype=float) for r in transport.formation]
    if transport.payload.start == "hanging":
        return uavs, np.array([start[0], start[1], hanging_height(transport, uavs)])
    return uavs, np.array([start[0], start[1], resting_height(transport)])


@dataclasses.dataclass
class TransportPlant:
    plant: MultibodyPlant
    scene_graph: object
    model: QuadrotorModel
    uavs: list[RigidBody]
    payload: RigidBody
    uav_index: list[FloatingBodyIndex]
    payload_index: FloatingBodyIndex
    cables: list[Cable]

    def rotors(self, i: int) -> list[PropellerInfo]:
        """The four Propeller rotors of UAV i (0-based), thrust along body +z."""
        m = self.model
        return [PropellerInfo(self.uavs[i].index(), RigidTransform(p), 1.0,
                              s * m.yaw_moment_ratio)
                for p, s in zip(m.rotor_positions, m.spin)]


def _add_quadrotor_visuals(plant, body, model: QuadrotorModel, color):
    """An M210-class look: a body with its battery on top, a thin round arm to each motor,
    rotor discs that leave a gap between neighbours (17-inch propellers, or smaller on a
    short wheelbase) and two landing skids."""
    dark, grey = [0.15, 0.15, 0.15, 1.0], [0.75, 0.75, 0.78, 0.45]
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(0.32, 0.20, 0.12), "core", color)
    plant.RegisterVisualGeometry(body, RigidTransform([0.0, 0.0, 0.09]),
                                 Box(0.14, 0.17, 0.06), "battery", dark)
    neighbours = model.wheelbase / math.sqrt(2.0)     # adjacent rotors in X
    radius = min(0.216, 0.45 * neighbours)
    for k, p in enumerate(model.rotor_positions):
        along = RotationMatrix.MakeFromOneVector(p, 2)
        plant.RegisterVisualGeometry(body, RigidTransform(along, p / 2.0),
                                     Cylinder(0.016, np.linalg.norm(p)), f"arm{k}", dark)
        plant.RegisterVisualGeometry(body, RigidTransform(p + [0.0, 0.0, 0.02]),
                                     Cylinder(0.03, 0.05), f"motor{k}", dark)
        plant.RegisterVisualGeometry(body, RigidTransform(p + [0.0, 0.0, 0.06]),
                                     Cylinder(radius, 0.004), f"rotor{k}", grey)
    for side in (-1.0, 1.0):
        y = 0.13 * side
        plant.RegisterVisualGeometry(
            body, RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0.0, y, -0.22]),
            Cylinder(0.012, 0.40), f"skid{side:+.0f}", dark)
        for x in (-0.09, 0.09):
            plant.RegisterVisualGeometry(body, RigidTransform([x, y, -0.14]),
                                         Cylinder(0.01, 0.16), f"leg{x:+.2f}{side:+.0f}", dark)


def _contact(hydroelastic: bool, compliant: bool = False) -> ProximityProperties:
    """The ground's friction and, under hydroelastic contact, the representation SceneGraph
    needs of a geometry that touches: a rigid one (the ground), or a compliant one of the
    payload's PAYLOAD_MODULUS (a pair of rigid geometries has no contact surface)."""
    props = ProximityProperties()
    AddContactMaterial(friction=GROUND_FRICTION, properties=props)
    if hydroelastic and compliant:
        AddCompliantHydroelasticProperties(PAYLOAD_RESOLUTION, PAYLOAD_MODULUS, props)
    elif hydroelastic:
        AddRigidHydroelasticProperties(props)
    return props


def uses_hydroelastic(transport) -> bool:
    """Whether transport.plant.contact_model asks for hydroelastic contact (with or without
    its fallback to point contact)."""
    return transport.plant.contact_model != "point"


def add_payload(plant, p, hydroelastic: bool = False) -> RigidBody:
    """The payload: a uniform solid box of p.mass and p.size, in a model instance of its own.

    Point contact gives a pair of geometries one contact point, the deepest: a Box's face on
    the ground rests on one corner, which jumps from step to step (given the Box as its
    collision geometry, the payload sinks into the ground here, 0.6 m in 53 s). A box meets
    a plane first at its corners, so its contact with the ground is that of a small sphere
    in each of its eight corners (inside the box): on a face it stands on four points, on an
    edge on two. Hydroelastic contact gives the box its whole contact patch: its collision
    geometry is then the Box itself, compliant, against the rigid ground."""
    instance = plant.AddModelInstance("payload")
    body = plant.AddRigidBody("payload", instance,
                              SpatialInertia.SolidBoxWithMass(p.mass, *p.size))
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(*p.size), "payload",
                                 [0.8, 0.3, 0.1, 1.0])
    if hydroelastic:
        plant.RegisterCollisionGeometry(body, RigidTransform(), Box(*p.size), "payload",
                                        _contact(True, compliant=True))
        return body
    inset = np.asarray(p.size, dtype=float) / 2.0 - CORNER_RADIUS
    for k, corner in enumerate(itertools.product((-1.0, 1.0), repeat=3)):
        plant.RegisterCollisionGeometry(body, RigidTransform(inset * corner),
                                        Sphere(CORNER_RADIUS), f"corner{k}", _contact(False))
    return body


def scene_graph_config(transport) -> SceneGraphConfig:
    """Drake's defaults, but with no hydroelastic defaults for the geometry: every geometry
    that touches has its own (`add_payload`, the ground), and given those defaults
    SceneGraph also registers the ground's half space for deformable contact, which it does
    not support, and warns of it on every run."""
    return SceneGraphConfig(default_proximity_properties=DefaultProximityProperties(
        hydroelastic_modulus=None, resolution_hint=None))


def add_transport_plant(builder, scenario, config: MultibodyPlantConfig) -> TransportPlant:
    """Adds the MultibodyPlant (and SceneGraph) of scenario.transport to `builder`, as
    `config` has it (`config.plant_config`: at the step its cables need)."""
    transport = scenario.transport
    plant, scene_graph = AddMultibodyPlant(config, scene_graph_config(transport), builder)
    model = QuadrotorModel.from_config(transport.quadrotor)
    uav_start, payload_start = initial_positions(transport)
    uavs = []
    for i, start in enumerate(uav_start, start=1):
        instance = plant.AddModelInstance(f"uav{i}")
        inertia = SpatialInertia(model.mass, np.zeros(3),
                                 UnitInertia(*(np.diag(model.inertia) / model.mass)))
        body = plant.AddRigidBody("body", instance, inertia)
        _add_quadrotor_visuals(plant, body, model, [0.1, 0.3, 0.8, 1.0])
        plant.SetDefaultFloatingBaseBodyPose(body, RigidTransform(start))
        uavs.append(body)
    hydroelastic = uses_hydroelastic(transport)
    payload = add_payload(plant, transport.payload, hydroelastic)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                    "ground", _contact(hydroelastic))
    plant.RegisterVisualGeometry(plant.world_body(), RigidTransform([0, -30, -0.05]),
                                 Box(120, 120, 0.1), "ground", [0.55, 0.6, 0.5, 1.0])
    plant.SetDefaultFloatingBaseBodyPose(payload, RigidTransform(payload_start))
    plant.Finalize()

    def index(body):
        return FloatingBodyIndex(body.floating_positions_start(),
                                 body.floating_velocities_start_in_v())
    attach = (0.0, 0.0, -model.attachment)
    cables = [Cable(index(u), index(payload), attach, tuple(float(v) for v in a))
              for u, a in zip(uavs, payload_attachments(transport))]
    return TransportPlant(plant, scene_graph, model, uavs, payload,
                          [index(u) for u in uavs], index(payload), cables)


def cable_stiffness(cable) -> float:
    """k = E A / L for a rope of the given diameter, at its length at t = 0."""
    return axial_stiffness(cable) / cable.initial_length


def axial_stiffness(cable) -> float:
    """E A of a rope of the given diameter."""
    return cable.youngs_modulus * math.pi * cable.diameter ** 2 / 4.0


def cable_damping(transport) -> float:
    """c = 2 zeta sqrt(k m) at the length at t = 0, m the payload's share per cable."""
    share = transport.payload.mass / len(transport.formation)
    return 2.0 * transport.cable.damping_ratio * math.sqrt(cable_stiffness(transport.cable) * share)


def rope(transport) -> Rope:
    """The rope of every cable: EA, the damping per unit length (c L at t = 0), the
    density its model carries."""
    cable = transport.cable
    return Rope(axial_stiffness(cable), cable_damping(transport) * cable.initial_length,
                cable.density, cable.breaking_strain)
