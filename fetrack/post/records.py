"""Reading the two sides of a validation: a measured record (CSV of LVDT displacements, units
in the header, ``#`` metadata) and a ``fetrack run`` folder (see :mod:`fetrack.post.validation`)."""

import csv
import io
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fetrack.errors import CaseError
from fetrack.fileio import read_input_text

FloatArray = NDArray[np.float64]

KMH = 1.0 / 3.6  # m/s per km/h
DISPLACEMENT_UNITS: dict[str, float] = {"m": 1.0, "mm": 1e-3}  # header unit → factor to metres

# A long measured record resampled at the simulation's step can be large; beyond this many
# points the common grid is made coarser (the FFT correlation stays a fraction of a second).
MAX_GRID_POINTS = 2_000_000
MIN_OVERLAP_SAMPLES = 8
DEFAULT_BASELINE_FRACTION = 0.1
"""Part of a record's span, from its start, averaged for its zero when the load's arrival is
not known (a run folder without ``probe_reference``, a record whose load never comes near)."""

_HEADER = re.compile(r"^\s*(?P<name>.*?)\s*\[\s*(?P<unit>[^\]]*?)\s*\]\s*$")
_METADATA = re.compile(r"^#\s*(?P<key>[A-Za-z_][A-Za-z0-9_]*)\s*=\s*(?P<value>.*?)\s*$")


class Abscissa(StrEnum):
    """What a record is a function of."""

    TIME = "time"  # seconds
    POSITION = "position"  # metres (x = v t)

    @property
    def unit(self) -> str:
        """SI unit of the abscissa: ``"s"`` or ``"m"``."""
        return "s" if self is Abscissa.TIME else "m"


class PositiveDirection(StrEnum):
    """Which way a measured displacement is positive."""

    UP = "up"  # fetrack's convention
    DOWN = "down"  # common for LVDTs: settlement positive


# --------------------------------------------------------------------------------------------
# Records


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class MeasuredRecord:
    """Measured LVDT histories read from a CSV file.

    Attributes
    ----------
    path
        File read (``None`` for records built in Python).
    abscissa
        Whether ``axis`` is time (s) or position (m).
    axis
        ``(n,)`` strictly increasing sample times, s, or positions, m.
    names
        LVDT names (CSV headers without their unit), ``(n_lvdt,)``.
    values
        ``(n, n_lvdt)`` displacements, m, positive up (converted from the file's unit and sign).
    metadata
        ``# key = value`` lines of the file, as text.
    speed
        Train speed from the metadata (``speed_kmh`` or ``speed_m_s``), m/s, or ``None``.
    """

    path: Path | None
    abscissa: Abscissa
    axis: FloatArray
    names: tuple[str, ...]
    values: FloatArray
    metadata: dict[str, str] = field(default_factory=dict)
    speed: float | None = None

    def column(self, name: str) -> FloatArray:
        """History ``(n,)`` of the LVDT ``name``, m."""
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no LVDT '{name}'; LVDTs: {list(self.names)}") from None


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class SimulatedRun:
    """Probe histories of a ``fetrack run`` folder.

    Attributes
    ----------
    directory
        The run folder.
    case_name, status
        From ``summary.json`` (``""`` and ``"unknown"`` when it is missing).
    time
        ``(n_t,)`` s.
    names, units
        Probe names and SI units, ``(n_probes,)``.
    values
        ``(n_t, n_probes)`` probe values, SI (displacements in m, positive up).
    before_load
        Probe name → its value before the loads (the self-weight state, in the probe's
        reference), where ``summary.json`` gives it (:mod:`fetrack.run.traffic`).
    load_arrival
        Probe name → when the first wheel or moving load comes near the probe, s (``None``:
        never), where ``summary.json`` gives it.
    """

    directory: Path
    case_name: str
    status: str
    time: FloatArray
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: FloatArray
    before_load: dict[str, float | None] = field(default_factory=dict)
    load_arrival: dict[str, float | None] = field(default_factory=dict)

    def probe(self, name: str) -> FloatArray:
        """History ``(n_t,)`` of the probe ``name``."""
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no probe '{name}'; probes: {list(self.names)}") from None


