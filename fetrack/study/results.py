"""Gathering a study: ``study.json``, ``results.csv`` and the comparison plots of the
members' peaks against the varied parameters (see :mod:`fetrack.study.sweep`)."""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fetrack import __version__
from fetrack.fileio import atomic_write_text
from fetrack.study.members import MemberOutcome, MemberStatus, utc_now
from fetrack.study.plan import (
    MEMBER_FILE,
    RESULTS_FILE,
    STUDY_FILE,
    StudyMember,
    StudyMode,
    StudyPlan,
    format_value,
    parameter_labels,
)


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def write_study_json(
    plan: StudyPlan,
    outcomes: Mapping[str, MemberOutcome],
    backend: str,
    start: float,
    finished: bool,
) -> Path:
    study = plan.study
    counts: dict[str, int] = {}
    members = []
    for member in plan.members:
        outcome = outcomes.get(member.name)
        status = outcome.status.value if outcome else "pending"
        counts[status] = counts.get(status, 0) + 1
        members.append(
            {
                "name": member.name,
                "directory": member.name,
                "overrides": _jsonable(member.overrides),
                "status": status,
                "error": outcome.error if outcome else "",
                "wall_time_s": round(outcome.wall_time_s, 4) if outcome else None,
                "worker": outcome.worker if outcome else "",
                "case_sha256": member.case_hash,
            }
        )
    data = {
        "study": study.name,
        "description": study.description,
        "study_file": str(study.source.resolve()) if study.source else None,
        "base": str(study.base_path.resolve()),
        "base_case": plan.base.name,
        "mode": study.mode.value,
        "vary": _jsonable(study.vary),
        "run": {**study.run.model_dump(mode="json"), "backend": backend},
        "directory": str(plan.directory.resolve()),
        "fetrack_version": __version__,
        "state": "finished" if finished else "running",
        "updated_at": utc_now(),
        "wall_time_s": round(time.perf_counter() - start, 3),
        "n_members": len(plan.members),
        "counts": counts,
        "members": members,
    }
    path = plan.directory / STUDY_FILE
    atomic_write_text(path, json.dumps(data, indent=2) + "\n")
    return path


# ====================================================================== gathering
def _numeric_leaves(data: Any, prefix: str) -> Iterator[tuple[str, float]]:
    """Every numeric scalar of a nested dict/list, keyed by its dotted path."""
    if isinstance(data, Mapping):
        for key, value in data.items():
            yield from _numeric_leaves(value, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _numeric_leaves(value, f"{prefix}[{i}]")
    elif isinstance(data, int | float) and not isinstance(data, bool):
        yield prefix, float(data)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, Mapping | list):
        return json.dumps(value, separators=(",", ":"))
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@dataclass
class _Row:
    member: StudyMember
    outcome: MemberOutcome
    summary: dict[str, Any] = field(default_factory=dict)


