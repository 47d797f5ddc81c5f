"""The error of a scenario that cannot run, and the checks each config applies to itself.

Every message names the key, the value and what is allowed, so that a user knows what
to write instead.
"""
import math


class ScenarioError(ValueError):
    """A scenario that cannot run; the message names the key and what is allowed."""


def check(condition: bool, key: str, value, allowed: str):
    if not condition:
        raise ScenarioError(f"{key} = {value!r}: {allowed}")


def positive(key: str, value):
    check(isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
          key, value, "must be a finite number > 0")


def non_negative(key: str, value):
    check(isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
          key, value, "must be a finite number >= 0")


def probability(key: str, value, *, below_one: bool = False):
    inside = 0.0 <= value < 1.0 if below_one else 0.0 <= value <= 1.0
    check(isinstance(value, (int, float)) and inside, key, value,
          f"a probability in [0, 1{')' if below_one else ']'}")


def one_of(key: str, value, allowed):
    check(value in allowed, key, value, f"allowed: {', '.join(allowed)}")


# Drake runs these at a fixed step (max_step_size) whatever use_error_control says.
FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")


def at_fixed_step(sim) -> bool:
    """Whether Drake's Simulator runs the SimulatorConfig `sim`'s integrator at a fixed
    step (max_step_size): a fixed-step scheme, or error control off."""
    return not sim.use_error_control or sim.integration_scheme in FIXED_STEP_SCHEMES
