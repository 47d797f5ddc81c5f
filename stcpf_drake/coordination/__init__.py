"""Coordination layer (Sections II-III): mission clocks, broadcasters, consensus, network."""
from .broadcaster import (ContinuousBroadcaster, PeriodicBroadcaster, SampleAndHold,
                          SelfTriggeredBroadcaster)
from .clock import MissionClock
from .consensus import ConsensusLaw, mu_at, mu_integral
from .packet import estimate
from .network import IdealNetwork
from .triggers import (AbsoluteTimeThreshold, RestartingClockThreshold, SeybothThreshold,
                       zeno_bound)

__all__ = [
    "AbsoluteTimeThreshold", "ConsensusLaw", "ContinuousBroadcaster", "MissionClock",
    "PeriodicBroadcaster", "RestartingClockThreshold", "SampleAndHold",
    "SelfTriggeredBroadcaster", "SeybothThreshold", "estimate", "IdealNetwork",
    "mu_at", "mu_integral",
    "zeno_bound",
]
