"""A Meshcat replay of the whole flight, saved as one self-contained HTML file."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, Rgba
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem


TAUT, SLACK = Rgba(0.85, 0.1, 0.1, 1.0), Rgba(0.6, 0.6, 0.6, 0.8)
FPS = 30.0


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


def add_replay(builder, scene_graph, cables, meshcat: Meshcat, n: int):
    """Adds the MeshcatVisualizer of the scene and the cables' pieces."""
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1.0 / FPS))
    visualizer.set_name("meshcat_visualizer")
    pieces = cables.GetOutputPort("taut").size() // n
    lines = builder.AddNamedSystem("cable_visuals", CableVisuals(meshcat, n, pieces))
    builder.Connect(cables.GetOutputPort("chain"), lines.GetInputPort("chain"))
    builder.Connect(cables.GetOutputPort("taut"), lines.GetInputPort("taut"))
    meshcat.SetCameraPose(np.array([45.0, 35.0, 45.0]), np.array([0.0, -25.0, 15.0]))
    return visualizer
