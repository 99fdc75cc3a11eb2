"""Case parts ``[[stress_lines]]`` (stresses along the track at a depth in a named layer) and
``[[wheel_loads]]`` (the wheel load at named points).

Each line samples the substructure's hex8 stresses in one material (a layer of the
segments or ``[substructure]``, or a physical group of ``substructure.mesh``) at ``depth``
below that material's top surface, at ``x`` from ``x_min`` to ``x_max`` every ``spacing`` on
the lateral line ``y`` (:mod:`fetrack.model.stress_lines` says how the stress is read). The
run records per point the extremes over the run of σ_zz and of the principal stresses
σ₁ ≥ σ₂ ≥ σ₃ (tension positive, measured from the self-weight state like the envelopes), and
with ``allowable`` checks the largest compression (``bound = "compression"``: max of −σ_zz)
or tension (``"tension"``: max of σ_zz) against it.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from fetrack.case.base import CaseModel, FiniteFloat, NonNegativeFloat, PositiveFloat


class StressBound(StrEnum):
    """Which vertical stress an allowable bounds."""

    COMPRESSION = "compression"  # the largest −σ_zz
    TENSION = "tension"  # the largest σ_zz


class StressLine(CaseModel):
    """``[[stress_lines]]``: see the module docstring. Lengths in m, stresses in Pa."""

    layer: Annotated[str, Field(min_length=1)]
    depth: NonNegativeFloat
    name: str | None = None
    y: FiniteFloat = 0.0
    x_min: FiniteFloat | None = None
    x_max: FiniteFloat | None = None
    spacing: PositiveFloat | None = None
    allowable: PositiveFloat | None = None
    bound: StressBound = StressBound.COMPRESSION
    source: str = ""

    @model_validator(mode="after")
    def _range(self) -> Self:
        if self.x_min is not None and self.x_max is not None and self.x_max < self.x_min:
            raise ValueError(f"x_max = {self.x_max} m is below x_min = {self.x_min} m")
        return self

    @property
    def label(self) -> str:
        """The line's name (default ``<layer>@<depth>m``)."""
        return self.name if self.name else f"{self.layer}@{self.depth:g}m"


class WheelLoadPoint(CaseModel):
    """``[[wheel_loads]]``: the wheel load at a named position along the track, read from
    the ``wheel.force`` envelope of ``rail`` (which the case must ask for) at the rail node
    nearest ``x``; ``static`` (N, optional) the reference static wheel load of the changes
    (default each wheel's static load in the model)."""

    name: Annotated[str, Field(min_length=1)]
    x: FiniteFloat
    rail: Literal["left", "right"] = "left"
    static: PositiveFloat | None = None
