"""The desired path of one UAV, eq. (1), as a Drake system."""
from __future__ import annotations

from pydrake.symbolic import MakeVectorVariable

from ..symbolic import symbolic_function
from .path import MissionPath


def desired_path(path: MissionPath, offset, *, continuous_diagram: bool = False):
    """p_i^d(gamma_i) = p_mission(gamma_i) + r_i, eq. (1), and its derivative with respect to
    gamma, in closed form: input gamma; output [position; tangent (d p_i^d / d gamma)], 6.
    A C++ SymbolicVectorSystem (`continuous_diagram`: see `symbolic_function`)."""
    gamma = MakeVectorVariable(1, "gamma")
    position = path.position(gamma[0])
    tangent = path.derivative(gamma[0])
    return symbolic_function(gamma, [position[k] + float(offset[k]) for k in range(3)]
                             + [tangent[k] for k in range(3)],
                             continuous_diagram=continuous_diagram)
