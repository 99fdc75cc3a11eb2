"""The wheel load at named points (``[[wheel_loads]]``) from the ``wheel.force`` envelopes.

Per point and wheel: the largest and smallest force of the wheel while it passed the rail
node nearest ``x`` (the envelope's binning, :mod:`fetrack.run.envelopes`), its static
reference (the case's ``static`` or the model's static wheel load) and the changes
``100 (F / Q − 1)`` %, as seed 001 reports them (−9.2 % in the settled part, +10.5 % and
+8.0 % where the rail level is restored, of the measured static 85 kN).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fetrack.run.result import Result

__all__ = ["wheel_load_points"]


def wheel_load_points(result: Result) -> list[dict[str, Any]]:
    """The ``wheel_loads`` entries of ``summary.json`` (empty without ``[[wheel_loads]]``)."""
    points = result.case.wheel_loads
    if not points:
        return []
    static = dict(
        zip(
            result.info.get("wheel_names", ()),
            result.info.get("static_wheel_loads_N", ()),
            strict=False,
        )
    )
    out: list[dict[str, Any]] = []
    for point in points:
        wheels: list[dict[str, Any]] = []
        node_x = None
        for env in result.envelopes:
            if env.quantity != "wheel.force" or env.rail != point.rail or env.wheel is None:
                continue
            j = int(np.argmin(np.abs(env.x - point.x)))
            node_x = float(env.x[j])
            q = point.static if point.static is not None else static.get(env.wheel)
            hi, lo = float(env.maximum[j]), float(env.minimum[j])
            passed = bool(np.isfinite(hi))
            wheels.append(
                {
                    "wheel": env.wheel,
                    "max_N": hi if passed else None,
                    "min_N": lo if passed else None,
                    "static_N": q,
                    "max_change_pct": 100.0 * (hi / q - 1.0) if passed and q else None,
                    "min_change_pct": 100.0 * (lo / q - 1.0) if passed and q else None,
                }
            )
        his = [w["max_change_pct"] for w in wheels if w["max_change_pct"] is not None]
        los = [w["min_change_pct"] for w in wheels if w["min_change_pct"] is not None]
        out.append(
            {
                "name": point.name,
                "x_m": point.x,
                "rail": point.rail,
                "node_x_m": node_x,
                "max_change_pct": max(his) if his else None,
                "min_change_pct": min(los) if los else None,
                "wheels": wheels,
            }
        )
    return out
