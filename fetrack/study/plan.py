"""A study's plan: the study file's model, the field paths it varies and every member's
validated case, built before anything runs (see :mod:`fetrack.study.sweep`)."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError

from fetrack.case import Case
from fetrack.case import paths as field_paths
from fetrack.case.consistency import check_files
from fetrack.case.messages import grouped_problems, show, validation_problems
from fetrack.case.paths import Location, apply_override
from fetrack.case.paths import plain_copy as _plain
from fetrack.errors import CaseError
from fetrack.fileio import read_input_text

MEMBER_FILE = "member.json"
"""Sidecar written last in a member folder: overrides, case hash, status, error, wall time."""
ERROR_FILE = "error.txt"
"""Traceback of a member whose run raised."""
RESULTS_FILE = "results.csv"
STUDY_FILE = "study.json"
_MAX_NAME = 120  # member folder names stay well below file-system limits
_MAX_REPORTED = 12  # input problems listed before "... and N more"


# ====================================================================== study file model
class StudyMode(StrEnum):
    """How the value lists of ``[vary]`` are combined."""

    FACTORIAL = "factorial"  # every combination (cartesian product)
    ZIP = "zip"  # the i-th values of every list together; lists of equal length


class StudyRun(BaseModel):
    """``[run]``: where and how the members run.

    ``workers``: local processes (default: the CPU count, at most the number of members to
    run; ``1`` runs the members one after the other in this process). ``scheduler``: the
    address of a Dask distributed scheduler (``tcp://host:8786``): the members then run on that
    cluster and ``workers`` is ignored; or ``"local"``: a Dask ``LocalCluster`` of ``workers``
    processes started (and stopped) by fetrack itself. ``directory``: the study folder (default
    ``runs/<study name>``, relative to the working directory). ``progress``: print one line per
    finished member. ``plots``: write the comparison plots. ``quick``: vary the base case's
    quick variant (its ``[quick]`` table applied first, :func:`fetrack.study.variants.quick_case`).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    workers: Annotated[int, Field(ge=1)] | None = None
    scheduler: Annotated[str, Field(min_length=1)] | None = None
    directory: Annotated[str, Field(min_length=1)] | None = None
    progress: bool = True
    plots: bool = True
    quick: bool = False


class Study(BaseModel):
    """A parametric study file.

    ``base`` is the base case file, relative to the study file; ``vary`` maps dotted case
    field paths (see :func:`parse_path`) to the values they take; ``mode`` combines them
    (``factorial`` by default, or ``zip``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    base: Annotated[str, Field(min_length=1)]
    mode: StudyMode = StudyMode.FACTORIAL
    vary: Annotated[dict[str, Annotated[list[Any], Field(min_length=1)]], Field(min_length=1)]
    run: StudyRun = StudyRun()
    _source: Path | None = PrivateAttr(default=None)

    @property
    def source(self) -> Path | None:
        """The study file this study was read from, if any."""
        return self._source

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | os.PathLike[str] = "") -> Study:
        """Validate a study from plain data; ``name`` defaults to the file's stem.

        Raises
        ------
        CaseError
            One line per problem, naming the field.
        """
        data = dict(data)
        if source and "name" not in data:
            data["name"] = Path(source).stem
        try:
            study = cls.model_validate(data)
        except ValidationError as err:
            raise _study_error(err, str(source)) from None
        study._source = Path(source) if source else None
        if study.mode is StudyMode.ZIP:
            lengths = {path: len(values) for path, values in study.vary.items()}
            if len(set(lengths.values())) > 1:
                where = f"{source}: " if source else ""
                raise CaseError(
                    f"{where}mode = 'zip' pairs the i-th values of every list, so the lists "
                    f"must have the same length; got {lengths}"
                )
        return study

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Study:
        """Read and validate a study file."""
        path = Path(path)
        try:
            data = tomllib.loads(read_input_text(path, "study file"))
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"{path}: not valid TOML: {err}") from None
        return cls.from_dict(data, source=path)

    @property
    def base_path(self) -> Path:
        """The base case file (resolved against the study file's folder)."""
        base = Path(self.base)
        if self.source is not None and not base.is_absolute():
            base = self.source.parent / base
        return base


def _study_error(err: ValidationError, source: str) -> CaseError:
    rows = []
    for item in err.errors():
        loc = ".".join(f'"{p}"' if isinstance(p, str) and "." in p else str(p) for p in item["loc"])
        msg = item["msg"]
        if item["type"] == "extra_forbidden":
            msg = "unknown field (see docs/sweeps.md)"
        elif item["type"] == "missing":
            msg = "required field is missing"
        rows.append(f"{loc or '(study)'}: {msg}")
    where = f"{source}: " if source else ""
    if len(rows) == 1:
        return CaseError(f"{where}invalid study: {rows[0]}")
    return CaseError(f"{where}invalid study ({len(rows)} problems):\n  " + "\n  ".join(rows))


# ====================================================================== field paths
# The path syntax lives in fetrack.case.paths (shared with [quick] and Case.with_values).


def resolve_path(text: str, data: Mapping[str, Any], label: str = "vary") -> Location:
    """:func:`fetrack.case.paths.resolve_path` into a case (``data``: the base case's
    :meth:`~fetrack.case.Case.to_dict`)."""
    return field_paths.resolve_path(text, data, Case, label)


# ====================================================================== members
def case_hash(case: Case) -> str:
    """SHA-256 of the canonical case dict (sorted keys): equal cases have equal hashes."""
    text = json.dumps(case.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class StudyMember:
    """One case of a study: its overrides, validated case and folder.

    ``overrides`` maps each ``[vary]`` path (as written in the study) to this member's value;
    ``indices`` gives the position of each value in its list.
    """

    name: str
    overrides: dict[str, Any]
    indices: dict[str, int]
    case: Case
    case_hash: str
    directory: Path

    def is_finished(self) -> bool:
        """True when the folder holds a completed run of exactly this case."""
        return finished_record(self) is not None


@dataclass(frozen=True)
class StudyPlan:
    """A validated study: every member built, nothing run yet."""

    study: Study
    base: Case
    directory: Path
    members: tuple[StudyMember, ...]


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value.is_integer() and abs(value) < 1e6:
            return str(int(value))
        text = f"{value:.6g}"
        # 4e+07 -> 4e7, 1.5e-05 -> 1.5e-5: shorter folder names
        return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)
    if isinstance(value, str):
        return value
    digest = hashlib.sha1(json.dumps(value, sort_keys=True).encode()).hexdigest()[:8]
    return f"table-{digest}"


def _sanitise(text: str) -> str:
    """Keep folder names portable: letters, digits and ``._=+-``; the rest becomes ``-``."""
    text = re.sub(r"[^A-Za-z0-9._=+-]+", "-", text)
    return text.strip(".") or "member"


def parameter_labels(paths: Sequence[str]) -> dict[str, str]:
    """Shortest unique trailing part of each path (``railpads.k`` → ``k``)."""
    parts = {p: re.split(r"\.(?![^\[]*\])", p) for p in paths}
    depth = dict.fromkeys(paths, 1)
    while True:
        labels = {
            p: re.sub(r"\[([^\]]*)\]", r"-\1", ".".join(parts[p][-depth[p] :])) for p in paths
        }
        clashes = {p for p in paths if list(labels.values()).count(labels[p]) > 1}
        grow = {p for p in clashes if depth[p] < len(parts[p])}
        if not grow:
            return {p: _sanitise(label) for p, label in labels.items()}
        for p in grow:
            depth[p] += 1


def _member_names(combos: Sequence[dict[str, Any]], paths: Sequence[str]) -> list[str]:
    labels = parameter_labels(paths)
    names = []
    for combo in combos:
        name = "__".join(f"{labels[p]}={_sanitise(format_value(combo[p]))}" for p in paths)
        if len(name) > _MAX_NAME:
            digest = hashlib.sha1(name.encode()).hexdigest()[:10]
            name = f"{name[: _MAX_NAME - 12]}-{digest}"
        names.append(name)
    seen: dict[str, int] = {}
    unique = []
    for name in names:  # values that print alike (1.0000001 and 1.0000002) stay apart
        seen[name] = seen.get(name, 0) + 1
        unique.append(name if seen[name] == 1 else f"{name}__{seen[name]}")
    return unique


def _combinations(study: Study) -> list[dict[str, int]]:
    paths = list(study.vary)
    if study.mode is StudyMode.ZIP:
        n = len(next(iter(study.vary.values())))
        return [dict.fromkeys(paths, i) for i in range(n)]
    ranges = [range(len(study.vary[p])) for p in paths]
    return [dict(zip(paths, idx, strict=True)) for idx in itertools.product(*ranges)]


def _blame(err_loc: Sequence[str | int], locations: Mapping[str, Location]) -> list[str]:
    """The overrides an error location points at (union tags in the location are skipped)."""

    def within(override: Location) -> bool:
        # the error lies inside the overridden value: override is a subsequence of err_loc
        if not err_loc or not override or err_loc[0] != override[0]:
            return False
        it = iter(err_loc)
        return all(any(part == e for e in it) for part in override)

    def above(override: Location) -> bool:
        # a part's own validator failed on a part that contains the override
        return len(err_loc) < len(override) and tuple(override[: len(err_loc)]) == tuple(err_loc)

    if len(locations) == 1:  # the base case is valid, so its one change is to blame
        return list(locations)
    hits = [p for p, loc in locations.items() if within(loc)]
    return hits or [p for p, loc in locations.items() if above(loc) or not err_loc]


def plan_study(
    study: Study, directory: str | os.PathLike[str] | None = None, base: Case | None = None
) -> StudyPlan:
    """Build and validate every member of a study.

    Parameters
    ----------
    study
        The study.
    directory
        The study folder; default ``[run].directory`` or ``runs/<study name>``.
    base
        The base case, when already read (default: read ``study.base_path``).

    Returns
    -------
    StudyPlan
        The members in ``[vary]`` order (the last path varies fastest).

    Raises
    ------
    CaseError
        For an unreadable or invalid base case, an unknown path, a value that makes a
        member's case invalid (``vary."railpads.k"[2] = -1.0: railpads.stiffness ...``), or
        a file a member names that cannot be read as its run would
        (:func:`fetrack.case.consistency.check_files`).
    """
    if base is None:
        try:
            base = Case.from_toml(study.base_path)
        except CaseError as err:
            raise CaseError(f"base case of study '{study.name}': {err}") from None
    if study.run.quick:
        from fetrack.study.variants import quick_case

        base = quick_case(base)
    base_data = base.to_dict()
    where = f"{study.source}: " if study.source is not None else ""
    try:
        locations = {path: resolve_path(path, base_data) for path in study.vary}
    except CaseError as err:
        raise CaseError(f"{where}{err}") from None
    seen_locations: dict[Location, str] = {}
    for path, loc in locations.items():
        if loc in seen_locations:
            raise CaseError(
                f'{where}vary."{path}" and vary."{seen_locations[loc]}" name the same field'
            )
        seen_locations[loc] = path
    out = Path(directory or study.run.directory or Path("runs") / _sanitise(study.name))
    paths = list(study.vary)
    combos = _combinations(study)
    values = [{p: study.vary[p][idx[p]] for p in paths} for idx in combos]
    names = _member_names(values, paths)
    members: list[StudyMember] = []
    problems: dict[str, None] = {}  # ordered set: one line per (value, problem)
    for idx, combo, name in zip(combos, values, names, strict=True):
        data = _plain(base_data)
        for path in paths:
            apply_override(data, locations[path], combo[path])
        try:
            case = Case.model_validate(data)
        except ValidationError as err:
            for line, problem in grouped_problems(validation_problems(err, Case)):
                blamed = _blame(problem.location, {p: locations[p] for p in paths})
                if len(blamed) == 1:
                    p = blamed[0]
                    problems[f'vary."{p}"[{idx[p]}] = {show(combo[p])}: {line}'] = None
                else:
                    problems[f"member {name}: {line}"] = None
            continue
        try:
            check_files(case)
        except CaseError as err:
            problems[f"member {name}: {err}"] = None
            continue
        members.append(
            StudyMember(
                name=name,
                overrides=dict(combo),
                indices=dict(idx),
                case=case,
                case_hash=case_hash(case),
                directory=out / name,
            )
        )
    if problems:
        rows = list(problems)
        shown = rows[:_MAX_REPORTED]
        if len(rows) > len(shown):
            shown.append(f"... and {len(rows) - len(shown)} more")
        if len(shown) == 1:
            raise CaseError(f"{where}invalid study: {shown[0]}")
        raise CaseError(f"{where}invalid study ({len(rows)} problems):\n  " + "\n  ".join(shown))
    return StudyPlan(study=study, base=base, directory=out, members=tuple(members))


def finished_record(member: StudyMember) -> dict[str, Any] | None:
    """``member.json`` of a completed run of exactly this member's case, else None."""
    try:
        record = json.loads((member.directory / MEMBER_FILE).read_text(encoding="utf-8"))
        summary = json.loads((member.directory / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    same_case = record.get("case_sha256") == member.case_hash
    done = record.get("status") == "completed" and summary.get("status") == "completed"
    return record if same_case and done else None
