"""Coordination layer (Sections II-III): mission clocks, broadcasters, consensus, network,
each a Drake system over a group of UAVs (one UAV, or the whole team), and the team's
coordination on the ideal network as one system (`TeamCoordination`)."""
from .broadcaster import (ContinuousBroadcaster, ControlTickBroadcaster, SampleAndHold,
                          TriggeredBroadcaster)
from .dynamic import DynamicTrigger
from .record import BroadcastRecord, MissedBroadcast
from .witnesses import PeriodicTrigger, ThresholdTrigger, Trigger
from .clock import ContinuousMissionClocks, MissionClocks
from .consensus import ConsensusLaw
from .flows import mu_at, mu_integral
from .group import Group, TeamLinks, make_groups
from .network import IdealNetwork, LossyNetwork
from .packet import estimate
from .schedule import TriggerSchedule
from .team import TeamCoordination
from .triggers import (AsPrinted, ExponentialThreshold, GroupThreshold, LawError,
                       RestartingClock, RowView, Seyboth, SeybothThreshold, ThresholdLaw,
                       zeno_bound)

__all__ = [
    "AsPrinted", "GroupThreshold", "LawError", "RestartingClock", "RowView", "Seyboth",
    "ThresholdLaw",
    "BroadcastRecord", "ConsensusLaw", "ContinuousBroadcaster", "ContinuousMissionClocks",
    "ControlTickBroadcaster",
    "DynamicTrigger", "ExponentialThreshold", "Group", "IdealNetwork",
    "LossyNetwork", "MissedBroadcast", "MissionClocks", "PeriodicTrigger", "SampleAndHold",
    "SeybothThreshold", "TeamCoordination", "TeamLinks", "ThresholdTrigger", "TriggerSchedule",
    "Trigger", "TriggeredBroadcaster", "estimate", "make_groups", "mu_at", "mu_integral",
    "zeno_bound",
]
