"""Stateless functions of an input as Drake's C++ SymbolicVectorSystem."""
from __future__ import annotations

from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.primitives import SymbolicVectorSystem


def symbolic_function(inputs, outputs, *, continuous_diagram: bool = False
                      ) -> SymbolicVectorSystem:
    """y = f(u) for the Expressions `outputs` of the Variables `inputs`: no Python runs when
    it is evaluated. Stateless, unless it goes into a Diagram with continuous state
    (`continuous_diagram`): then it carries one constant continuous state (dx/dt = 0), as
    Drake 1.51's stateless SymbolicVectorSystem aborts when a Diagram asks its subsystems
    for their time derivatives."""
    if not continuous_diagram:
        return SymbolicVectorSystem(input=inputs, output=outputs)
    constant = MakeVectorVariable(1, "constant")
    return SymbolicVectorSystem(state=constant, dynamics=[Expression(0.0)], input=inputs,
                                output=outputs)
