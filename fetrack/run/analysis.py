"""Static, modal and dynamic analyses of a model, producing a :class:`~fetrack.run.result.Result`.

:func:`simulate` runs the analysis the case asks for with the analyses registered for the
model's partition (:mod:`fetrack.run.partition`). A dynamic run builds the partition's system
at its initial state (the static equilibrium under the loads at t = 0 and gravity, if asked)
and the driver (:func:`fetrack.run.dynamic.run_system`) steps it: probes are read at every
step; Ctrl-C, a NaN or a failed solve stops the loop and returns what was computed so far
with a status that says where it stopped.
"""

from __future__ import annotations

import time as _time

from fetrack.case import AnalysisType
from fetrack.model.model import Model
from fetrack.run.dynamic import run_system
from fetrack.run.envelopes import EnvelopeTracker
from fetrack.run.output import RunOutputs
from fetrack.run.partition import analyses
from fetrack.run.result import Result
from fetrack.run.static import (
    modal_frequencies,
    mode_count,
    mode_directions,
    run_modal,
    run_static,
)
from fetrack.run.time_grid import time_grid

__all__ = [
    "EnvelopeTracker",
    "modal_frequencies",
    "mode_count",
    "mode_directions",
    "run_dynamic",
    "run_modal",
    "run_static",
    "simulate",
    "time_grid",
]


def run_dynamic(model: Model, progress: bool = False, outputs: RunOutputs | None = None) -> Result:
    """Integrate the model in time with the scheme of its partition.

    Parameters
    ----------
    model
        The assembled model.
    progress
        Show a progress bar with the remaining time (tqdm).
    outputs
        VTK frames, ``deformed.png`` and checkpoints (:mod:`fetrack.run.output`; runs with a
        track); with ``outputs.resume`` the run continues from its checkpoint.
    """
    start = _time.perf_counter()
    _refuse_curved_vehicle(model)
    system = analyses(model).dynamic(model)
    return run_system(model, system, progress, outputs, start)


def simulate(model: Model, progress: bool = False, outputs: RunOutputs | None = None) -> Result:
    """Run the analysis the case asks for.

    ``outputs`` (dynamic runs of a track, alone or on the substructure): VTK frames,
    ``deformed.png`` and checkpoints, see :mod:`fetrack.run.output`.

    Raises
    ------
    NotImplementedError
        A modal analysis of a partition that has none (the soil, a track on the
        substructure); a vehicle on a curve of ``[[alignment]]``.
    """
    _refuse_curved_vehicle(model)
    kind = model.case.analysis.type
    if kind == AnalysisType.DYNAMIC:
        return run_dynamic(model, progress=progress, outputs=outputs)
    entry = analyses(model)
    if kind == AnalysisType.STATIC:
        return entry.static(model)
    if entry.modal is None:
        raise NotImplementedError(f"modal analysis of {entry.description}")
    return entry.modal(model)


def _refuse_curved_vehicle(model: Model) -> None:
    """A vehicle does not take the curves yet; a track without one is modelled straight
    (``fetrack.case.alignment``), where the curve changes nothing."""
    vehicle = model.case.vehicle
    if model.case.alignment and vehicle is not None and not vehicle.lateral:
        raise NotImplementedError(
            "[[alignment]] with a [vehicle]: the vertical vehicle models carry no centrifugal "
            "and cant forces; set vehicle.lateral = true for the 35-DOF lateral car on the "
            "curve (issue #18, docs/seed-002.md), or remove [[alignment]] to run the vertical "
            "vehicle on straight track"
        )
