"""The dynamic driver: one time loop for every partition's system.

:func:`run_system` steps a :class:`~fetrack.run.system.DynamicSystem` over its time grid and
records, at t = 0 and after every step ``i = 1 … n_steps``: the probe values (one row per
step), the envelopes along the rails (:class:`~fetrack.run.envelopes.EnvelopeTracker`,
measured from the system's self-weight state), the physical bounds
(:class:`~fetrack.run.plausibility.PlausibilityMonitor`) and, with ``outputs``, the VTK frames,
the peak state and the checkpoints (:mod:`fetrack.run.output`; ``outputs.resume`` continues
from the checkpoint with the records restored, and the result equals the uninterrupted run's
bit for bit). Ctrl-C, a failed step or an unwritable output stops the loop
(:func:`~fetrack.run.timeloop.time_loop`); the result then holds the steps done and a status
that says where it stopped. A completed run whose results leave the physical bounds is
``suspect``.

``Result.info`` holds the grid (``dt_s``, ``n_steps``, ``steps_done``, ``t_end_s``,
``dt_reason``), ``deck_amplification`` (:mod:`fetrack.run.deck_amplification`, with
``deck.uz`` probes), the system's :meth:`~fetrack.run.system.DynamicSystem.run_info`, the
outputs' entries (frames, peak, picture, checkpoint), ``plausibility`` and
``probe_reference``.
"""

from __future__ import annotations

import time as _time
from typing import Any, TypeVar

import numpy as np

from fetrack.blas import single_threaded_openblas
from fetrack.model.model import Model
from fetrack.run.deck_amplification import deck_amplification
from fetrack.run.envelopes import EnvelopeTracker
from fetrack.run.output import RunOutputs, start_recorder
from fetrack.run.plausibility import PlausibilityMonitor
from fetrack.run.result import Result, RunStatus
from fetrack.run.stress_lines import StressLineTracker
from fetrack.run.system import DynamicSystem, Observation
from fetrack.run.timeloop import time_loop

__all__ = ["run_system"]

S = TypeVar("S")


def _envelopes(model: Model, system: DynamicSystem[Any]) -> EnvelopeTracker | None:
    if not system.tracks_rails:
        return None
    wheels = system.wheels
    pairs = list(zip(wheels.names, wheels.rails, strict=True)) if wheels is not None else None
    return EnvelopeTracker(model, system.self_weight, pairs)


def _plausibility(model: Model, system: DynamicSystem[Any]) -> PlausibilityMonitor:
    wheels = system.wheels
    if wheels is None:
        return PlausibilityMonitor(model, reference=system.self_weight)
    return PlausibilityMonitor(
        model, wheels.static_loads, wheels.names, reference=system.self_weight
    )


def run_system(
    model: Model,
    system: DynamicSystem[S],
    progress: bool = False,
    outputs: RunOutputs | None = None,
    start: float | None = None,
) -> Result:
    """Step ``system`` over its time grid, recording what the case asks for.

    Parameters
    ----------
    model
        The model the system was built from.
    system
        The system of the model's partition (:mod:`fetrack.run.partition`); closed on return.
    progress
        Show a progress bar with the remaining time (tqdm).
    outputs
        VTK frames, ``deformed.png`` and checkpoints; ``None``, or a system whose
        ``checkpoint_kind`` is ``None``: nothing is written.
    start
        ``time.perf_counter()`` when the run began (its set-up included), for the result's
        ``wall_time``; default: now.

    Returns
    -------
    Result
        ``time`` ``(n + 1,)`` s and ``probes`` ``(n + 1, n_probes)`` for the ``n`` steps done.
    """
    start = _time.perf_counter() if start is None else start
    grid = system.grid
    envelopes = _envelopes(model, system)
    stress_lines = (
        StressLineTracker(model, getattr(system, "soil_self_weight", None))
        if model.case.stress_lines
        else None
    )
    plausibility = _plausibility(model, system)
    wheel_rails = system.wheels.rails if system.wheels is not None else None
    times = np.empty(grid.n_steps + 1)
    values = np.empty((grid.n_steps + 1, len(system.probe_names)))

    def record(i: int, observed: Observation) -> None:
        times[i] = observed.time
        values[i] = observed.probes
        if envelopes is not None:
            fields = observed.fields
            if observed.wheel_x is None:
                envelopes.update(fields.track_u, fields.track_v, a=fields.track_a)
            else:
                envelopes.update(
                    fields.track_u,
                    fields.track_v,
                    wheel_x=observed.wheel_x,
                    wheel_force=observed.wheel_force,
                    wheel_rails=wheel_rails,
                    a=fields.track_a,
                    wheel_compression=observed.wheel_compression,
                )
        if stress_lines is not None and observed.fields.soil_u is not None:
            stress_lines.update(observed.fields.soil_u)
        plausibility.update(
            i,
            observed.fields,
            wheel_force=observed.wheel_force,
            wheel_x=observed.wheel_x,
            last=i == grid.n_steps,
        )

    state = system.initial_state()
    record(0, system.observe(state, 0, 0.0))
    records: dict[str, Any] = {
        "time": times,
        "probes": values,
        **system.records(),
        "envelopes": envelopes,
        "plausibility": plausibility,
        "stress_lines": stress_lines,
    }
    kind = system.checkpoint_kind
    recorder, current, first = start_recorder(
        model,
        outputs if kind is not None else None,
        grid,
        system.fields,
        kind or "",
        state,
        records,
        system.self_weight,
    )

    def advance(i: int) -> None:
        t = i * grid.dt
        new = system.step(current[0], i, t)
        record(i, system.observe(new, i, t))
        if recorder is not None:
            recorder.step(i, new, records)
        current[0] = new  # last: an interrupt before it leaves the last recorded step

    try:
        # the steps' BLAS calls are small: OpenBLAS's thread wake-ups cost more than they
        # save (fetrack.blas)
        with single_threaded_openblas():
            outcome = time_loop(
                grid.n_steps, grid.dt, advance, model.case.name if progress else None, first=first
            )
    finally:
        system.close()
    done = outcome.steps_done
    info: dict[str, Any] = {
        "dt_s": grid.dt,
        "n_steps": grid.n_steps,
        "steps_done": done,
        "t_end_s": grid.t_end,
        "dt_reason": grid.reason,
        **system.run_info(done),
    }
    if recorder is not None:
        info.update(recorder.finish(outcome, current[0], records))
    info["plausibility"] = plausibility.summary()
    amplification = deck_amplification(
        model,
        times[: done + 1],
        values[: done + 1],
        system.probe_names,
        system.probe_zero.self_weight,
    )
    if amplification:
        info["deck_amplification"] = amplification
    info["probe_reference"] = system.probe_zero.summary(model.case, grid.t_end)
    status, message = outcome.status, outcome.message
    if status is RunStatus.COMPLETED and plausibility.suspect:
        status, message = RunStatus.SUSPECT, plausibility.message()
    return Result(
        case=model.case,
        analysis="dynamic",
        n_dofs=model.n_dofs,
        time=times[: done + 1],
        probe_names=system.probe_names,
        probe_units=system.probe_units,
        probes=system.probe_zero.apply(values[: done + 1]),
        envelopes=envelopes.envelopes() if envelopes is not None else (),
        stress_lines=stress_lines.envelopes() if stress_lines is not None else (),
        wall_time=_time.perf_counter() - start,
        status=status,
        message=message,
        info=info,
    )
