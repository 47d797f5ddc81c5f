"""The desired path of one UAV, eq. (1), as a Drake system."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .path import MissionPath


class DesiredPath(LeafSystem):
    """p_i^d(gamma_i) = p_mission(gamma_i) + r_i, eq. (1), and its derivative with respect
    to gamma. Input `gamma`; outputs `position` and `tangent` (d p_i^d / d gamma)."""

    def __init__(self, path: MissionPath, offset):
        super().__init__()
        self._path, self._offset = path, np.asarray(offset, dtype=float)
        self._gamma = self.DeclareVectorInputPort("gamma", 1)
        self.DeclareVectorOutputPort("position", 3, self._calc_position,
                                     prerequisites_of_calc={self._gamma.ticket()})
        self.DeclareVectorOutputPort("tangent", 3, self._calc_tangent,
                                     prerequisites_of_calc={self._gamma.ticket()})

    def _calc_position(self, context, output):
        gamma = float(self._gamma.Eval(context)[0])
        output.SetFromVector(self._path.position(gamma) + self._offset)

    def _calc_tangent(self, context, output):
        output.SetFromVector(self._path.derivative(float(self._gamma.Eval(context)[0])))
