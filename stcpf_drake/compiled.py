"""Plain functions compiled by Numba together, where a per-step loop costs more in Python
than the work it does."""
from __future__ import annotations

import types


def compile_together(namespace: dict, names: list[str]) -> types.SimpleNamespace:
    """The functions `names` of a module (`namespace`: its globals()) compiled by Numba,
    callees first, each in a namespace where the others are compiled: the module's own stay
    plain. Cached on disk beside the module, so a process after the first loads them."""
    import numba
    own = dict(namespace)
    for name in names:
        plain = namespace[name]
        own[name] = numba.njit(cache=True)(types.FunctionType(
            plain.__code__, own, name, plain.__defaults__))
    return types.SimpleNamespace(**{name: own[name] for name in names})