def _split_header(cell: str, where: str) -> tuple[str, str]:
    match = _HEADER.match(cell)
    if match is None or not match["name"]:
        raise CaseError(
            f"{where}: header '{cell}' is not 'NAME [unit]' (units allowed: "
            f"{', '.join(DISPLACEMENT_UNITS)})"
        )
    return match["name"], match["unit"]


def _abscissa_of(cell: str, where: str) -> Abscissa:
    key = re.sub(r"\s+", "", cell).lower()
    if key in ("time_s", "time[s]"):
        return Abscissa.TIME
    if key in ("x_m", "x[m]"):
        return Abscissa.POSITION
    raise CaseError(
        f"{where}: first column '{cell}' must be 'time_s' (or 'time [s]') for a record in time "
        "or 'x_m' (or 'x [m]') for a record by position"
    )


def _speed_from_metadata(metadata: Mapping[str, str], where: str) -> float | None:
    for key, factor in (("speed_kmh", KMH), ("speed_m_s", 1.0)):
        if key in metadata:
            try:
                value = float(metadata[key]) * factor
            except ValueError:
                value = math.nan
            if not (math.isfinite(value) and value > 0.0):
                raise CaseError(
                    f"{where}: metadata {key} = '{metadata[key]}' must be a positive number"
                )
            return value
    return None


def read_measured(
    path: str | os.PathLike[str], *, positive: PositiveDirection | None = None
) -> MeasuredRecord:
    """Read a measured LVDT record.

    Layout (``docs/validation.md``)::

        # speed_kmh = 200          <- optional metadata, '# key = value'
        # positive = down          <- sign of the LVDT readings (default: up, as fetrack)
        time_s,LVDT1 [mm],LVDT2 [m]
        0.000,0.012,0.0000101
        ...

    The first column is ``time_s`` / ``time [s]`` (seconds) or ``x_m`` / ``x [m]`` (position,
    metres), strictly increasing; every other column is one LVDT, ``NAME [m]`` or ``NAME [mm]``.
    Lines starting with ``#`` and blank lines are skipped.

    Parameters
    ----------
    path
        CSV file.
    positive
        Sign of the readings; overrides the file's ``# positive = ...`` line.

    Returns
    -------
    MeasuredRecord
        Values in metres, positive up.

    Raises
    ------
    CaseError
        The file is missing or malformed; the message names the file, line and column.
    """
    source = Path(path)
    text = read_input_text(source, "measured record", encoding="utf-8-sig")
    metadata: dict[str, str] = {}
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            if header is None and (match := _METADATA.match(stripped)):
                metadata[match["key"].lower()] = match["value"]
            continue
        cells = [c.strip() for c in next(csv.reader([stripped]))]
        if header is None:
            header, header_line = cells, number
        else:
            rows.append((number, cells))
    if header is None:
        raise CaseError(f"{source}: no header line (expected e.g. 'time_s,LVDT1 [mm]')")
    where = f"{source}: line {header_line}"
    abscissa = _abscissa_of(header[0], where)
    if len(header) < 2:
        raise CaseError(f"{where}: no LVDT column after '{header[0]}' (expected 'NAME [mm]')")
    names: list[str] = []
    factors: list[float] = []
    for cell in header[1:]:
        name, unit = _split_header(cell, where)
        if unit not in DISPLACEMENT_UNITS:
            raise CaseError(
                f"{where}: column '{cell}': unit '{unit}' not allowed (allowed: "
                f"{', '.join(DISPLACEMENT_UNITS)})"
            )
        if name in names:
            raise CaseError(f"{where}: column '{name}' appears twice")
        names.append(name)
        factors.append(DISPLACEMENT_UNITS[unit])
    if len(rows) < MIN_OVERLAP_SAMPLES:
        raise CaseError(
            f"{source}: {len(rows)} data rows; at least {MIN_OVERLAP_SAMPLES} are needed"
        )
    data = np.empty((len(rows), len(header)))
    for i, (number, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise CaseError(
                f"{source}: line {number}: {len(cells)} values, the header has {len(header)} "
                f"columns ({', '.join(header)})"
            )
        for j, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise CaseError(
                    f"{source}: line {number}, column '{header[j]}': '{cell}' is not a finite "
                    "number"
                )
            data[i, j] = value
    axis = data[:, 0]
    steps = np.diff(axis)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0)) + 1
        raise CaseError(
            f"{source}: line {rows[i][0]}, column '{header[0]}': {float(axis[i])!r} does not "
            f"increase (previous {float(axis[i - 1])!r}); the first column must be strictly "
            "increasing"
        )
    sign_text = metadata.get("positive", PositiveDirection.UP.value).lower()
    if positive is None:
        try:
            positive = PositiveDirection(sign_text)
        except ValueError:
            raise CaseError(
                f"{source}: metadata positive = '{sign_text}' must be 'up' or 'down'"
            ) from None
    sign = 1.0 if positive is PositiveDirection.UP else -1.0
    values = data[:, 1:] * (sign * np.asarray(factors))
    return MeasuredRecord(
        path=source,
        abscissa=abscissa,
        axis=axis,
        names=tuple(names),
        values=values,
        metadata=metadata,
        speed=_speed_from_metadata(metadata, str(source)),
    )


