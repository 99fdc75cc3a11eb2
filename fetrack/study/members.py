"""Running the members of a study: one member in a worker, and the local process pool or
Dask cluster that runs many (see :mod:`fetrack.study.sweep`)."""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import time
import traceback
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from datetime import UTC, datetime
from enum import StrEnum
from pathlib import Path
from typing import Any

from fetrack import __version__
from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.fileio import atomic_write_text
from fetrack.study.plan import ERROR_FILE, MEMBER_FILE, StudyMember


# ====================================================================== running one member
class MemberStatus(StrEnum):
    """How a member of a study ended."""

    COMPLETED = "completed"  # ran now and completed
    SKIPPED = "skipped"  # completed by an earlier run of the study, same case
    FAILED = "failed"  # the run stopped early (NaN, failed solve): partial results kept
    INTERRUPTED = "interrupted"  # Ctrl-C inside the run
    SUSPECT = "suspect"  # completed, but the results leave physical bounds (see message)
    ERROR = "error"  # the run raised (build, solve or write); see error.txt


@dataclass(frozen=True)
class MemberTask:
    """What a worker needs to run one member: plain, picklable data."""

    name: str
    overrides: dict[str, Any]
    case_data: dict[str, Any]
    case_hash: str
    directory: str


@dataclass(frozen=True)
class MemberOutcome:
    """How one member ended; ``wall_time_s`` covers build, run and writing its files."""

    name: str
    status: MemberStatus
    error: str = ""
    wall_time_s: float = 0.0
    worker: str = ""

    @property
    def ok(self) -> bool:
        """Completed now or earlier."""
        return self.status in (MemberStatus.COMPLETED, MemberStatus.SKIPPED)


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _write_member_record(task: MemberTask, outcome: MemberOutcome) -> None:
    record = {
        "name": task.name,
        "overrides": task.overrides,
        "case_sha256": task.case_hash,
        "status": outcome.status.value,
        "error": outcome.error,
        "wall_time_s": round(outcome.wall_time_s, 4),
        "worker": outcome.worker,
        "fetrack_version": __version__,
        "finished_at": utc_now(),
    }
    atomic_write_text(Path(task.directory) / MEMBER_FILE, json.dumps(record, indent=2) + "\n")


def run_member(task: MemberTask) -> MemberOutcome:
    """Run one member and write its folder; never raises for a failure of the run itself.

    This is the function the process pool and the Dask workers call (top level, so that it
    pickles under the ``spawn`` start method). It writes ``case.toml``, the result files of
    :func:`fetrack.post.write.write_result` and, last, ``member.json``; an exception is recorded
    in ``member.json`` and ``error.txt`` with status ``error``.
    """
    from fetrack.model.model import build_model
    from fetrack.post.write import write_result
    from fetrack.run.analysis import simulate
    from fetrack.run.result import RunStatus

    start = time.perf_counter()
    out = Path(task.directory)
    out.mkdir(parents=True, exist_ok=True)
    # a stale record or summary of another case must not pass for this member's result
    for stale in (MEMBER_FILE, "summary.json", ERROR_FILE):
        (out / stale).unlink(missing_ok=True)
    worker = f"{os.uname().nodename}:{os.getpid()}"
    try:
        case = Case.from_dict(task.case_data)
        case.to_toml(out / "case.toml")
        result = simulate(build_model(case), progress=False)
        write_result(result, out)
        status = {
            RunStatus.COMPLETED: MemberStatus.COMPLETED,
            RunStatus.FAILED: MemberStatus.FAILED,
            RunStatus.INTERRUPTED: MemberStatus.INTERRUPTED,
            RunStatus.SUSPECT: MemberStatus.SUSPECT,
        }[result.status]
        error = "" if status is MemberStatus.COMPLETED else result.message
    except Exception as err:  # every failure is this member's, not the study's
        status, error = MemberStatus.ERROR, f"{type(err).__name__}: {err}"
        atomic_write_text(out / ERROR_FILE, traceback.format_exc())
    outcome = MemberOutcome(task.name, status, error, time.perf_counter() - start, worker)
    _write_member_record(task, outcome)
    return outcome


