"""Meshcat replay of a transport run."""
from .replay import CableVisuals, add_replay, make_meshcat

__all__ = ["CableVisuals", "add_replay", "make_meshcat"]
