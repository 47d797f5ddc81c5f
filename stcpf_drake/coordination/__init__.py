"""Coordination layer (Sections II-III): mission clocks, broadcasters, consensus, network."""
from .broadcaster import (ContinuousBroadcaster, ControlTickBroadcaster,
                          DynamicTriggeredBroadcaster, PeriodicBroadcaster, SampleAndHold,
                          SelfTriggeredBroadcaster)
from .clock import mission_clock
from .consensus import ConsensusLaw, mu_at, mu_integral
from .packet import estimate
from .schedule import TriggerSchedule
from .network import IdealNetwork, LossyNetwork
from .triggers import ExponentialThreshold, SeybothThreshold, zeno_bound

__all__ = [
    "ConsensusLaw", "ContinuousBroadcaster", "ControlTickBroadcaster",
    "DynamicTriggeredBroadcaster", "ExponentialThreshold",
    "mission_clock",
    "PeriodicBroadcaster", "SampleAndHold",
    "SelfTriggeredBroadcaster", "SeybothThreshold", "TriggerSchedule", "estimate", "IdealNetwork", "LossyNetwork",
    "mu_at", "mu_integral",
    "zeno_bound",
]
