"""Case part ``[segments.bridge]``: simply supported girders on bearings on piers (issue 14).

A ``layered`` segment with a ``[segments.bridge]`` table is a run of equal simply supported
girders filling the segment: girder ``i`` spans ``[x0 + g/2 + i (L + g), ... + L]`` (``L`` the
girder length, ``g`` the gap between neighbouring girder ends), so ``x1 − x0`` must be a whole
number of ``L + g``. Its supports are numbered ``0 … n`` along x (``0`` at ``x0``, ``n`` at
``x1``; the end ones are the abutments): support ``i`` carries the end of girder ``i − 1`` and
the start of girder ``i`` on separate bearings. Each girder end bears on its bearings
(vertical spring–dashpot, horizontal spring) at ``(L − span)/2`` from the end, the bearings on
the support (rigid, or a spring–dashpot with an optional mass). A settlement ``d`` of a support
is a static offset of the base of the springs beneath it (seed 003 eq. 11,
``F = C ż + K (z − (−d))`` with z up): the girder ends (rigid support) or the pier top (pier
spring) feel the constant force ``−K d`` in the static state and throughout the dynamic run.

``precamber`` (default true): the girders are cambered for their permanent load, as the
bridge precamber ``z(x)`` of seed 003 eq. 10, so that the track is laid flat on the girders
deflected under their own weight and the track's; false lays it on the undeflected girders.

``share`` is the fraction of the girder, its bearings and its supports carried by the model:
1 for the whole deck, 0.25 for one rail of a double-track girder (the seed's vertical
half-model of one track).
"""

from __future__ import annotations

from itertools import pairwise
from typing import Annotated, Self

import numpy as np
from pydantic import Field, model_validator

from fetrack.case.base import CaseModel, FiniteFloat, NonNegativeFloat, PositiveFloat
from fetrack.case.stack import LayeredTrack, check_layers

__all__ = [
    "Bearing",
    "Bridge",
    "Girder",
    "Pier",
    "PierSettlement",
    "check_bridge",
    "girder_spans",
    "piecewise_linear",
]


class Girder(CaseModel):
    """``[segments.bridge.girder]``: one simply supported girder (all girders are equal).

    ``length`` is the girder's length and ``span`` the distance between its bearings (default
    ``length``), m; ``area`` m², ``second_moment`` m⁴ (vertical bending), ``mass_per_length``
    kg/m (default ``area × density``: the girder alone, add the deck's permanent equipment here),
    ``material`` gives Young's modulus, the density and (its ``damping``) the Rayleigh damping.
    ``torsion_constant`` (m⁴, St Venant) is needed under a grillage stack
    (``stack.grillage``), where the girder twists.
    """

    length: PositiveFloat
    span: PositiveFloat | None = None
    area: PositiveFloat
    second_moment: PositiveFloat
    mass_per_length: PositiveFloat | None = None
    material: str
    torsion_constant: PositiveFloat | None = None

    @property
    def bearing_span(self) -> float:
        """Distance between the girder's bearings, m."""
        return self.length if self.span is None else self.span


class Bearing(CaseModel):
    """``[segments.bridge.bearings]``: the bearings under each girder end.

    ``stiffness`` N/m and ``damping`` N s/m are vertical, per bearing; ``count`` bearings per
    girder end act in parallel. ``horizontal_stiffness`` (N/m per bearing, default
    ``stiffness``; assumed: the seed's model is vertical) holds the girder along x and y.
    ``lateral_spacing`` (m, needed under a grillage stack): the distance across the deck between
    the two lines of bearings of a girder end (the ``count`` bearings split evenly between
    them), so that they hold the girder's twist with ``count k (s/2)²`` per end.
    """

    stiffness: PositiveFloat
    damping: NonNegativeFloat = 0.0
    horizontal_stiffness: PositiveFloat | None = None
    count: Annotated[int, Field(ge=1, le=8)] = 1
    lateral_spacing: PositiveFloat | None = None


class Pier(CaseModel):
    """``[segments.bridge.piers]``: the supports under the bearings (abutments included).

    Without ``stiffness`` a support is rigid. With it, a spring–dashpot (N/m, N s/m, vertical;
    horizontally a spring of the same stiffness, assumed) joins the support's top node, where
    the bearings of both girder ends stand, to the ground; ``mass`` (kg) sits at the top node.
    """

    stiffness: PositiveFloat | None = None
    damping: NonNegativeFloat = 0.0
    mass: NonNegativeFloat = 0.0


def piecewise_linear(
    times: tuple[float, ...], values: tuple[float, ...], t: float
) -> tuple[float, float]:
    """The value and the rate (per s) at ``t`` (s) of the piecewise linear law through
    ``(times, values)`` (strictly increasing times), held constant outside them.

    At a knot the rate is the mean of the two neighbouring slopes (a step at a step time of a
    time integrator is sampled at its middle)."""
    value = float(np.interp(t, times, values))
    rows = pairwise(zip(times, values, strict=True))
    slopes = [0.0, *((b - a) / (tb - ta) for (ta, a), (tb, b) in rows), 0.0]
    k = int(np.searchsorted(times, t, side="right"))  # slope k lies between knots k-1 and k
    at_knot = k > 0 and abs(t - times[k - 1]) <= 1e-12 * max(1.0, abs(t))
    rate = 0.5 * (slopes[k - 1] + slopes[k]) if at_knot else slopes[k]
    return value, rate


