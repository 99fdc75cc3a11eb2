"""A validation's settings and report: how histories are aligned and compared, the metrics per
LVDT, and the files written from a report (see :mod:`fetrack.post.validation`)."""

import csv
import io
import json
import math
import os
import re
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.errors import CaseError
from fetrack.fileio import atomic_write_text
from fetrack.post.baseline import Zero
from fetrack.post.records import Abscissa

FloatArray = NDArray[np.float64]


class BaselineMode(StrEnum):
    """How the zero of each history is set before comparison."""

    PRE_PASSAGE = "pre-passage"  # subtract the mean of the first part of the record
    NONE = "none"  # compare the values as they are


def parse_mapping(text: str) -> dict[str, str]:
    """Parse ``"LVDT1=rail-slab,LVDT2=rail-ballasted"`` into measured name → probe name.

    Raises
    ------
    CaseError
        An item is not ``MEASURED=PROBE`` or a measured name repeats.
    """
    mapping: dict[str, str] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        measured, sep, probe = item.partition("=")
        measured, probe = measured.strip(), probe.strip()
        if not sep or not measured or not probe:
            raise CaseError(f"--map: '{item}' is not MEASURED=PROBE (e.g. LVDT1=rail-slab)")
        if measured in mapping:
            raise CaseError(f"--map: '{measured}' is mapped twice")
        mapping[measured] = probe
    if not mapping:
        raise CaseError("--map: empty mapping (expected MEASURED=PROBE[,MEASURED=PROBE...])")
    return mapping


def parse_shift_range(text: str) -> tuple[float, float]:
    """Parse ``"LO,HI"`` (s, or m for a record by position) into ``(lo, hi)``.

    Raises
    ------
    CaseError
        Not two numbers with ``lo <= hi``.
    """
    parts = text.split(",")
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        raise CaseError(f"--shift-range: '{text}' is not LO,HI (two numbers, e.g. 10,15)") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise CaseError(f"--shift-range: '{text}' needs finite LO <= HI")
    return lo, hi


# --------------------------------------------------------------------------------------------
# Settings and results


@dataclass(frozen=True)
class ValidationSettings:
    """How measured and simulated histories are aligned and compared.

    Attributes
    ----------
    mapping
        Measured LVDT name → simulated probe name. ``None``: every measured column is compared
        with the probe of the same name.
    speed
        Train speed, m/s, to convert simulated time into position (``x = v t``); needed for a
        record by position unless the file gives ``speed_kmh``. With a record in time it only
        adds the shift in metres to the report.
    baseline
        Zero offset handling, see :class:`BaselineMode`.
    baseline_fraction
        Fraction of each record's span (from its start) whose mean is the baseline, in (0, 1).
        ``None`` (default): the zero before the load — the run's state before the loads for the
        simulation, the measured record's part before the load arrives at the LVDT (placed
        by the alignment) — where the run's ``summary.json`` tells when the load arrives at
        the probe; else the first :data:`DEFAULT_BASELINE_FRACTION` of each record.
    shift_range
        ``(lo, hi)`` bounds of the searched shift, s (or m for a record by position), or
        ``None`` for every shift that keeps ``min_overlap_fraction`` of overlap.
    min_overlap_fraction
        Smallest overlap of the two records, as a fraction of the shorter span, in (0, 1].
    grid_step
        Step of the common uniform grid of the correlation, s (or m); ``None``: the smaller
        median sample spacing of the two records.
    """

    mapping: dict[str, str] | None = None
    speed: float | None = None
    baseline: BaselineMode = BaselineMode.PRE_PASSAGE
    baseline_fraction: float | None = None
    shift_range: tuple[float, float] | None = None
    min_overlap_fraction: float = 0.5
    grid_step: float | None = None

    def __post_init__(self) -> None:
        if self.speed is not None and not (math.isfinite(self.speed) and self.speed > 0.0):
            raise CaseError(f"speed = {self.speed!r} m/s: must be a positive number")
        if self.baseline_fraction is not None and not 0.0 < self.baseline_fraction < 1.0:
            raise CaseError(f"baseline_fraction = {self.baseline_fraction!r}: must be in (0, 1)")
        if not 0.0 < self.min_overlap_fraction <= 1.0:
            raise CaseError(
                f"min_overlap_fraction = {self.min_overlap_fraction!r}: must be in (0, 1]"
            )
        if self.shift_range is not None:
            lo, hi = self.shift_range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise CaseError(f"shift_range = {self.shift_range!r}: must be finite, lo <= hi")
        if self.grid_step is not None and not (
            math.isfinite(self.grid_step) and self.grid_step > 0.0
        ):
            raise CaseError(f"grid_step = {self.grid_step!r}: must be a positive number")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "mapping": self.mapping,
            "speed_m_s": self.speed,
            "baseline": self.baseline.value,
            "baseline_fraction": self.baseline_fraction,
            "shift_range": list(self.shift_range) if self.shift_range else None,
            "min_overlap_fraction": self.min_overlap_fraction,
            "grid_step": self.grid_step,
        }


