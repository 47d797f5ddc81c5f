"""The mission of Section V: the path p_mission(gamma) and the formation offsets r_i."""
from .path import RAMPS, MissionPath, SpeedProfile
from .reference import desired_path

__all__ = ["RAMPS", "desired_path", "MissionPath", "SpeedProfile"]