def read_run(directory: str | os.PathLike[str]) -> SimulatedRun:
    """Read ``probes.csv`` (and ``summary.json`` if present) written by ``fetrack run``.

    Parameters
    ----------
    directory
        Run folder (as written by :func:`fetrack.post.write.write_result`).

    Returns
    -------
    SimulatedRun

    Raises
    ------
    CaseError
        No ``probes.csv``, a malformed one, or a static run (a single time point).
    """
    folder = Path(directory)
    probes = folder / "probes.csv"
    if not probes.is_file():
        raise CaseError(f"{folder}: no probes.csv (is this a folder written by 'fetrack run'?)")
    table = list(csv.reader(io.StringIO(read_input_text(probes, "probes file"), newline="")))
    if not table or table[0][:1] != ["time [s]"]:
        raise CaseError(f"{probes}: line 1 must start with 'time [s]' (fetrack probes layout)")
    names: list[str] = []
    units: list[str] = []
    for cell in table[0][1:]:
        name, unit = _split_header(cell, f"{probes}: line 1")
        names.append(name)
        units.append(unit)
    rows = [row for row in table[1:] if row]
    for number, row in enumerate(rows, start=2):
        if len(row) != len(names) + 1:
            raise CaseError(
                f"{probes}: line {number}: {len(row)} values, expected {len(names) + 1}"
            )
    data = np.empty((len(rows), len(names) + 1))
    for number, row in enumerate(rows, start=2):
        for j, cell in enumerate(row):
            try:
                data[number - 2, j] = float(cell)
            except ValueError:
                raise CaseError(
                    f"{probes}: line {number}, column '{table[0][j]}': {cell!r} is not a number"
                ) from None
    if data.shape[0] < 2:
        raise CaseError(
            f"{probes}: {data.shape[0]} time point(s); validation needs the histories of a "
            "dynamic run"
        )
    case_name, status = "", "unknown"
    before_load: dict[str, float | None] = {}
    load_arrival: dict[str, float | None] = {}
    summary_path = folder / "summary.json"
    if summary_path.is_file():
        try:
            summary = json.loads(read_input_text(summary_path, "run summary"))
        except json.JSONDecodeError as err:
            raise CaseError(
                f"{summary_path}: not valid JSON ({err.msg}, line {err.lineno})"
            ) from None
        if not isinstance(summary, dict):
            raise CaseError(f"{summary_path}: not a fetrack run summary (a JSON object)")
        case_name = str(summary.get("case", ""))
        status = str(summary.get("status", "unknown"))
        for name, ref in (summary.get("probe_reference") or {}).items():
            if ref.get("before_load") is not None:
                before_load[name] = float(ref["before_load"])
            if "load_arrival_s" in ref:
                arrival = ref["load_arrival_s"]
                load_arrival[name] = None if arrival is None else float(arrival)
    return SimulatedRun(
        directory=folder,
        case_name=case_name,
        status=status,
        time=data[:, 0],
        names=tuple(names),
        units=tuple(units),
        values=data[:, 1:],
        before_load=before_load,
        load_arrival=load_arrival,
    )