@dataclass(frozen=True)
class Alignment:
    """The shift that lines a measured history up with the simulated one.

    ``aligned = measured_axis - shift`` is on the simulation's clock (or position).

    Attributes
    ----------
    shift
        Shift, in the abscissa's unit (s, or m for a record by position).
    grid_step
        Step of the common grid the correlation was computed on (same unit).
    correlation
        Normalised cross-correlation at the peak (1 for identical shapes).
    at_window_edge
        The peak lies on the bound of the searched window: the shift is not a true maximum
        (no sub-sample refinement); widen ``shift_range`` or check the mapping.
    """

    shift: float
    grid_step: float
    correlation: float
    at_window_edge: bool


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class HistoryMetrics:
    """Metrics of a measured history against a simulated one, after alignment.

    Displacements are in m; "peak" is the maximum *downward* displacement (positive number)
    within the overlap of the two records. Errors are simulated − measured; percentages are
    relative to the measured value (``nan`` when that is zero).

    Attributes
    ----------
    n_samples
        Measured samples in the overlap (the metrics' sample points).
    measured_peak, simulated_peak, peak_error, peak_error_percent
        Peaks and their difference.
    measured_rms, rms_error, rms_error_percent
        RMS of the measured history and of the difference over the overlap.
    pearson
        Pearson correlation coefficient of the two histories over the overlap.
    axis, measured, simulated
        ``(n_samples,)`` aligned abscissa (simulation clock, s, or position, m), measured and
        simulated (interpolated onto the measured samples) displacements, m.
    """

    n_samples: int
    measured_peak: float
    simulated_peak: float
    peak_error: float
    peak_error_percent: float
    measured_rms: float
    rms_error: float
    rms_error_percent: float
    pearson: float
    axis: FloatArray
    measured: FloatArray
    simulated: FloatArray


