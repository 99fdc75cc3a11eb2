"""``summary.json`` and the per-segment figures of a run (:class:`~fetrack.run.result.Result`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from fetrack import __version__
from fetrack.post.limits import check_limits
from fetrack.post.transition import SegmentStatistics, result_segments, transition_summary
from fetrack.post.wheel_points import wheel_load_points
from fetrack.run.result import Result


def summary(result: Result) -> dict[str, Any]:
    """The content of ``summary.json``: the peaks of every probe, the run information, the
    probes and envelopes checked against their limits (``limits``: ``checked``, every check,
    and ``exceeded``, the names beyond a limit; :mod:`fetrack.post.limits`) and, with a
    ``rail.uz`` envelope, the per-segment statistics (:func:`metrics`)."""
    peaks: dict[str, dict[str, Any]] = {}
    for j, (name, unit) in enumerate(zip(result.probe_names, result.probe_units, strict=True)):
        col = result.probes[:, j]
        finite = col[np.isfinite(col)]
        if finite.size == 0:
            continue
        i_min, i_max = int(np.argmin(col)), int(np.argmax(col))
        peaks[name] = {
            "unit": unit,
            "min": float(col[i_min]),
            "max": float(col[i_max]),
            "time_of_min": float(result.time[i_min]),
            "time_of_max": float(result.time[i_max]),
            "max_abs": float(np.max(np.abs(finite))),
        }
    out: dict[str, Any] = {
        "case": result.case.name,
        "fetrack_version": __version__,
        "analysis": result.analysis,
        "status": result.status.value,
        "message": result.message,
        "n_dofs": result.n_dofs,
        "wall_time_s": round(result.wall_time, 4),
        "n_time_points": int(result.time.size),
        "peaks": peaks,
    }
    if result.frequencies is not None:
        out["frequencies_hz"] = [float(f) for f in result.frequencies]
    out.update(result.info)
    checks = check_limits(result)
    if checks:
        out["limits"] = {
            "checked": [c.as_dict() for c in checks],
            "exceeded": sorted({c.what for c in checks if c.exceeded}),
        }
    if result.stress_lines:
        lines = [env.check() for env in result.stress_lines]
        out["stress_lines"] = {
            "checked": lines,
            "failed": [c["name"] for c in lines if c["passed"] is False],
            "zero": "self-weight state (the stresses the loads add)",
        }
    wheel_points = wheel_load_points(result)
    if wheel_points:
        out["wheel_loads"] = wheel_points
    extra = transition_summary(result)  # per-segment rail displacement (rail.uz envelope)
    if extra:
        out["metrics"] = {**out.get("metrics", {}), **extra.pop("metrics")}
        out.update(extra)
    return out


def metrics(result: Result) -> dict[str, float | None]:
    """The ``metrics`` of ``summary.json``: per segment ``S``, ``mean_down_uz_mm.S``,
    ``max_down_uz_mm.S`` (mm, down positive), ``increase_pct.S`` (% over the reference
    segment) and, with such envelopes, ``max_pad_force_kN.S`` and ``max_wheel_force_kN.S``
    (:func:`fetrack.post.transition.transition_summary`); empty without a ``rail.uz``
    envelope. ``None`` where a segment has no counted node."""
    return dict(summary(result).get("metrics", {}))


def segments(result: Result) -> tuple[SegmentStatistics, ...]:
    """The per-segment statistics of the ``rail.uz`` envelope (displacements in m, down
    positive): ``[s.as_dict() for s in segments(result)]`` is ``summary.json``'s
    ``segments``; empty without such an envelope."""
    return result_segments(result)
