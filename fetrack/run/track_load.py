"""The external load on the track DOFs, shared by every partition with a track.

``f(t) = loads(t) + s``: the case's point and moving loads on the rails at ``t``
(:class:`~fetrack.model.loads.LoadSet`) plus the *standing load* ``s``
(:func:`standing_load`): with ``analysis.gravity`` the track's self-weight
(:attr:`~fetrack.model.assembly.TrackOperators.gravity`), and a foundation settlement's load
(:attr:`~fetrack.model.assembly.TrackOperators.foundation_load`), all ``(n_t,)`` in N on the
reduced track DOFs; after ``t = 0`` also the load of spring bases that settle in time (a
bridge support's settlement history beyond its ``d(0)``, which the standing load holds:
:class:`~fetrack.model.base_motion.BaseMotionLoad`). The standing load's static state is the
state before the traffic (:mod:`fetrack.run.traffic`). A vehicle's wheel forces are not part
of it (the integrators of :mod:`fetrack.integrators.mixed` and
:mod:`fetrack.integrators.mixed_soil` add them).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from fetrack.model.assembly import TrackOperators
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model

__all__ = ["external_force", "standing_load", "track_force", "track_operators"]

FloatArray = NDArray[np.float64]


def track_operators(model: Model) -> TrackOperators:
    """The model's track operators (a soil-only model has none: a bug of the caller)."""
    ops = model.operators
    if ops is None:
        raise TypeError(f"case '{model.case.name}' has no track (a soil-only model)")
    return ops


def standing_load(model: Model) -> FloatArray | None:
    """``(n_t,)`` the self-weight (with ``analysis.gravity``) plus a settlement's load, N;
    ``None`` when there is neither."""
    ops = track_operators(model)
    parts = [ops.gravity] if model.case.analysis.gravity else []
    if ops.foundation_load is not None:
        parts.append(ops.foundation_load)
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else parts[0] + parts[1]


def external_force(model: Model, loads: LoadSet, t: float) -> FloatArray:
    """``(n_t,)`` the external track load at ``t`` (s), N (see the module docstring)."""
    f = loads.vector(t)
    standing = standing_load(model)
    if standing is not None:
        f = f + standing
    motion = track_operators(model).base_motion
    if motion is not None:
        f = f + motion.force(t)
    return f


def track_force(model: Model, loads: LoadSet) -> Callable[[float], FloatArray]:
    """``t -> (n_t,)``: :func:`external_force` of ``model`` and ``loads``."""

    def force(t: float) -> FloatArray:
        # looked up at each call, so that a test can intercept every step's load
        return external_force(model, loads, t)

    return force
