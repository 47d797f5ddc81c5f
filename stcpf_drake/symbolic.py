"""Stateless functions of an input as Drake's C++ SymbolicVectorSystem."""
from __future__ import annotations

from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.primitives import SymbolicVectorSystem


def symbolic_function(inputs, outputs) -> SymbolicVectorSystem:
    """y = f(u) for the Expressions `outputs` of the Variables `inputs`: no Python runs when
    it is evaluated. It carries one constant continuous state (dx/dt = 0): Drake 1.51's
    SymbolicVectorSystem without state fails when the Simulator asks every system for its
    time derivatives."""
    constant = MakeVectorVariable(1, "constant")
    return SymbolicVectorSystem(state=constant, dynamics=[Expression(0.0)], input=inputs,
                                output=outputs)
