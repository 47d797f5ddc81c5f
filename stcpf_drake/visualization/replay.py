"""A Meshcat replay of the whole flight, saved as one self-contained HTML file."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, Rgba
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from ..physics.cables import KINEMATICS

TAUT, SLACK = Rgba(0.85, 0.1, 0.1, 1.0), Rgba(0.6, 0.6, 0.6, 0.8)
FPS = 30.0


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only."""
    return Meshcat(MeshcatParams(host="localhost", port=None))


class CableVisuals(LeafSystem):
    """Draws each cable into the Meshcat recording as a segment between its attachment
    points, red while taut and grey while slack. Inputs `kinematics` and `taut` of the
    cables system."""

    def __init__(self, meshcat: Meshcat, n: int, fps: float = FPS):
        super().__init__()
        self._meshcat, self._n = meshcat, n
        self._kinematics = self.DeclareVectorInputPort("kinematics", KINEMATICS * n)
        self._taut = self.DeclareVectorInputPort("taut", n)
        for i in range(n):
            meshcat.SetObject(f"cables/cable{i + 1}/taut", Cylinder(0.025, 1.0), TAUT)
            meshcat.SetObject(f"cables/cable{i + 1}/slack", Cylinder(0.02, 1.0), SLACK)
        self.DeclarePeriodicPublishEvent(1.0 / fps, 0.0, self._draw)

    def _draw(self, context):
        t = context.get_time()
        k = self._kinematics.Eval(context)
        taut = self._taut.Eval(context)
        for i in range(self._n):
            row = k[KINEMATICS * i:KINEMATICS * (i + 1)]
            d, u, start = row[0], row[2:5], row[11:14]
            X = RigidTransform(RotationMatrix.MakeFromOneVector(u, 2), start + 0.5 * d * u)
            path = f"cables/cable{i + 1}"
            self._meshcat.SetTransform(path, X, t)
            self._meshcat.SetProperty(path, "scale", [1.0, 1.0, float(d)], t)
            self._meshcat.SetProperty(f"{path}/taut", "visible", bool(taut[i] > 0.5), t)
            self._meshcat.SetProperty(f"{path}/slack", "visible", bool(taut[i] < 0.5), t)


def add_replay(builder, scene_graph, cables, meshcat: Meshcat, n: int):
    """Adds the MeshcatVisualizer of the scene and the cable segments."""
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1.0 / FPS))
    visualizer.set_name("meshcat_visualizer")
    lines = builder.AddNamedSystem("cable_visuals", CableVisuals(meshcat, n))
    builder.Connect(cables.GetOutputPort("kinematics"), lines.GetInputPort("kinematics"))
    builder.Connect(cables.GetOutputPort("taut"), lines.GetInputPort("taut"))
    meshcat.SetCameraPose(np.array([45.0, 35.0, 45.0]), np.array([0.0, -25.0, 15.0]))
    return visualizer
