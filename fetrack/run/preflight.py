"""Checks of a built model that a run would otherwise make only when it starts.

``fetrack check`` and ``fetrack run`` (before the analysis) call :func:`check_model`, so that
a probe or an envelope that cannot be read from the model (a ``sleeper.uz`` probe over a rigid
base, a soil probe outside the mesh, an ``interface.force`` probe where the track does not
stand on the substructure, a stress line in a layer the mesh lacks or below its bottom) is
refused by both, with the same message, before the run.
"""

from __future__ import annotations

from fetrack.case import VEHICLE_QUANTITIES, AnalysisType
from fetrack.model.model import Model

__all__ = ["check_model"]


def check_model(model: Model) -> None:
    """Build the readers of every probe and envelope, as the run does, and drop them.

    Raises
    ------
    fetrack.errors.CaseError
        Naming the probe or envelope and why the model cannot give it.
    """
    case = model.case
    if case.stress_lines:
        from fetrack.run.stress_lines import StressLineTracker

        StressLineTracker(model)  # the layer, depth and x range of every line
    if model.soil is not None:
        # locate every soil load and probe in the block or mesh
        model.soil.load_points  # noqa: B018
        model.soil.probe_points  # noqa: B018
        return
    from fetrack.run.analysis import EnvelopeTracker, mode_count
    from fetrack.run.probes import make_probes

    state_probes: set[str] = set()
    if model.coupled is not None:
        from fetrack.run.coupled import coupled_readers

        state_probes = set(coupled_readers(model))
    track_probes = tuple(
        p
        for p in case.probes
        if p.quantity not in VEHICLE_QUANTITIES and p.name not in state_probes
    )
    make_probes(model, track_probes)
    EnvelopeTracker(model)
    if case.analysis.type is AnalysisType.MODAL and model.coupled is None:
        mode_count(model)
