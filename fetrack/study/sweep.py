"""Parametric studies: one base case, values to vary, every combination run and gathered.

A study file (TOML, format in ``docs/sweeps.md``) names a base case and, under ``[vary]``,
case fields by dotted path with the list of values each takes::

    base = "../rail_on_rigid_base.toml"
    [vary]
    "railpads.k" = [40e6, 110e6, 200e6]
    "loads[0].force" = [-80e3, -120e3]

:func:`plan_study` builds and validates every member's case before anything runs, so a bad
path or value is reported at once; :func:`run_study` runs the members that are not finished
yet (locally on a process pool, or on a Dask distributed cluster), writes each member's result
into its own folder and gathers ``results.csv``, ``study.json`` and comparison plots.

The work is split by job: :mod:`fetrack.study.plan` (the study file, field paths, the
members' cases), :mod:`fetrack.study.members` (running a member, the process pool and Dask)
and :mod:`fetrack.study.results` (``study.json``, ``results.csv``, plots); this module
drives them and keeps the public names in one place.

Layout of a study folder::

    runs/<study>/
      study.json                 settings and the status of every member
      results.csv                one row per member: varied values, status, peaks, metrics
      peaks_vs_<parameter>.png   each probe's peaks against each varied parameter
      <member>/                  case.toml, member.json and the run's own files
                                 (summary.json, probes.csv, envelopes.csv ...)
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from fetrack.case.paths import apply_override, parse_path
from fetrack.study.members import (
    LOCAL_DASK,
    MemberOutcome,
    MemberStatus,
    MemberTask,
    check_scheduler,
    member_task,
    run_dask,
    run_member,
    run_pool,
    run_serial,
)
from fetrack.study.plan import (
    Study,
    StudyMember,
    StudyMode,
    StudyPlan,
    StudyRun,
    case_hash,
    finished_record,
    plan_study,
    resolve_path,
)
from fetrack.study.results import gather_results, plot_study, write_study_json

__all__ = [
    "MemberOutcome",
    "MemberStatus",
    "MemberTask",
    "Study",
    "StudyMember",
    "StudyMode",
    "StudyPlan",
    "StudyReport",
    "StudyRun",
    "apply_override",
    "case_hash",
    "default_workers",
    "gather_results",
    "parse_path",
    "plan_study",
    "plot_study",
    "resolve_path",
    "run_member",
    "run_study",
]


# ====================================================================== study driver
@dataclass(frozen=True)
class StudyReport:
    """What :func:`run_study` did: one outcome per member (plan order) and the files."""

    plan: StudyPlan
    outcomes: tuple[MemberOutcome, ...]
    table: Path
    summary: Path
    plots: tuple[Path, ...] = ()
    wall_time_s: float = 0.0

    @property
    def failed(self) -> tuple[MemberOutcome, ...]:
        """Members that did not complete."""
        return tuple(o for o in self.outcomes if not o.ok)

    def count(self, status: MemberStatus) -> int:
        """Number of members that ended with ``status``."""
        return sum(o.status is status for o in self.outcomes)


def default_workers(n_tasks: int) -> int:
    """Local processes: the CPU count, at least 1, at most the number of members to run."""
    return max(1, min(os.cpu_count() or 1, n_tasks))


def run_study(
    plan: StudyPlan,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_outcome: Callable[[MemberOutcome, int, int], None] | None = None,
    plots: bool | None = None,
) -> StudyReport:
    """Run the members of a study that are not finished, then gather the results.

    Parameters
    ----------
    plan
        From :func:`plan_study`.
    workers
        Local processes (default ``[run].workers``, else :func:`default_workers`); ``1`` runs
        the members in this process, one after the other.
    scheduler
        Address of a Dask distributed scheduler (default ``[run].scheduler``); when given, the
        members run on that cluster. ``"local"``: a Dask ``LocalCluster`` of ``workers``
        processes, started here and stopped when the study ends. The study folder must be
        reachable at the same path from every worker (a shared file system), since each
        worker writes its member's folder.
    on_outcome
        Called as ``on_outcome(outcome, n_done, n_members)`` when a member finishes (skipped
        members first).
    plots
        Write the comparison plots (default ``[run].plots``).

    Returns
    -------
    StudyReport
        Outcomes in plan order, ``results.csv``, ``study.json`` and the plot files.
    """
    start = time.perf_counter()
    settings = plan.study.run
    scheduler = scheduler or settings.scheduler
    outcomes: dict[str, MemberOutcome] = {}
    todo: list[StudyMember] = []
    for member in plan.members:
        record = finished_record(member)
        if record is None:
            todo.append(member)
        else:
            outcomes[member.name] = MemberOutcome(
                member.name,
                MemberStatus.SKIPPED,
                wall_time_s=float(record.get("wall_time_s", 0.0)),
                worker=str(record.get("worker", "")),
            )
    total = len(plan.members)
    if on_outcome is not None:
        for i, outcome in enumerate(outcomes.values(), start=1):
            on_outcome(outcome, i, total)
    plan.directory.mkdir(parents=True, exist_ok=True)
    n_workers = workers or settings.workers or default_workers(len(todo))
    if scheduler:
        check_scheduler(scheduler)
    if scheduler == LOCAL_DASK:
        backend = f"dask local ({n_workers} worker process(es))"
    elif scheduler:
        backend = f"dask {scheduler}"
    else:
        backend = f"{n_workers} local process(es)"
    write_study_json(plan, outcomes, backend, start, finished=False)
    tasks = [member_task(m) for m in todo]
    if not tasks:
        stream: Iterable[MemberOutcome] = ()
    elif scheduler:
        stream = run_dask(tasks, scheduler, n_workers)
    elif n_workers == 1 or len(tasks) == 1:
        stream = run_serial(tasks)
    else:
        stream = run_pool(tasks, n_workers)
    for outcome in stream:
        outcomes[outcome.name] = outcome
        # study.json is rewritten as members finish, so a long study can be followed
        write_study_json(plan, outcomes, backend, start, finished=False)
        if on_outcome is not None:
            on_outcome(outcome, len(outcomes), total)
    ordered = tuple(outcomes[m.name] for m in plan.members)
    table = gather_results(plan, ordered)
    summary = write_study_json(plan, outcomes, backend, start, finished=True)
    written: tuple[Path, ...] = ()
    if settings.plots if plots is None else plots:
        written = tuple(plot_study(plan, table))
    return StudyReport(plan, ordered, table, summary, written, time.perf_counter() - start)
