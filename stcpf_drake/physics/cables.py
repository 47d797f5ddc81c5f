"""Tension-only cables between the quadrotors and the payload."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import (EventStatus, LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)


def cross(a, b) -> np.ndarray:
    """a x b for 3-vectors (numpy's cross is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def quaternion_to_rotation(q) -> np.ndarray:
    """R from a unit quaternion [w, x, y, z] (Drake's floating-joint order)."""
    w, x, y, z = q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@dataclasses.dataclass(frozen=True)
class FloatingBodyIndex:
    """Where a floating body's [qw qx qy qz x y z] and [wx wy wz vx vy vz] (world) sit in
    the plant's state [q; v]."""

    q: int
    v: int          # into v, i.e. the state index is nq + v

    def point(self, state: np.ndarray, nq: int, p_B: np.ndarray):
        """World position and velocity of the body-fixed point p_B, and R p_B."""
        r = quaternion_to_rotation(state[self.q:self.q + 4]) @ p_B
        w, v = state[nq + self.v:nq + self.v + 3], state[nq + self.v + 3:nq + self.v + 6]
        return state[self.q + 4:self.q + 7] + r, v + cross(w, r), r


@dataclasses.dataclass(frozen=True)
class Cable:
    uav: FloatingBodyIndex
    payload: FloatingBodyIndex
    p_uav: np.ndarray        # attachment in the UAV's frame
    p_payload: np.ndarray    # attachment in the payload's frame


# Per cable in the `kinematics` output: d, d', unit vector UAV->payload, both lever arms,
# and the UAV's attachment point (world).
KINEMATICS = 14


class TensionOnlyCables(LeafSystem):
    """One rope per UAV: tension T = max(0, k (d - L) + c d') while taut (d > L), 0 while
    slack; it pulls the two attachment points together and never pushes.

    Input `state` (the plant's [q; v]); outputs `generalized_forces` (for the plant's
    applied generalized force input), `tensions` (N), `stretch` (d - L, N), `taut` (the
    mode of each cable) and `transitions` ([taut->slack count, slack->taut count, time
    of the last switch]).

    The taut/slack mode is discrete state. With a continuous plant (`period` 0) a witness
    on d - L switches it, so the integrator never steps across the kink; with a discrete
    plant the mode is updated every plant step (`period`), the resolution the plant has.
    """

    def __init__(self, cables: list[Cable], *, nq: int, nv: int, length: float,
                 stiffness: float, damping: float, period: float = 0.0,
                 breaks: dict[int, float] | None = None, stop_on_break: bool = False):
        super().__init__()
        self._cables, self._nq, self._nv = cables, nq, nv
        self._L, self._k, self._c = length, stiffness, damping
        n = len(cables)
        self._state = self.DeclareVectorInputPort("state", nq + nv)
        self._taut = self.DeclareDiscreteState(n)
        # Injected faults: broken[i] = the time cable i broke (NaN while whole).
        self._broken = self.DeclareDiscreteState(np.full(n, np.nan))
        self.DeclareStateOutputPort("broken", self._broken)
        for i, at in (breaks or {}).items():
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                math.inf, at, lambda context, state, i=i: self._break(context, state, i,
                                                                        stop_on_break))
        self._transitions = self.DeclareDiscreteState(np.array([0.0, 0.0, np.nan]))
        self.DeclareStateOutputPort("taut", self._taut)
        self.DeclareStateOutputPort("transitions", self._transitions)
        self._kinematics = self.DeclareVectorOutputPort(
            "kinematics", KINEMATICS * n, self._calc_kinematics,
            prerequisites_of_calc={self._state.ticket()})
        self.DeclareVectorOutputPort("generalized_forces", nv, self._calc_forces)
        self.DeclareVectorOutputPort("tensions", n, self._calc_tensions)
        self.DeclareVectorOutputPort(
            "stretch", n, lambda context, output: output.SetFromVector(
                self._kinematics.Eval(context)[0::KINEMATICS] - self._L))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update_modes)
        self._witnesses = []
        if period > 0.0:
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update_modes)
        else:
            self._witnesses = [
                self.MakeWitnessFunction(
                    f"cable {i + 1} taut/slack", WitnessFunctionDirection.kCrossesZero,
                    lambda context, i=i: self._kinematics.Eval(context)[KINEMATICS * i]
                    - self._L,
                    UnrestrictedUpdateEvent(lambda context, event, state:
                                            self._update_modes(context, state)))
                for i in range(n)]

    def _calc_kinematics(self, context, output):
        x = self._state.Eval(context)
        out = np.empty(KINEMATICS * len(self._cables))
        for i, cable in enumerate(self._cables):
            p_a, v_a, r_a = cable.uav.point(x, self._nq, cable.p_uav)
            p_b, v_b, r_b = cable.payload.point(x, self._nq, cable.p_payload)
            delta = p_b - p_a
            d = math.sqrt(delta @ delta)
            row = out[KINEMATICS * i:KINEMATICS * (i + 1)]
            row[2:5] = delta / d
            row[0], row[1] = d, row[2:5] @ (v_b - v_a)
            row[5:8], row[8:11], row[11:14] = r_a, r_b, p_a
        output.SetFromVector(out)

    def _break(self, context, state, i, stop):
        state.get_mutable_discrete_state(self._broken).SetAtIndex(i, context.get_time())
        if stop:
            return EventStatus.ReachedTermination(
                self, f"cable {i + 1} broke at t = {context.get_time():.3f} s "
                "(faults.on_cable_break: stop)")
        return EventStatus.Succeeded()

    def _tensions(self, context) -> np.ndarray:
        k = self._kinematics.Eval(context)
        d, d_dot = k[0::KINEMATICS], k[1::KINEMATICS]
        taut = context.get_discrete_state(self._taut).value() > 0.5
        taut &= np.isnan(context.get_discrete_state(self._broken).value())
        return np.where(taut & (d > self._L),
                        np.maximum(0.0, self._k * (d - self._L) + self._c * d_dot), 0.0)

    def _update_modes(self, context, state):
        d = self._kinematics.Eval(context)[0::KINEMATICS]
        taut = (d > self._L).astype(float)
        before = context.get_discrete_state(self._taut).value()
        changed = taut != before
        if not changed.any():
            return
        state.get_mutable_discrete_state(self._taut).SetFromVector(taut)
        if context.get_time() > 0.0:
            counts = state.get_mutable_discrete_state(self._transitions)
            counts.SetAtIndex(0, counts.GetAtIndex(0) + np.sum(changed & (taut == 0)))
            counts.SetAtIndex(1, counts.GetAtIndex(1) + np.sum(changed & (taut == 1)))
            counts.SetAtIndex(2, context.get_time())

    def DoGetWitnessFunctions(self, context):
        return self._witnesses

    def _calc_forces(self, context, output):
        tau = np.zeros(self._nv)
        k = self._kinematics.Eval(context)
        for i, (cable, t) in enumerate(zip(self._cables, self._tensions(context))):
            if t == 0.0:
                continue
            row = k[KINEMATICS * i:KINEMATICS * (i + 1)]
            f = t * row[2:5]                            # on the UAV, toward the payload
            for body, r, force in ((cable.uav, row[5:8], f), (cable.payload, row[8:11], -f)):
                tau[body.v:body.v + 3] += cross(r, force)
                tau[body.v + 3:body.v + 6] += force
        output.SetFromVector(tau)

    def _calc_tensions(self, context, output):
        output.SetFromVector(self._tensions(context))
