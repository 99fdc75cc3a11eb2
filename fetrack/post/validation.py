"""Validation of a simulated run against measured rail displacements (LVDT records).

The steps, each importable alone:

1. :func:`read_measured` reads a measured record (CSV, units in the header, ``#`` metadata);
   :func:`read_run` reads ``probes.csv`` and ``summary.json`` of a ``fetrack run`` folder.
2. The zero of each history before the load (:mod:`fetrack.post.baseline`): for the simulation its
   state before the loads (``summary.json``'s ``probe_reference``), for the measured record
   the mean of its part before the load arrives at the LVDT (from the run's arrival time and
   the alignment); :func:`remove_baseline` subtracts the mean of a fixed first part instead.
3. :func:`estimate_shift` finds the shift of the measured abscissa (time or position) that
   maximises the cross-correlation with the simulated history, to a fraction of a sample.
4. :func:`compare` evaluates peak, RMS and correlation metrics after alignment.
5. :func:`validate` does 2–4 for every LVDT; :func:`write_validation` writes
   ``validation.json``, ``validation.csv`` and one overlay PNG per LVDT.

Sign convention: fetrack's (displacement positive up). A measured record whose LVDTs read
downward-positive says so (``# positive = down`` or ``positive=PositiveDirection.DOWN``) and is
converted on reading. "Peak" is the maximum *downward* displacement, reported as a positive
number of metres. The CSV layout and the method are documented in ``docs/validation.md``.

The reading lives in :mod:`fetrack.post.records`, the settings, the report and its files in
:mod:`fetrack.post.validation_report`; this module holds the method and every public name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray
from scipy.signal import correlate, correlation_lags

from fetrack.errors import CaseError
from fetrack.post.baseline import Zero, ZeroSource, zero_and_align
from fetrack.post.records import (
    DEFAULT_BASELINE_FRACTION,
    KMH,
    MAX_GRID_POINTS,
    MIN_OVERLAP_SAMPLES,
    Abscissa,
    MeasuredRecord,
    PositiveDirection,
    SimulatedRun,
    read_measured,
    read_run,
)
from fetrack.post.validation_report import (
    Alignment,
    BaselineMode,
    HistoryMetrics,
    LvdtComparison,
    ValidationReport,
    ValidationSettings,
    format_table,
    parse_mapping,
    parse_shift_range,
    plot_overlays,
    write_validation,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "KMH",
    "Abscissa",
    "Alignment",
    "BaselineMode",
    "HistoryMetrics",
    "LvdtComparison",
    "MeasuredRecord",
    "PositiveDirection",
    "SimulatedRun",
    "ValidationReport",
    "ValidationSettings",
    "compare",
    "estimate_shift",
    "format_table",
    "parse_mapping",
    "parse_shift_range",
    "plot_overlays",
    "read_measured",
    "read_run",
    "remove_baseline",
    "validate",
    "write_validation",
]


# --------------------------------------------------------------------------------------------
# Method


def remove_baseline(
    axis: FloatArray, values: FloatArray, fraction: float = 0.1
) -> tuple[FloatArray, float]:
    """Subtract the mean of the first ``fraction`` of the record's span.

    An LVDT is zeroed before the train arrives and a simulation starts from the static
    equilibrium under self-weight, so the pre-passage part is the common zero of both.

    Parameters
    ----------
    axis
        ``(n,)`` increasing abscissa.
    values
        ``(n,)`` history.
    fraction
        Part of the span ``axis[-1] - axis[0]``, from its start, that is averaged.

    Returns
    -------
    (numpy.ndarray, float)
        ``(n,)`` history minus the baseline, and the baseline.
    """
    limit = axis[0] + fraction * (axis[-1] - axis[0])
    head = values[axis <= limit]
    baseline = float(np.mean(head)) if head.size else float(values[0])
    return values - baseline, baseline


def _median_step(axis: FloatArray) -> float:
    return float(np.median(np.diff(axis)))


def estimate_shift(
    measured_axis: FloatArray,
    measured: FloatArray,
    simulated_axis: FloatArray,
    simulated: FloatArray,
    *,
    shift_range: tuple[float, float] | None = None,
    min_overlap_fraction: float = 0.5,
    grid_step: float | None = None,
) -> Alignment:
    """Shift of the measured abscissa that maximises the cross-correlation with the simulation.

    Both histories are resampled (linear interpolation) onto uniform grids of the same step,
    each starting at its own first sample; the full cross-correlation (FFT) is searched for its
    largest value among the lags allowed by ``shift_range`` and ``min_overlap_fraction``, and
    the peak is refined to a fraction of a step by a parabola through it and its neighbours.
    Pass histories with their baselines removed: the plain (not mean-removed) products then
    weigh the passage, not the flat parts.

    Parameters
    ----------
    measured_axis, measured
        ``(n_m,)`` measured abscissa (s or m) and values.
    simulated_axis, simulated
        ``(n_s,)`` simulated abscissa (same unit) and values.
    shift_range
        ``(lo, hi)`` bounds of the shift, or ``None``.
    min_overlap_fraction
        Smallest overlap allowed, as a fraction of the shorter record's span.
    grid_step
        Step of the common grid; default the smaller median spacing of the two records.

    Returns
    -------
    Alignment
        ``measured_axis - shift`` lines up with ``simulated_axis``.

    Raises
    ------
    CaseError
        No shift satisfies the bounds, or a history is zero.
    """
    span_m = float(measured_axis[-1] - measured_axis[0])
    span_s = float(simulated_axis[-1] - simulated_axis[0])
    step = grid_step or min(_median_step(measured_axis), _median_step(simulated_axis))
    step = max(step, max(span_m, span_s) / MAX_GRID_POINTS)
    grid_m = measured_axis[0] + step * np.arange(int(span_m / step) + 1)
    grid_s = simulated_axis[0] + step * np.arange(int(span_s / step) + 1)
    signal_m = np.interp(grid_m, measured_axis, measured)
    signal_s = np.interp(grid_s, simulated_axis, simulated)
    norm = float(np.linalg.norm(signal_m) * np.linalg.norm(signal_s))
    if norm == 0.0:
        raise CaseError("a history is zero after baseline removal: nothing to align")
    corr = correlate(signal_m, signal_s, mode="full", method="auto") / norm
    lags = correlation_lags(signal_m.size, signal_s.size, mode="full")
    # corr[k] pairs signal_m[n + lag] with signal_s[n]: measured at grid_m[0] + (n + lag) step
    # meets simulated at grid_s[0] + n step, hence this shift for each lag.
    shifts = (grid_m[0] - grid_s[0]) + lags * step
    overlap = np.minimum(grid_m[-1] - shifts, grid_s[-1]) - np.maximum(
        grid_m[0] - shifts, grid_s[0]
    )
    allowed = overlap >= min_overlap_fraction * min(span_m, span_s) - 0.5 * step
    if shift_range is not None:
        allowed &= (shifts >= shift_range[0] - 1e-9 * step) & (
            shifts <= shift_range[1] + 1e-9 * step
        )
    if not np.any(allowed):
        raise CaseError(
            f"no shift within {shift_range} keeps {min_overlap_fraction:.0%} of the shorter record "
            "overlapping: check the shift range and the records' spans"
        )
    masked = np.where(allowed, corr, -np.inf)
    k = int(np.argmax(masked))
    at_edge = k == 0 or k == corr.size - 1 or not (allowed[k - 1] and allowed[k + 1])
    offset = 0.0
    if not at_edge:
        left, centre, right = corr[k - 1], corr[k], corr[k + 1]
        curvature = left - 2.0 * centre + right
        if curvature < 0.0:
            offset = 0.5 * (left - right) / curvature
    return Alignment(
        shift=float(shifts[k] + offset * step),
        grid_step=float(step),
        correlation=float(corr[k]),
        at_window_edge=bool(at_edge),
    )


def _percent(error: float, reference: float) -> float:
    return 100.0 * error / reference if reference != 0.0 else math.nan


def compare(
    measured_axis: FloatArray,
    measured: FloatArray,
    simulated_axis: FloatArray,
    simulated: FloatArray,
    shift: float,
) -> HistoryMetrics:
    """Metrics of a measured history against a simulated one, for a given shift.

    The metrics are evaluated at the measured samples whose aligned abscissa
    ``measured_axis - shift`` lies within the simulated record; the simulation (smooth and
    usually finer) is interpolated linearly onto them, so the measured noise is not smoothed.

    Parameters
    ----------
    measured_axis, measured
        ``(n_m,)`` measured abscissa and displacements, m (positive up, baseline removed).
    simulated_axis, simulated
        ``(n_s,)`` simulated abscissa and displacements, m.
    shift
        From :func:`estimate_shift`.

    Returns
    -------
    HistoryMetrics

    Raises
    ------
    CaseError
        Fewer than ``MIN_OVERLAP_SAMPLES`` measured samples overlap the simulation.
    """
    aligned = measured_axis - shift
    inside = (aligned >= simulated_axis[0]) & (aligned <= simulated_axis[-1])
    n = int(np.count_nonzero(inside))
    if n < MIN_OVERLAP_SAMPLES:
        raise CaseError(
            f"only {n} measured samples overlap the simulated record after alignment "
            f"(at least {MIN_OVERLAP_SAMPLES} needed)"
        )
    axis = aligned[inside]
    meas = measured[inside]
    sim = np.interp(axis, simulated_axis, simulated)
    window = (simulated_axis >= axis[0]) & (simulated_axis <= axis[-1])
    # The simulated peak is taken on the simulation's own samples, not on its interpolant at
    # the measured samples, so that a coarse measurement does not cut the simulated peak.
    simulated_peak = -float(np.min(simulated[window])) if np.any(window) else -float(np.min(sim))
    measured_peak = -float(np.min(meas))
    peak_error = simulated_peak - measured_peak
    measured_rms = float(np.sqrt(np.mean(meas**2)))
    rms_error = float(np.sqrt(np.mean((sim - meas) ** 2)))
    if np.std(meas) > 0.0 and np.std(sim) > 0.0:
        pearson = float(np.corrcoef(meas, sim)[0, 1])
    else:
        pearson = math.nan
    return HistoryMetrics(
        n_samples=n,
        measured_peak=measured_peak,
        simulated_peak=simulated_peak,
        peak_error=peak_error,
        peak_error_percent=_percent(peak_error, measured_peak),
        measured_rms=measured_rms,
        rms_error=rms_error,
        rms_error_percent=_percent(rms_error, measured_rms),
        pearson=pearson,
        axis=axis,
        measured=meas,
        simulated=sim,
    )


def _pairs(
    run: SimulatedRun, record: MeasuredRecord, mapping: Mapping[str, str] | None
) -> list[tuple[str, str]]:
    where = str(record.path) if record.path else "measured record"
    if mapping is None:
        missing = [name for name in record.names if name not in run.names]
        if missing:
            raise CaseError(
                f"{where}: column '{missing[0]}' has no probe of that name in {run.directory} "
                f"(probes: {', '.join(run.names)}); map it with --map {missing[0]}=PROBE"
            )
        pairs = [(name, name) for name in record.names]
    else:
        pairs = []
        for measured, probe in mapping.items():
            if measured not in record.names:
                raise CaseError(
                    f"--map {measured}={probe}: no column '{measured}' in {where} "
                    f"(columns: {', '.join(record.names)})"
                )
            if probe not in run.names:
                raise CaseError(
                    f"--map {measured}={probe}: no probe '{probe}' in {run.directory} "
                    f"(probes: {', '.join(run.names)})"
                )
            pairs.append((measured, probe))
    for measured, probe in pairs:
        unit = run.units[run.names.index(probe)]
        if unit != "m":
            raise CaseError(
                f"probe '{probe}' (for '{measured}') is in '{unit}'; an LVDT is compared with a "
                "displacement probe, unit 'm'"
            )
    return pairs


def validate(
    run: SimulatedRun, record: MeasuredRecord, settings: ValidationSettings | None = None
) -> ValidationReport:
    """Align and compare every mapped LVDT of ``record`` with its probe of ``run``.

    Parameters
    ----------
    run
        The simulated run (:func:`read_run`).
    record
        The measured record (:func:`read_measured`).
    settings
        Alignment and comparison options; default :class:`ValidationSettings()`.

    Returns
    -------
    ValidationReport

    Raises
    ------
    CaseError
        Unmapped columns, a non-displacement probe, a record by position without a speed,
        or records that cannot be aligned.
    """
    settings = settings or ValidationSettings()
    speed = settings.speed if settings.speed is not None else record.speed
    if record.abscissa is Abscissa.POSITION and speed is None:
        raise CaseError(
            f"{record.path}: a record by position needs the train speed to place the simulated "
            "history at x = v t: give --speed-kmh or a '# speed_kmh = ...' line"
        )
    sim_axis = run.time * speed if record.abscissa is Abscissa.POSITION and speed else run.time
    warnings: list[str] = []
    if run.status not in ("completed", "unknown"):
        warnings.append(f"the run's status is '{run.status}': it holds a partial history")
    comparisons: list[LvdtComparison] = []
    for measured_name, probe_name in _pairs(run, record, settings.mapping):
        meas = record.column(measured_name)
        sim = run.probe(probe_name)

        def align(m: FloatArray, s: FloatArray) -> Alignment:
            return estimate_shift(
                record.axis,
                m,
                sim_axis,
                s,
                shift_range=settings.shift_range,
                min_overlap_fraction=settings.min_overlap_fraction,
                grid_step=settings.grid_step,
            )

        arrival = run.load_arrival.get(probe_name)
        if arrival is not None and record.abscissa is Abscissa.POSITION and speed:
            arrival *= speed
        try:
            if settings.baseline is BaselineMode.PRE_PASSAGE:
                zeros = zero_and_align(
                    record.axis,
                    meas,
                    sim_axis,
                    sim,
                    align,
                    arrival=arrival,
                    before_load=run.before_load.get(probe_name),
                    fraction=settings.baseline_fraction,
                    default_fraction=DEFAULT_BASELINE_FRACTION,
                    label=measured_name,
                )
                zero_m, zero_s, alignment = zeros.measured, zeros.simulated, zeros.alignment
                warnings.extend(zeros.warnings)
            else:
                zero_m = zero_s = Zero(0.0, ZeroSource.NONE)
                alignment = align(meas, sim)
            base_m, base_s = zero_m.value, zero_s.value
            meas, sim = meas - base_m, sim - base_s
            metrics = compare(record.axis, meas, sim_axis, sim, alignment.shift)
        except CaseError as err:
            raise CaseError(f"LVDT '{measured_name}' vs probe '{probe_name}': {err}") from None
        if alignment.at_window_edge:
            warnings.append(
                f"{measured_name}: the correlation peak is on the bound of the searched shifts "
                "(shift not refined); widen the shift range or check the mapping"
            )
        if record.abscissa is Abscissa.TIME:
            shift_s = alignment.shift
            shift_m = alignment.shift * speed if speed else None
        else:
            shift_m = alignment.shift
            shift_s = alignment.shift / speed if speed else None
        comparisons.append(
            LvdtComparison(
                measured_name=measured_name,
                probe_name=probe_name,
                alignment=alignment,
                shift_s=shift_s,
                shift_m=shift_m,
                baseline_measured=base_m,
                baseline_simulated=base_s,
                metrics=metrics,
                zero_measured=zero_m,
                zero_simulated=zero_s,
            )
        )
    return ValidationReport(
        run_directory=run.directory,
        case_name=run.case_name,
        run_status=run.status,
        measured_path=record.path,
        abscissa=record.abscissa,
        speed=speed,
        settings=settings,
        lvdts=tuple(comparisons),
        warnings=tuple(warnings),
    )
