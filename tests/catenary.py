"""Irvine's elastic catenary, the exact statics of a rope with weight between two points,
which the cable models are held to."""
import math

import numpy as np
from scipy.optimize import fsolve


def elastic_catenary(span, rise, length, w, ea):
    """Irvine's elastic catenary from A = (0, 0) to B = (span, rise), unstretched `length`,
    weight w per unstretched metre: the horizontal tension H, the vertical tension V_A at A
    (V(s) = V_A + w s along the rope), the tensions at both ends and the lowest height."""
    def ends(unknowns):                              # H = e^u > 0: the sagging branch
        H, V = math.exp(unknowns[0]), unknowns[1]
        s, top = length, V + w * length
        x = H * s / ea + H / w * (math.asinh(top / H) - math.asinh(V / H))
        z = (V * s + w * s * s / 2) / ea + H / w * (math.hypot(1, top / H) - math.hypot(1, V / H))
        return [x - span, z - rise]
    chord = math.hypot(span, rise)                   # first guess: a straight rope's pull
    pull = max(ea * (chord - length) / length, w * length)
    guess = [math.log(pull * span / chord), pull * rise / chord - w * length / 2]
    (u, V), info, found, message = fsolve(ends, guess, xtol=1e-13, full_output=True)
    if found != 1 or np.max(np.abs(info["fvec"])) > 1e-9 * max(chord, 1.0):
        raise RuntimeError(f"the elastic catenary was not found: {message}")
    H = math.exp(u)
    s = min(max(-V / w, 0.0), length)                # where V(s) = 0
    lowest = (V * s + w * s * s / 2) / ea + H / w * (1.0 - math.hypot(1, V / H))
    return H, V, math.hypot(H, V), math.hypot(H, V + w * length), lowest


def catenary_pulls(top, bottom, length, w, ea):
    """The elastic catenary's pull on the body at each end of a rope hanging from `top` to
    `bottom` (world points, 3-vectors): (on the top body, on the bottom body)."""
    top, bottom = np.asarray(top, dtype=float), np.asarray(bottom, dtype=float)
    across = (top - bottom)[:2]
    span = float(np.linalg.norm(across))
    H, V, _, _, _ = elastic_catenary(span, top[2] - bottom[2], length, w, ea)
    e = np.append(across / span, 0.0)
    return -H * e - (V + w * length) * np.array([0, 0, 1.0]), H * e + V * np.array([0, 0, 1.0])