@dataclass(frozen=True)
class LvdtComparison:
    """One LVDT compared with its probe.

    Attributes
    ----------
    measured_name, probe_name
        The measured column and the simulated probe compared with it.
    alignment
        The shift found.
    shift_s, shift_m
        The shift in seconds and metres (``None`` when the speed is not known).
    baseline_measured, baseline_simulated
        Offsets subtracted, m (0 with ``BaselineMode.NONE``).
    zero_measured, zero_simulated
        Where the offsets come from (:class:`fetrack.post.baseline.Zero`: the window averaged, on
        the record's own abscissa, or the run's state before the loads).
    metrics
        Peak, RMS and correlation metrics and the aligned histories (baselines removed).
    """

    measured_name: str
    probe_name: str
    alignment: Alignment
    shift_s: float | None
    shift_m: float | None
    baseline_measured: float
    baseline_simulated: float
    metrics: HistoryMetrics
    zero_measured: Zero | None = None
    zero_simulated: Zero | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready metrics (no histories; ``nan`` becomes ``None``)."""

        def num(value: float | None) -> float | None:
            return None if value is None or not math.isfinite(value) else float(value)

        m = self.metrics
        return {
            "measured": self.measured_name,
            "probe": self.probe_name,
            "shift": num(self.alignment.shift),
            "shift_s": num(self.shift_s),
            "shift_m": num(self.shift_m),
            "grid_step": num(self.alignment.grid_step),
            "cross_correlation_at_shift": num(self.alignment.correlation),
            "shift_at_window_edge": self.alignment.at_window_edge,
            "baseline_measured_m": num(self.baseline_measured),
            "baseline_simulated_m": num(self.baseline_simulated),
            "baseline_measured_from": _zero_dict(self.zero_measured),
            "baseline_simulated_from": _zero_dict(self.zero_simulated),
            "n_samples": m.n_samples,
            "overlap": [num(float(m.axis[0])), num(float(m.axis[-1]))],
            "measured_peak_down_m": num(m.measured_peak),
            "simulated_peak_down_m": num(m.simulated_peak),
            "peak_error_m": num(m.peak_error),
            "peak_error_percent": num(m.peak_error_percent),
            "measured_rms_m": num(m.measured_rms),
            "rms_error_m": num(m.rms_error),
            "rms_error_percent": num(m.rms_error_percent),
            "pearson": num(m.pearson),
        }


def _zero_dict(zero: Zero | None) -> dict[str, Any] | None:
    if zero is None:
        return None
    window = None if zero.window is None else [float(zero.window[0]), float(zero.window[1])]
    return {"source": zero.source.value, "window": window}


@dataclass(frozen=True)
class ValidationReport:
    """Comparison of a run with a measured record, one :class:`LvdtComparison` per LVDT."""

    run_directory: Path
    case_name: str
    run_status: str
    measured_path: Path | None
    abscissa: Abscissa
    speed: float | None
    settings: ValidationSettings
    lvdts: tuple[LvdtComparison, ...]
    warnings: tuple[str, ...] = ()

    def lvdt(self, name: str) -> LvdtComparison:
        """The comparison of the measured column ``name``."""
        for item in self.lvdts:
            if item.measured_name == name:
                return item
        raise KeyError(f"no LVDT '{name}'; LVDTs: {[c.measured_name for c in self.lvdts]}")

    def to_dict(self) -> dict[str, Any]:
        """The content of ``validation.json``."""
        return {
            "run": str(self.run_directory),
            "case": self.case_name,
            "run_status": self.run_status,
            "measured": str(self.measured_path) if self.measured_path else None,
            "abscissa": self.abscissa.value,
            "abscissa_unit": self.abscissa.unit,
            "speed_m_s": self.speed,
            "settings": self.settings.to_dict(),
            "lvdts": [c.to_dict() for c in self.lvdts],
            "warnings": list(self.warnings),
        }


# --------------------------------------------------------------------------------------------
# Output


def _aligned_csv(report: ValidationReport) -> str:
    unit = report.abscissa.unit
    label = "time" if report.abscissa is Abscissa.TIME else "x"
    headers: list[str] = []
    columns: list[FloatArray] = []
    for c in report.lvdts:
        m = c.metrics
        headers += [f"{c.measured_name} {label} [{unit}]", f"{c.measured_name} measured [m]"]
        headers += [f"{c.measured_name} simulated {c.probe_name} [m]"]
        columns += [m.axis, m.measured, m.simulated]
    n = max(col.size for col in columns)
    padded = [np.pad(col, (0, n - col.size), constant_values=np.nan) for col in columns]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(headers)
    for row in np.column_stack(padded):
        writer.writerow(["" if math.isnan(v) else repr(float(v)) for v in row])
    return buf.getvalue()


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "lvdt"


def plot_overlays(report: ValidationReport, directory: str | os.PathLike[str]) -> list[Path]:
    """One PNG per LVDT: measured and simulated displacement (mm) after alignment.

    Returns
    -------
    list of pathlib.Path
        ``overlay_NAME.png`` files written.
    """
    # Imported here: matplotlib is needed for pictures only, not for the metrics.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    label = "time" if report.abscissa is Abscissa.TIME else "x"
    for c in report.lvdts:
        m = c.metrics
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ax.plot(
            m.axis,
            m.measured * 1e3,
            ".",
            ms=2.5,
            color="0.35",
            label=f"measured {c.measured_name}",
        )
        ax.plot(
            m.axis,
            m.simulated * 1e3,
            "-",
            lw=1.5,
            color="C0",
            label=f"simulated {c.probe_name}",
        )
        ax.set_xlabel(f"{label}, aligned to the simulation [{report.abscissa.unit}]")
        ax.set_ylabel("displacement, up positive [mm]")
        ax.set_title(
            f"{c.measured_name}: peak error {m.peak_error_percent:+.1f} %, "
            f"RMS error {m.rms_error_percent:.1f} %, r = {m.pearson:.3f}",
            fontsize="medium",
        )
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        fig.tight_layout()
        path = out / f"overlay_{_safe_name(c.measured_name)}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def write_validation(
    report: ValidationReport, directory: str | os.PathLike[str], *, plots: bool = True
) -> dict[str, Path]:
    """Write ``validation.json``, ``validation.csv`` and (``plots``) the overlay PNGs.

    Returns
    -------
    dict
        File role → path (``"overlay:NAME"`` for each picture).
    """
    out = Path(directory)
    files = {"json": out / "validation.json", "csv": out / "validation.csv"}
    atomic_write_text(files["csv"], _aligned_csv(report))
    atomic_write_text(files["json"], json.dumps(report.to_dict(), indent=2) + "\n")
    if plots:
        for c, path in zip(report.lvdts, plot_overlays(report, out), strict=True):
            files[f"overlay:{c.measured_name}"] = path
    return files


def format_table(report: ValidationReport) -> str:
    """A small text table of the metrics (displacements in mm)."""
    unit = report.abscissa.unit
    head = (
        f"{'LVDT':<14}{'probe':<16}{'shift [' + unit + ']':>12}{'peak meas':>11}{'peak sim':>10}"
        f"{'peak err':>10}{'RMS err':>10}{'RMS err':>9}{'r':>8}"
    )
    units = (
        f"{'':<14}{'':<16}{'':>12}{'[mm]':>11}{'[mm]':>10}{'[%]':>10}{'[mm]':>10}{'[%]':>9}{'':>8}"
    )
    lines = [head, units]
    for c in report.lvdts:
        m = c.metrics
        lines.append(
            f"{c.measured_name:<14}{c.probe_name:<16}{c.alignment.shift:>12.6g}"
            f"{m.measured_peak * 1e3:>11.4f}{m.simulated_peak * 1e3:>10.4f}"
            f"{m.peak_error_percent:>+10.2f}{m.rms_error * 1e3:>10.4f}"
            f"{m.rms_error_percent:>9.2f}{m.pearson:>8.4f}"
        )
    return "\n".join(line.rstrip() for line in lines)
