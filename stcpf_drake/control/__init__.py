"""Path following (Problem 1): outer velocity-command loop and inner attitude loop."""
from .follower import PathFollower, VelocityTracker

__all__ = ["PathFollower", "VelocityTracker"]