def _read_summary(member: StudyMember) -> dict[str, Any]:
    """``summary.json`` of this member's case (a leftover of another case is ignored)."""
    try:
        record = json.loads((member.directory / MEMBER_FILE).read_text(encoding="utf-8"))
        if record.get("case_sha256") != member.case_hash:
            return {}
        return dict(json.loads((member.directory / "summary.json").read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return {}


def gather_results(plan: StudyPlan, outcomes: Sequence[MemberOutcome]) -> Path:
    """Write ``results.csv``: one row per member, in plan order.

    Columns: ``member``; one per ``[vary]`` path (its value); ``status`` (``completed``,
    ``failed``, ``interrupted`` or ``error``; a member finished by an earlier run is
    ``completed`` with ``reused = true``); ``reused``; ``wall_time_s``; for every probe
    ``<probe>.min [unit]`` and ``<probe>.max [unit]`` from ``summary.json``; every numeric
    scalar under ``metrics`` in ``summary.json`` as ``metrics.<path>``; ``error``.
    """
    rows = [
        _Row(member, outcome, _read_summary(member))
        for member, outcome in zip(plan.members, outcomes, strict=True)
    ]
    probes: dict[str, str] = {}  # name -> unit, in order of first appearance
    metrics: dict[str, None] = {}
    for row in rows:
        for name, peak in row.summary.get("peaks", {}).items():
            probes.setdefault(name, str(peak.get("unit", "")))
        for key, _ in _numeric_leaves(row.summary.get("metrics", {}), "metrics"):
            metrics.setdefault(key, None)
    paths = list(plan.study.vary)
    header = ["member", *paths, "status", "reused", "wall_time_s"]
    for name, unit in probes.items():
        header += [f"{name}.min [{unit}]", f"{name}.max [{unit}]"]
    header += [*metrics, "error"]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        reused = row.outcome.status is MemberStatus.SKIPPED
        status = MemberStatus.COMPLETED if reused else row.outcome.status
        cells = [row.member.name, *(_cell(row.member.overrides[p]) for p in paths)]
        cells += [status.value, _cell(reused), f"{row.outcome.wall_time_s:.4f}"]
        peaks = row.summary.get("peaks", {})
        for name in probes:
            peak = peaks.get(name, {})
            cells += [_cell(peak.get("min")), _cell(peak.get("max"))]
        found = dict(_numeric_leaves(row.summary.get("metrics", {}), "metrics"))
        cells += [_cell(found.get(key)) for key in metrics]
        cells.append(row.outcome.error)
        writer.writerow(cells)
    path = plan.directory / RESULTS_FILE
    atomic_write_text(path, buf.getvalue())
    return path


# ====================================================================== comparison plots
_SCALE = {"m": (1e3, "mm"), "N": (1e-3, "kN")}


def _as_number(value: Any) -> float | None:
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _float_cell(text: str | None) -> float:
    """A table cell as a number; NaN (a gap in the plot) where a member lacks the probe."""
    try:
        return float(text) if text else math.nan
    except ValueError:
        return math.nan


def plot_study(plan: StudyPlan, table: Path) -> list[Path]:
    """One PNG per varied parameter: each probe's min and max peak against its values.

    With more than one parameter (factorial mode) there is one line per combination of the
    other parameters; non-numeric values (names, tables) are placed at equal spacing.

    Returns
    -------
    list of pathlib.Path
        The files written (``peaks_vs_<label>.png`` in the study folder).
    """
    with table.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    probe_cols = [c for c in (rows[0].keys() if rows else ()) if c.endswith("]") and ".min [" in c]
    by_member = {r["member"]: r for r in rows if r["status"] == "completed"}
    members = [m for m in plan.members if m.name in by_member]
    if not members or not probe_cols:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = list(plan.study.vary)
    labels = parameter_labels(paths)
    written: list[Path] = []
    for path in paths:
        values = plan.study.vary[path]
        numeric = all(_as_number(v) is not None for v in values)
        others = [p for p in paths if p != path] if plan.study.mode is StudyMode.FACTORIAL else []
        groups: dict[tuple[int, ...], list[StudyMember]] = {}
        for member in members:
            groups.setdefault(tuple(member.indices[p] for p in others), []).append(member)
        fig, axes = plt.subplots(
            len(probe_cols), 1, figsize=(7, 2.8 * len(probe_cols) + 0.6), squeeze=False
        )
        for ax, col in zip(axes[:, 0], probe_cols, strict=True):
            probe, unit = col.split(".min [", 1)
            unit = unit.rstrip("]")
            scale, shown_unit = _SCALE.get(unit, (1.0, unit))
            for key, group in groups.items():
                group = sorted(group, key=lambda m: m.indices[path])
                x = [
                    _as_number(m.overrides[path]) if numeric else float(m.indices[path])
                    for m in group
                ]
                lo = [_float_cell(by_member[m.name][col]) * scale for m in group]
                hi = [
                    _float_cell(by_member[m.name][f"{probe}.max [{unit}]"]) * scale for m in group
                ]
                tag = ", ".join(
                    f"{labels[p]}={format_value(plan.study.vary[p][i])}"
                    for p, i in zip(others, key, strict=True)
                )
                (line,) = ax.plot(x, lo, "o-", label=f"min {tag}".strip())
                ax.plot(x, hi, "s--", color=line.get_color(), alpha=0.6, label=f"max {tag}".strip())
            if not numeric:
                ax.set_xticks(range(len(values)), [format_value(v) for v in values])
            ax.set_ylabel(f"{probe} [{shown_unit}]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="x-small", ncol=2)
        axes[-1, 0].set_xlabel(path)
        fig.suptitle(f"{plan.study.name}: peaks against {path}")
        fig.tight_layout()
        out = plan.directory / f"peaks_vs_{labels[path]}.png"
        fig.savefig(out, dpi=110)
        plt.close(fig)
        written.append(out)
    return written
