"""A Meshcat replay of the whole flight, saved as one self-contained HTML file.

The camera frames the team at its start, looking from outside the mission path's circle
towards its centre on the ground, through the point between the team's centroid and the
payload; `transport.replay_camera: follow` (the default) keeps it so through the flight, at
the same distance, by animating the camera's position in the recording (Meshcat's camera
looks at a fixed target: on the line from the target through the followed point, the camera
keeps that point in the centre of the view); `fixed` leaves it where it started."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, Rgba
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from ..physics.plant import initial_positions, mission_path

TAUT, SLACK = Rgba(0.85, 0.1, 0.1, 1.0), Rgba(0.6, 0.6, 0.6, 0.8)
FPS = 30.0
CAMERA = "/Cameras/default/rotated/<object>"


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only."""
    return Meshcat(MeshcatParams(host="localhost", port=None))


class CableVisuals(LeafSystem):
    """Draws each cable into the Meshcat recording as its pieces between consecutive nodes
    (one piece for a massless cable, segments + 1 for a chain of beads), each red while
    taut and grey while slack. Inputs `chain` and `taut` of the cables system."""

    def __init__(self, meshcat: Meshcat, n: int, pieces: int = 1, fps: float = FPS):
        super().__init__()
        self._meshcat, self._n, self._pieces = meshcat, n, pieces
        self._chain = self.DeclareVectorInputPort("chain", 3 * (pieces + 1) * n)
        self._taut = self.DeclareVectorInputPort("taut", pieces * n)
        for i in range(n):
            for k in range(pieces):
                path = self._path(i, k)
                meshcat.SetObject(f"{path}/taut", Cylinder(0.025, 1.0), TAUT)
                meshcat.SetObject(f"{path}/slack", Cylinder(0.02, 1.0), SLACK)
        self.DeclarePeriodicPublishEvent(1.0 / fps, 0.0, self._draw)

    def _path(self, i: int, k: int) -> str:
        return f"cables/cable{i + 1}" if self._pieces == 1 else f"cables/cable{i + 1}/piece{k + 1}"

    def _draw(self, context):
        t = context.get_time()
        nodes = self._chain.Eval(context).reshape(self._n, self._pieces + 1, 3)
        taut = self._taut.Eval(context).reshape(self._n, self._pieces)
        for i in range(self._n):
            for k in range(self._pieces):
                start, delta = nodes[i, k], nodes[i, k + 1] - nodes[i, k]
                d = float(np.linalg.norm(delta))
                if d == 0.0:
                    continue
                X = RigidTransform(RotationMatrix.MakeFromOneVector(delta / d, 2),
                                   start + 0.5 * delta)
                path = self._path(i, k)
                self._meshcat.SetTransform(path, X, t)
                self._meshcat.SetProperty(path, "scale", [1.0, 1.0, d], t)
                self._meshcat.SetProperty(f"{path}/taut", "visible", bool(taut[i, k] > 0.5), t)
                self._meshcat.SetProperty(f"{path}/slack", "visible", bool(taut[i, k] < 0.5), t)


class CameraFollower(LeafSystem):
    """Records the Meshcat camera's position at every frame: `distance` from the followed
    point f (the midpoint of the UAVs' centroid and the payload), on the ray from the fixed
    target through f. Input `state` of the plant."""

    def __init__(self, meshcat: Meshcat, uavs: list, payload, target: np.ndarray,
                 distance: float, size: int, fps: float = FPS):
        super().__init__()
        self._meshcat, self._target, self._distance = meshcat, target, distance
        self._uavs = [u.q + 4 for u in uavs]
        self._payload = payload.q + 4
        self._state = self.DeclareVectorInputPort("state", size)
        self.DeclarePeriodicPublishEvent(1.0 / fps, 0.0, self._record)

    def _record(self, context):
        x = self._state.Eval(context)
        team = np.mean([x[q:q + 3] for q in self._uavs], axis=0)
        followed = 0.5 * (team + x[self._payload:self._payload + 3])
        eye = camera_position(followed, self._target, self._distance)
        self._meshcat.SetProperty(CAMERA, "position", y_up(eye), context.get_time())


def y_up(p: np.ndarray) -> list[float]:
    """A world (z-up) position in the y-up frame of Meshcat's camera."""
    return [float(p[0]), float(p[2]), float(-p[1])]


def camera_position(followed: np.ndarray, target: np.ndarray, distance: float) -> np.ndarray:
    """The camera `distance` beyond `followed` on the ray from `target` through it."""
    ray = followed - target
    return followed + distance * ray / np.linalg.norm(ray)


def camera_geometry(transport) -> tuple[np.ndarray, np.ndarray, float]:
    """The followed point at the start, the target (the mission path's centre on the
    ground: the circle's, or the waypoints' mean) and the distance that frames the
    formation and the cables."""
    uavs, payload = initial_positions(transport)
    followed = 0.5 * (np.mean(uavs, axis=0) + payload)
    target = mission_path(transport).centre()
    span = max(np.ptp(np.asarray(uavs)[:, :2], axis=0).max(), transport.cable.initial_length)
    return followed, target, 1.25 * span


def add_replay(builder, physics, cables, meshcat: Meshcat, transport):
    """Adds the MeshcatVisualizer of the scene, the cable segments and the camera (see the
    module's docstring)."""
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, physics.scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1.0 / FPS))
    visualizer.set_name("meshcat_visualizer")
    n = len(physics.uavs)
    pieces = cables.GetOutputPort("taut").size() // n
    lines = builder.AddNamedSystem("cable_visuals", CableVisuals(meshcat, n, pieces))
    builder.Connect(cables.GetOutputPort("chain"), lines.GetInputPort("chain"))
    builder.Connect(cables.GetOutputPort("taut"), lines.GetInputPort("taut"))
    followed, target, distance = camera_geometry(transport)
    eye = camera_position(followed, target, distance)
    if transport.replay_camera == "follow":
        meshcat.SetCameraPose(eye, target)
        plant = physics.plant
        camera = builder.AddNamedSystem("replay_camera", CameraFollower(
            meshcat, physics.uav_index, physics.payload_index, target, distance,
            plant.num_positions() + plant.num_velocities()))
        builder.Connect(plant.get_state_output_port(), camera.GetInputPort("state"))
    else:
        meshcat.SetCameraPose(eye, followed)
    return visualizer
