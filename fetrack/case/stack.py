"""Case part ``[segments.stack]``: a slab track as a stack of beam layers (issue 14 item 2).

Under the railpads, from the top down: beam layers (a track slab, a concrete base, ...), each
joined to the layer beneath it by a continuous spring–dashpot layer per metre of track (CA
mortar, the base–deck contact); the bottom layer rests on the segment's elastic bed (or the 3D
substructure through it), or on the girders of a bridge (``[segments.bridge]``,
:mod:`fetrack.case.bridge`). A layer of finite ``length`` is a row of separate pieces with a
``joint`` between them (CRTS I: track slabs of at most 4.962 m with 70 mm joints), laid over
each piece of the layer beneath (on a bridge: on each girder). The layers are beams on the track
axis: two rails bear on the same layer node at their x (the stack's torsion is not modelled),
unless ``grillage`` (:mod:`fetrack.mesh.grillage`): the layers then twist, their spring layers
resist the twist over the upper layer's width, and the rails bear on rigid cross members of
the top layer at their own y, so that a load on one rail twists the slab.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

from fetrack.case.base import CaseModel, NonNegativeFloat, PositiveFloat


class LayerJoint(CaseModel):
    """The spring–dashpot layer under a beam layer, per metre of track.

    ``stiffness`` N/m per m of track (N/m²) and ``damping`` N s/m² act vertically; each node of
    the upper layer gets its tributary length of them. ``horizontal_stiffness`` (N/m², default
    ``stiffness``; assumed: the seed's model is vertical, and the layers need some horizontal
    hold not to be a mechanism; along global axes it does not touch the vertical response).
    """

    stiffness: PositiveFloat
    damping: NonNegativeFloat = 0.0
    horizontal_stiffness: PositiveFloat | None = None


class StackLayer(CaseModel):
    """``[[segments.stack.layers]]``: one beam layer, listed from the top down.

    ``width`` and ``thickness`` (m) give the section (``A = w t``, ``I = w t³/12``, mass
    ``ρ w t`` with the material's density) unless ``second_moment`` (m⁴) is given. ``length``
    (m): the layer is a row of separate pieces with ``joint`` (m) between them, the fewest of
    equal length no longer than ``length`` that cover the piece beneath (:func:`lay_pieces`);
    without it the layer is continuous over the piece beneath it (on a bridge: one per girder).
    ``below`` is the spring layer under this one (to the next layer, to the girder of a bridge,
    or, for the bottom layer off a bridge, to the ground as the segment's bed).
    """

    name: Annotated[str, Field(min_length=1)]
    width: PositiveFloat
    thickness: PositiveFloat
    material: str
    length: PositiveFloat | None = None
    joint: NonNegativeFloat = 0.0
    second_moment: PositiveFloat | None = None
    below: LayerJoint | None = None

    @property
    def area(self) -> float:
        """Section area, m²."""
        return self.width * self.thickness

    @property
    def inertia(self) -> float:
        """Second moment about the horizontal axis (vertical bending), m⁴."""
        if self.second_moment is not None:
            return self.second_moment
        return self.width * self.thickness**3 / 12.0


class LayeredTrack(CaseModel):
    """``[segments.stack]``: the beam layers under the railpads of a ``layered`` segment.

    ``element_length`` (m) is the largest beam element of the layers (and of a bridge's
    girders); every seat, joint, piece end and bearing is a node. ``grillage``: the layers
    twist and the rails bear at their own y (see the module docstring).
    """

    layers: Annotated[tuple[StackLayer, ...], Field(min_length=1)]
    element_length: PositiveFloat = 0.5
    grillage: bool = False


def lay_pieces(
    start: float, end: float, length: float | None, joint: float
) -> list[tuple[float, float]]:
    """The pieces of a layer laid on ``[start, end]`` (m): one piece over all of it when
    ``length`` is ``None``, else the fewest equal pieces no longer than ``length`` that cover
    it with ``joint`` between them (a row of slabs of one type over a girder)."""
    if length is None:
        return [(start, end)]
    room = end - start
    count = max(1, math.ceil((room + joint) / (length + joint) - 1e-9))
    piece = (room - (count - 1) * joint) / count
    return [
        (start + i * (piece + joint), start + i * (piece + joint) + piece) for i in range(count)
    ]


def check_layers(stack: LayeredTrack, room: float, beneath: str) -> None:
    """Every layer of ``stack`` fits on a base piece ``room`` m long (``beneath`` names it in
    the message).

    Raises
    ------
    ValueError
        A layer's ``length`` exceeds the piece beneath it.
    """
    available, what = room, beneath
    for i, layer in reversed(list(enumerate(stack.layers))):
        if layer.length is not None:
            if layer.length > available + 1e-9:
                raise ValueError(
                    f"stack.layers[{i}].length = {layer.length} m is longer than {what}: "
                    f"it must be at most {available:g} m"
                )
            available = layer.length
            what = f"stack.layers[{i}] ('{layer.name}')"
