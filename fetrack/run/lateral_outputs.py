"""Histories and running-safety criteria of the lateral car on the track (seed 002 §2.4).

Per recorded step: each wheel's lateral force ``Q`` and vertical force ``P`` of the rail on
the wheel (N), the derailment quotient ``L/V = |Q|/P``, each wheelset's load reduction
``ΔV/V = |P_L − P_R| / (P_L + P_R)`` (seed 002 eq. 11), the rails' lateral displacement and
twist under the wheels (m, rad) and the carbody's lateral acceleration (m/s²). A lifted
wheel (``P = 0``) has no L/V; the summary counts its records (``lifted_wheel_records``) and
its wheelset's ``ΔV/V = 1`` exceeds the limit.

:func:`criteria_summary` gives the maxima against their limits, a ``summary.json``-ready
dict. The limits are seed 002's (its §3.1, after Zhang (2011), the standard of the Chinese
high-speed railway): ``L/V ≤ 0.8``, ``ΔV/V ≤ 0.8``, wheel–rail lateral force
``≤ 10 + P₀/3`` kN (``P₀``: the static axle load, kN; the Prud'homme limit, also EN 14363's
``ΣY_lim = 10 + 2Q₀/3`` kN with ``Q₀`` the static wheel load) and vertical force ``≤ 170 kN``.
EN 14363:2016 uses ``(Y/Q)_lim = 0.8`` for curves of R ≥ 250 m as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.run.lateral_track import LateralCarTrack, LateralState
from fetrack.vehicle.lateral_dynamics import safety_indices

FloatArray = NDArray[np.float64]

__all__ = ["LateralHistory", "SafetyLimits", "criteria_summary", "simulate_lateral"]


@dataclass(frozen=True)
class SafetyLimits:
    """Limits of the running-safety criteria (module docstring).

    Attributes
    ----------
    derailment
        ``L/V``.
    unloading
        ``ΔV/V``.
    lateral_base
        The constant part of the lateral-force limit ``10 kN + P₀/3``, N.
    vertical
        The wheel–rail vertical force, N.
    source
        Where the numbers come from.
    """

    derailment: float = 0.8
    unloading: float = 0.8
    lateral_base: float = 10e3
    vertical: float = 170e3
    source: str = (
        "seed 002 §3.1 after Zhang (2011), Chinese high-speed railway standard; "
        "EN 14363:2016 (Y/Q)_lim = 0.8, Prud'homme 10 + P0/3 kN"
    )

    def lateral(self, axle_load: float) -> float:
        """``10 kN + P₀/3`` for the static axle load ``P₀`` (N), N."""
        return self.lateral_base + axle_load / 3.0


@dataclass(frozen=True)
class LateralHistory:
    """Recorded histories (``n`` records; wheelsets front to rear, wheels left/right).

    Attributes
    ----------
    time
        ``(n,)`` s.
    lateral, vertical
        ``(n, 4, 2)`` ``Q`` and ``P``, N.
    derailment
        ``(n, 4, 2)`` ``L/V``.
    unloading
        ``(n, 4)`` ``ΔV/V``.
    rail_lateral, rail_twist
        ``(n, 4, 2)`` rail lateral displacement (m) and twist (rad) under the wheels.
    carbody_lateral_acceleration
        ``(n,)`` m/s².
    """

    time: FloatArray
    lateral: FloatArray
    vertical: FloatArray
    derailment: FloatArray
    unloading: FloatArray
    rail_lateral: FloatArray
    rail_twist: FloatArray
    carbody_lateral_acceleration: FloatArray


def simulate_lateral(
    system: LateralCarTrack, state: LateralState, n_steps: int, every: int = 1
) -> tuple[LateralState, LateralHistory]:
    """Step ``system`` ``n_steps`` times from ``state``, recording every ``every`` steps
    (the start included); returns the last state and the history."""
    rows: dict[str, list[Any]] = {k: [] for k in LateralHistory.__dataclass_fields__}

    def record(s: LateralState) -> None:
        idx = safety_indices(s.wheels)
        meas = system.rail_measures(s)
        rows["time"].append(s.time)
        rows["lateral"].append(s.wheels.lateral)
        rows["vertical"].append(s.wheels.vertical)
        rows["derailment"].append(idx.derailment)
        rows["unloading"].append(idx.unloading)
        rows["rail_lateral"].append(meas[..., 0])
        rows["rail_twist"].append(meas[..., 2])
        rows["carbody_lateral_acceleration"].append(float(s.car.a[0]))

    record(state)
    for i in range(1, n_steps + 1):
        state = system.step(state)
        if i % every == 0:
            record(state)
    return state, LateralHistory(**{k: np.asarray(v, dtype=np.float64) for k, v in rows.items()})


def criteria_summary(
    history: LateralHistory, axle_load: float, limits: SafetyLimits | None = None
) -> dict[str, Any]:
    """The maxima of the criteria against their limits (JSON-ready).

    Parameters
    ----------
    history
        The recorded histories.
    axle_load
        ``P₀``, the static axle load, N.
    limits
        Default :class:`SafetyLimits`.
    """
    lim = limits or SafetyLimits()
    # L/V is undefined on a lifted wheel (P = 0): counted apart, and ΔV/V = 1 flags it
    lifted = ~np.isfinite(history.derailment)
    finite_lv = np.where(lifted, 0.0, history.derailment)

    def entry(value: float, limit: float, unit: str) -> dict[str, Any]:
        return {"max": value, "limit": limit, "unit": unit, "ok": bool(value <= limit)}

    return {
        "derailment_quotient_L_over_V": entry(float(np.max(finite_lv)), lim.derailment, ""),
        "wheel_unloading_dV_over_V": entry(float(np.max(history.unloading)), lim.unloading, ""),
        "wheel_rail_lateral_force": entry(
            float(np.max(np.abs(history.lateral))), lim.lateral(axle_load), "N"
        ),
        "wheel_rail_vertical_force": entry(float(np.max(history.vertical)), lim.vertical, "N"),
        "lifted_wheel_records": int(np.count_nonzero(lifted)),
        "rail_lateral_displacement_max": float(np.max(np.abs(history.rail_lateral))),
        "rail_twist_max": float(np.max(np.abs(history.rail_twist))),
        "carbody_lateral_acceleration_max": float(
            np.max(np.abs(history.carbody_lateral_acceleration))
        ),
        "limits_source": lim.source,
    }