def member_task(member: StudyMember) -> MemberTask:
    return MemberTask(
        name=member.name,
        overrides=member.overrides,
        case_data=member.case.to_dict(),
        case_hash=member.case_hash,
        directory=str(member.directory.resolve()),
    )


def _lost(task: MemberTask, err: BaseException, start: float) -> MemberOutcome:
    """Outcome of a member whose worker died or could not be reached (recorded here)."""
    outcome = MemberOutcome(
        task.name, MemberStatus.ERROR, f"{type(err).__name__}: {err}", time.perf_counter() - start
    )
    Path(task.directory).mkdir(parents=True, exist_ok=True)
    _write_member_record(task, outcome)
    return outcome


def run_serial(tasks: Sequence[MemberTask]) -> Iterator[MemberOutcome]:
    for task in tasks:
        yield run_member(task)


def run_pool(tasks: Sequence[MemberTask], workers: int) -> Iterator[MemberOutcome]:
    start = time.perf_counter()
    # spawn: a fresh interpreter per worker; forking a process that holds solver threads is
    # not safe, and spawn behaves the same on Linux, macOS and Windows
    context = multiprocessing.get_context("spawn")
    # members share the cores: each worker's numba and MKL/OpenBLAS threads get its share
    # (oversubscribed solver threads made two 2-thread members ~9x slower each, measured)
    env = _thread_env(workers)
    saved = {name: os.environ.get(name) for name in env}
    os.environ.update(env)  # inherited by the workers, spawned lazily
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures: dict[Future[MemberOutcome], MemberTask] = {
                pool.submit(run_member, task): task for task in tasks
            }
            try:
                for future in as_completed(futures):
                    try:
                        yield future.result()
                    except Exception as err:  # a worker died (BrokenProcessPool) or pickling
                        yield _lost(futures[future], err, start)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


LOCAL_DASK = "local"  # the scheduler "address" that makes fetrack start a LocalCluster


def check_scheduler(address: str) -> str:
    """``address`` if it is ``"local"`` or a Dask scheduler URL (``tcp://host:8786``).

    Raises
    ------
    CaseError
        Anything else, naming the value and what is allowed.
    """
    if address == LOCAL_DASK or "://" in address:
        return address
    raise CaseError(
        f'Dask scheduler = "{address}": give "local" (a LocalCluster started by fetrack) or '
        "a scheduler address such as tcp://head-node:8786"
    )


def _thread_env(workers: int) -> dict[str, str]:
    """Solver threads per worker: the cores shared out among ``workers`` processes."""
    threads = str(max(1, (os.cpu_count() or 1) // workers))
    names = ("NUMBA_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
    return dict.fromkeys(names, threads)


def run_dask(tasks: Sequence[MemberTask], address: str, workers: int) -> Iterator[MemberOutcome]:
    check_scheduler(address)
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_as_completed
    except ImportError:
        raise CaseError(
            f'scheduler = "{address}" needs dask.distributed: pip install "fetrack[dask]"'
        ) from None
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if address == LOCAL_DASK:
            # one single-threaded Dask worker process per member at a time; the member's
            # solvers get the worker's share of the cores, as the local process pool gives
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    env=_thread_env(workers),
                )
            )
            address = cluster.scheduler_address
        try:
            client = Client(address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as err:
            raise CaseError(f"cannot reach the Dask scheduler at {address}: {err}") from None
        yield from _gather_dask(stack.enter_context(client), tasks, dask_as_completed, start)


def _gather_dask(
    client: Any, tasks: Sequence[MemberTask], dask_as_completed: Any, start: float
) -> Iterator[MemberOutcome]:
    # pure=False: a member is a side-effecting job (it writes files), never a cached value
    futures = {client.submit(run_member, task, pure=False): task for task in tasks}
    for future in dask_as_completed(list(futures)):
        try:
            yield future.result()
        except Exception as err:  # the worker was lost, or the task could not run there
            yield _lost(futures[future], err, start)
