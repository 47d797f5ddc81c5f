"""The desired paths of a group of UAVs, eq. (1), as a Drake system."""
from __future__ import annotations

from pydrake.symbolic import MakeVectorVariable

from ..symbolic import symbolic_function
from .path import MissionPath


def desired_path(path: MissionPath, offsets, *, continuous_diagram: bool = False):
    """p_i^d(gamma_i) = p_mission(gamma_i) + r_i, eq. (1), and its derivative with respect to
    gamma, in closed form, for each UAV of a group (`offsets`: r_i, one row a UAV): input
    gamma (one a UAV); output [positions (3 a UAV); tangents (d p_i^d / d gamma, 3 a
    UAV)]. A C++ SymbolicVectorSystem (`continuous_diagram`: see `symbolic_function`)."""
    gamma = MakeVectorVariable(len(offsets), "gamma")
    positions, tangents = [], []
    for g, offset in zip(gamma, offsets):
        position = path.position(g)
        positions += [position[k] + float(offset[k]) for k in range(3)]
        tangents += list(path.derivative(g))
    return symbolic_function(gamma, positions + tangents, continuous_diagram=continuous_diagram)