class PierSettlement(CaseModel):
    """``[[segments.bridge.settlements]]``: the settlement of one support, m (down positive).

    ``value``: a static offset (m). ``history``: ``[[t, d], ...]`` (s, m), at least two rows of
    strictly increasing times, piecewise linear, held at its end values outside them. One of
    the two is required.
    """

    pier: Annotated[int, Field(ge=0)]
    value: FiniteFloat | None = None
    history: tuple[tuple[FiniteFloat, FiniteFloat], ...] | None = None

    @model_validator(mode="after")
    def _one_law(self) -> Self:
        if (self.value is None) == (self.history is None):
            raise ValueError(
                "give value (m, a static offset) or history ([[t (s), d (m)], ...]), "
                "exactly one of them"
            )
        if self.history is not None:
            times = [row[0] for row in self.history]
            if len(times) < 2:
                raise ValueError(
                    f"history = {[list(r) for r in self.history]} needs at least two rows "
                    "[t (s), d (m)]"
                )
            for i, (a, b) in enumerate(pairwise(times)):
                if b <= a:
                    raise ValueError(
                        f"history times must be strictly increasing: history[{i + 1}][0] = "
                        f"{b} s is not after history[{i}][0] = {a} s"
                    )
        return self

    def at(self, t: float) -> tuple[float, float]:
        """The settlement (m, down positive) and its rate (m/s) at ``t`` (s)."""
        if self.history is None:
            assert self.value is not None  # _one_law
            return self.value, 0.0
        times = tuple(r[0] for r in self.history)
        return piecewise_linear(times, tuple(r[1] for r in self.history), t)

    @property
    def initial(self) -> float:
        """The settlement of the static states, ``d(0)``, m."""
        return self.at(0.0)[0]

    @property
    def moves(self) -> bool:
        """Whether the settlement changes in time (a ``history`` that is not constant)."""
        return self.history is not None and len({r[1] for r in self.history}) > 1

    @property
    def nonzero(self) -> bool:
        """Whether the support settles at any time."""
        if self.history is None:
            return self.value != 0.0
        return any(r[1] != 0.0 for r in self.history)


class Bridge(CaseModel):
    """``[segments.bridge]``: girders, bearings, supports and their settlements."""

    girder: Girder
    bearings: Bearing
    gap: NonNegativeFloat = 0.1
    piers: Pier = Pier()
    settlements: tuple[PierSettlement, ...] = ()
    share: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0
    precamber: bool = True


def girder_spans(bridge: Bridge, x0: float, x1: float) -> list[tuple[float, float]]:
    """``[(start, end), ...]`` of the girders of a bridge segment ``[x0, x1]``, m.

    Raises
    ------
    ValueError
        The girders do not fill the segment (``x1 − x0`` is not a whole number of
        ``length + gap``).
    """
    pitch = bridge.girder.length + bridge.gap
    count = round((x1 - x0) / pitch)
    if count < 1 or abs(count * pitch - (x1 - x0)) > 1e-6:
        raise ValueError(
            f"bridge.girder.length = {bridge.girder.length} m with bridge.gap = {bridge.gap} m "
            f"does not fit the segment: its length x1 - x0 = {x1 - x0:g} m must be a whole "
            f"number of girder pitches (length + gap = {pitch:g} m; "
            f"{(x1 - x0) / pitch:.4g} here)"
        )
    first = x0 + 0.5 * bridge.gap
    return [(first + i * pitch, first + i * pitch + bridge.girder.length) for i in range(count)]


def check_bridge(bridge: Bridge, stack: LayeredTrack, x0: float, x1: float) -> None:
    """The bridge fits its segment ``[x0, x1]`` and its stack fits each girder.

    Raises
    ------
    ValueError
        Naming the field: girders that do not fill the segment, a span longer than the girder,
        a settlement of a support that does not exist or given twice, a stack layer longer
        than the girder; under a grillage stack a girder without ``torsion_constant``, bearings
        without ``lateral_spacing`` or pier springs.
    """
    spans = girder_spans(bridge, x0, x1)
    g = bridge.girder
    if g.bearing_span > g.length + 1e-9:
        raise ValueError(
            f"bridge.girder.span = {g.bearing_span} m exceeds bridge.girder.length = {g.length} m"
        )
    n = len(spans)
    seen: set[int] = set()
    for i, s in enumerate(bridge.settlements):
        if s.pier > n:
            raise ValueError(
                f"bridge.settlements[{i}].pier = {s.pier} does not exist: the {n} girders stand "
                f"on supports 0 … {n} (0 at x0 = {x0:g} m, {n} at x1 = {x1:g} m)"
            )
        if s.pier in seen:
            raise ValueError(f"bridge.settlements[{i}].pier = {s.pier} is given twice")
        seen.add(s.pier)
    check_layers(stack, g.length, "the girder (bridge.girder.length)")
    if stack.grillage:
        if g.torsion_constant is None:
            raise ValueError(
                "bridge.girder.torsion_constant (m⁴, > 0) is required under a grillage stack "
                "(stack.grillage = true): the girder twists"
            )
        if bridge.bearings.lateral_spacing is None:
            raise ValueError(
                "bridge.bearings.lateral_spacing (m, > 0) is required under a grillage stack "
                "(stack.grillage = true): the bearings across the deck hold the girder's twist"
            )
        if bridge.piers.stiffness is not None:
            raise ValueError(
                f"bridge.piers.stiffness = {bridge.piers.stiffness} N/m: a grillage stack "
                "(stack.grillage = true) needs rigid supports (leave piers.stiffness out): the "
                "piers' resistance to the twist is not modelled"
            )
