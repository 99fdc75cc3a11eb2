"""Case parts: analysis settings, materials, rail, railpads, segments, loads, probes, output."""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from fetrack.case.ballast import BallastBlocks
from fetrack.case.base import CaseModel, FiniteFloat, NonNegativeFloat, PositiveFloat, aliased
from fetrack.case.bridge import Bridge, check_bridge
from fetrack.case.fasteners import FailedFasteners
from fetrack.case.stack import LayeredTrack, check_layers


class AnalysisType(StrEnum):
    """What is solved."""

    STATIC = "static"
    DYNAMIC = "dynamic"
    MODAL = "modal"


class SolverName(StrEnum):
    """Sparse direct solver for the implicit system."""

    AUTO = "auto"
    PARDISO = "pardiso"
    SUPERLU = "superlu"


class MassKind(StrEnum):
    """Beam mass matrix."""

    CONSISTENT = "consistent"
    LUMPED = "lumped"


class Plane(StrEnum):
    """Which DOFs of the track are solved."""

    SPATIAL = "3d"  # all six per node
    VERTICAL = "vertical"  # the vertical plane x–z only: uz and ry per node


class MixedStep(StrEnum):
    """How the step of a tension-free track under a vehicle is computed."""

    AUTO = "auto"  # compiled when the model is one it serves (no 3D substructure, a chain)
    COMPILED = "compiled"  # one compiled call per step, banded Cholesky (small models)
    NUMPY = "numpy"  # numpy operations and the sparse direct solver


class StableStepMethod(StrEnum):
    """How a run finds the explicit soil's stability bound (its automatic time step)."""

    ELEMENT = "element"  # element-by-element: guaranteed below the critical step, ~1 s
    POWER = "power"  # power iteration on the assembled system: a few % higher, slower


class InitialState(StrEnum):
    """Start of a dynamic run."""

    STATIC = "static"  # static equilibrium under the loads (and gravity) at t = 0
    REST = "rest"  # u = v = 0


class Newmark(CaseModel):
    """Newmark parameters (average acceleration by default: unconditionally stable, no
    numerical damping)."""

    beta: PositiveFloat = 0.25
    gamma: PositiveFloat = 0.5

    @model_validator(mode="after")
    def _stable(self) -> Self:
        if self.gamma < 0.5:
            raise ValueError(f"gamma = {self.gamma} < 0.5 amplifies the response; use >= 0.5")
        if 2.0 * self.beta < self.gamma:
            raise ValueError(
                f"beta = {self.beta} is not unconditionally stable for gamma = {self.gamma}; "
                f"use beta >= gamma / 2 = {0.5 * self.gamma:g}"
            )
        return self


class Analysis(CaseModel):
    """``[analysis]``: what is solved and how."""

    type: AnalysisType = AnalysisType.STATIC
    gravity: bool = False
    t_end: PositiveFloat | Literal["auto"] | None = None
    dt: PositiveFloat | Literal["auto"] = "auto"
    dt_safety: Annotated[float, Field(gt=0.0, le=1.0)] = 0.8
    stable_step: StableStepMethod = StableStepMethod.ELEMENT
    n_modes: Annotated[int, Field(ge=1, le=500)] = 10
    initial_state: InitialState = InitialState.STATIC
    newmark: Newmark = Newmark()
    solver: SolverName = SolverName.AUTO
    mass: MassKind = MassKind.CONSISTENT
    plane: Plane = Plane.SPATIAL
    mixed_step: MixedStep = MixedStep.AUTO
    #: track on a 3D substructure: the explicit soil's K u + C v on a second thread while the
    #: track system is solved (the same numbers to round-off; a linear soil only)
    soil_overlap: bool = False

    @model_validator(mode="after")
    def _dynamic_needs_end(self) -> Self:
        if self.type is AnalysisType.DYNAMIC and self.t_end is None:
            raise ValueError("a dynamic analysis needs t_end (seconds, or 'auto')")
        return self


class Damping(CaseModel):
    """Rayleigh damping ``C = alpha M + beta K``, given directly or as a ratio at two
    frequencies.

    ``stiffness_proportional = false`` drops the ``beta K`` term and keeps ``alpha M``. In an
    explicit soil layer the ``beta K`` term damps the mesh's highest (unresolved) modes most,
    ``ξ = β ω / 2``, and that is what lowers the stable step (``fetrack check`` shows the
    bound)."""

    alpha: NonNegativeFloat | None = None
    beta: NonNegativeFloat | None = None
    ratio: Annotated[float, Field(ge=0.0, lt=1.0)] | None = None
    f1: PositiveFloat | None = None
    f2: PositiveFloat | None = None
    stiffness_proportional: bool = True

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        direct = self.alpha is not None or self.beta is not None
        by_ratio = self.ratio is not None or self.f1 is not None or self.f2 is not None
        if direct and by_ratio:
            raise ValueError("give either alpha/beta or ratio/f1/f2, not both")
        if by_ratio:
            if self.ratio is None or self.f1 is None or self.f2 is None:
                raise ValueError("ratio, f1 and f2 must all be given")
            if self.f2 <= self.f1:
                raise ValueError(f"f2 = {self.f2} must be above f1 = {self.f1}")
        return self

    def coefficients(self) -> tuple[float, float]:
        """``(alpha, beta)`` in 1/s and s."""
        from fetrack.materials import rayleigh_coefficients

        if self.ratio is not None:
            f1, f2 = self.f1, self.f2
            assert f1 is not None and f2 is not None  # _one_form: ratio comes with f1 and f2
            alpha, beta = rayleigh_coefficients(self.ratio, f1, f2)
        else:
            alpha, beta = self.alpha or 0.0, self.beta or 0.0
        return (alpha, beta if self.stiffness_proportional else 0.0)


class SolidModel(StrEnum):
    """Constitutive model of a solid: ``elastic`` (linear) or ``mohr_coulomb`` (elastic–
    perfectly plastic, explicit soil layers)."""

    ELASTIC = "elastic"
    MOHR_COULOMB = "mohr_coulomb"


class Material(CaseModel):
    """``[[materials]]``: an isotropic solid, linear elastic or Mohr–Coulomb.

    ``cohesion`` (Pa) and ``friction_angle`` (degrees) are the Mohr–Coulomb strength: required
    with ``model = "mohr_coulomb"``, optional with ``elastic`` (a linear run then reports the
    utilisation, mobilised over available shear strength). ``dilatancy_angle`` (degrees,
    ``0 <= ψ <= φ``, default 0) and ``tension_cutoff`` (Pa, default ``c cot φ``: no cut-off
    below the cone's apex) belong to ``mohr_coulomb``; ``k0`` is the at-rest coefficient of the
    initial geostatic stress (default Jaky's ``1 − sin φ``).
    """

    name: Annotated[str, Field(min_length=1)]
    young: PositiveFloat = aliased("young", "E")
    poisson: Annotated[float, Field(ge=0.0, lt=0.5)] = aliased("poisson", "nu")
    density: PositiveFloat = aliased("density", "rho")
    damping: Damping | None = None
    model: SolidModel = SolidModel.ELASTIC
    cohesion: NonNegativeFloat | None = None
    friction_angle: Annotated[float, Field(ge=0.0, lt=90.0)] | None = None
    dilatancy_angle: Annotated[float, Field(ge=0.0, lt=90.0)] | None = None
    tension_cutoff: NonNegativeFloat | None = None
    k0: PositiveFloat | None = None

    @model_validator(mode="after")
    def _strength(self) -> Self:
        where = f"material '{self.name}'"
        if self.model is SolidModel.MOHR_COULOMB:
            missing = [f for f in ("cohesion", "friction_angle") if getattr(self, f) is None]
            if missing:
                raise ValueError(
                    f"{where}: model = 'mohr_coulomb' needs {' and '.join(missing)} "
                    "(cohesion in Pa >= 0, friction_angle in degrees, 0 <= φ < 90)"
                )
        else:
            extra = [f for f in ("dilatancy_angle", "tension_cutoff") if getattr(self, f)]
            if extra:
                raise ValueError(
                    f"{where}: {' and '.join(extra)} apply to model = 'mohr_coulomb' only"
                )
        psi, phi = self.dilatancy_angle, self.friction_angle
        if psi is not None and psi > (phi or 0.0):
            raise ValueError(
                f"{where}: dilatancy_angle = {psi} must be <= friction_angle = {phi} (degrees; "
                "allowed 0 <= ψ <= φ)"
            )
        return self

    @property
    def plastic(self) -> bool:
        """The material is Mohr–Coulomb (not linear elastic)."""
        return self.model is SolidModel.MOHR_COULOMB

    @property
    def at_rest_coefficient(self) -> float | None:
        """``k0``, else Jaky's ``1 − sin φ`` when ``friction_angle`` is given, else ``None``."""
        if self.k0 is not None:
            return self.k0
        if self.friction_angle is None:
            return None
        return 1.0 - math.sin(math.radians(self.friction_angle))


class RailSectionTable(CaseModel):
    """A rail section given by its constants instead of a preset name."""

    young: PositiveFloat = aliased("young", "E")
    area: PositiveFloat = aliased("area", "A")
    second_moment_vertical: PositiveFloat = aliased("second_moment_vertical", "Iy")
    second_moment_lateral: PositiveFloat = aliased("second_moment_lateral", "Iz")
    density: PositiveFloat = aliased("density", "rho")
    poisson: Annotated[float, Field(ge=0.0, lt=0.5)] = aliased("poisson", "nu", default=0.3)
    torsion_constant: NonNegativeFloat = aliased("torsion_constant", "J", default=0.0)


class EndCondition(StrEnum):
    """Support of a rail end: ``free``; ``pinned`` (translations fixed); ``clamped`` (all)."""

    FREE = "free"
    PINNED = "pinned"
    CLAMPED = "clamped"


class RailEnds(CaseModel):
    """End conditions at the start (smallest x) and the end (largest x) of the rails."""

    start: EndCondition = EndCondition.FREE
    end: EndCondition = EndCondition.FREE


class Rail(CaseModel):
    """``[rail]``: the main rails."""

    section: str | RailSectionTable = "UIC60"
    element_length: PositiveFloat = 0.2
    count: Literal[1, 2] = 1
    gauge: PositiveFloat = 1.435
    ends: EndCondition | RailEnds = EndCondition.FREE
    damping: Damping | None = None

    def end_conditions(self) -> RailEnds:
        """The two end conditions as a :class:`RailEnds`."""
        if isinstance(self.ends, RailEnds):
            return self.ends
        return RailEnds(start=self.ends, end=self.ends)


class Railpads(CaseModel):
    """``[railpads]``: one pad per rail seat (spring–dashpot between rail and support).

    ``stiffness``/``damping`` are vertical, per pad. ``stiffness_end`` grades the vertical
    stiffness linearly from ``stiffness`` at the segment start to ``stiffness_end`` at its end.
    Lateral and longitudinal stiffness default to the vertical one (a vertical analysis is
    insensitive to them; they keep the rail from being a mechanism).

    ``rotational_stiffness`` (N m/rad per pad) resists the rail's roll about its own axis
    relative to the sleeper or base (it carries the rail's torsion, seed 002's moments
    ``M_si``); none (default) models no such restraint. A typical value is about
    ``k_z b²/12`` for a pad of vertical stiffness ``k_z`` pressed evenly under a rail foot of
    width ``b`` (0.150 m for 60E1/UIC60): ≈ 1.1e5 N m/rad for 60 MN/m (assumed: a derived
    estimate that ignores the clips' own restraint).
    """

    stiffness: PositiveFloat = aliased("stiffness", "k")
    damping: NonNegativeFloat = aliased("damping", "c", default=0.0)
    stiffness_end: PositiveFloat | None = None
    lateral_stiffness: PositiveFloat | None = None
    longitudinal_stiffness: PositiveFloat | None = None
    rotational_stiffness: NonNegativeFloat | None = None


class SegmentRailpads(Railpads):
    """``segments[i].railpads``: the segment's own pads, completed by the case's ``[railpads]``.

    Every field the table leaves out comes from the case-level ``[railpads]``
    (:meth:`fetrack.case.Case.resolved_segments`), so ``railpads = { k = 60e6 }`` keeps the
    case's damping. ``stiffness_end`` is the exception: a segment that gives its own
    ``stiffness`` also owns the grading of it and inherits no ``stiffness_end``. Without a
    case-level ``[railpads]`` the segment's table must give ``stiffness``.
    """

    # optional here, required in Railpads: a narrower override than mypy allows a subclass,
    # on purpose (completed() fills them in and returns a plain Railpads)
    stiffness: PositiveFloat | None = aliased("stiffness", "k", default=None)  # type: ignore[assignment]
    damping: NonNegativeFloat | None = aliased("damping", "c", default=None)  # type: ignore[assignment]

    def completed(self, case_level: Railpads | None) -> Railpads:
        """The segment's pads with the fields it leaves out taken from ``case_level``.

        Raises
        ------
        ValueError
            Neither the segment nor ``case_level`` gives ``stiffness``.
        """
        own = {name: getattr(self, name) for name in self.model_fields_set}
        own = {name: value for name, value in own.items() if value is not None}
        if case_level is None:
            if "stiffness" not in own:
                raise ValueError(
                    "railpads.stiffness is required (there is no case-level [railpads] to "
                    "inherit it from)"
                )
            return Railpads(**own)
        base = {
            name: getattr(case_level, name)
            for name in case_level.model_fields_set
            if getattr(case_level, name) is not None
        }
        if "stiffness" in own:
            base.pop("stiffness_end", None)  # the grading belongs to the stiffness it grades
        return Railpads(**{**base, **own})


class SegmentType(StrEnum):
    """Track form of a segment."""

    RIGID = "rigid"  # rails on pads on a rigid base (direct fixation)
    SLAB = "slab"  # rails on pads on a concrete slab (beam grid)
    BALLASTED = "ballasted"  # rails on pads on sleepers (beams)
    UNSUPPORTED = "unsupported"  # rails span freely (no seats)
    LAYERED = "layered"  # rails on pads on a stack of beam layers ([segments.stack])


class SupportModel(StrEnum):
    """What lies under a segment's sleepers or slab (:attr:`Segment.support_model`)."""

    BED = "bed"  # an elastic bed, or the 3D substructure
    BALLAST_BLOCKS = "ballast_blocks"  # Zhai's discrete ballast blocks ([segments.ballast])
    BRIDGE = "bridge"  # simply supported girders on bearings and piers ([segments.bridge])


class Sleeper(CaseModel):
    """A sleeper modelled as a beam across the track, under every rail seat."""

    length: PositiveFloat = 2.6
    width: PositiveFloat = 0.25
    height: PositiveFloat = 0.20
    material: str = "sleeper_concrete"
    element_length: PositiveFloat = 0.1


class Slab(CaseModel):
    """A concrete slab modelled as a grillage (beam grid)."""

    width: PositiveFloat
    thickness: PositiveFloat
    material: str = "slab_concrete"
    grid_spacing: PositiveFloat = 0.15
    lateral_spacing: PositiveFloat | None = None
    torsion: bool = True


class Support(CaseModel):
    """Elastic bed under sleepers or a slab when no substructure is modelled.

    ``modulus`` is the bedding modulus (pressure per unit settlement, N/m³) applied over the
    sleeper's or slab's bottom area; ``damping`` the matching viscous coefficient, N s/m³.
    ``horizontal_modulus`` defaults to ``modulus``.
    """

    modulus: PositiveFloat
    damping: NonNegativeFloat = 0.0
    horizontal_modulus: PositiveFloat | None = None


class Integration(StrEnum):
    """Time integration of a substructure layer's elements (docs/design.md §2)."""

    EXPLICIT = "explicit"  # Zhai, with the soil (default)
    IMPLICIT = "implicit"  # Newmark, with the track: a stiff thin layer no longer bounds dt


class Layer(CaseModel):
    """One layer of a segment's substructure stack, from the top down.

    ``integration = "implicit"`` moves the layer's elements into the track's Newmark system
    (e.g. a 10 GPa lean-concrete layer whose thin elements would fix the explicit step);
    ``fetrack check`` prints the stable step with and without that choice.
    """

    material: str
    thickness: PositiveFloat
    integration: Integration = Integration.EXPLICIT


class ApproachSlab(CaseModel):
    """A concrete approach slab (beam grid) under the ballast of a transition segment.

    ``torsion = False`` gives the grid members no torsion constant, as :class:`Slab` does.
    """

    width: PositiveFloat
    thickness: PositiveFloat
    material: str = "slab_concrete"
    torsion: bool = True


class Segment(CaseModel):
    """``[[segments]]``: a stretch of track ``x0 <= x <= x1`` of one form."""

    name: Annotated[str, Field(min_length=1)]
    x0: FiniteFloat
    x1: FiniteFloat
    type: SegmentType
    rail_seat_spacing: PositiveFloat = 0.6
    first_seat: NonNegativeFloat | None = None
    railpads: SegmentRailpads | None = None
    sleeper: Sleeper | None = None
    slab: Slab | None = None
    support: Support | None = None
    ballast: BallastBlocks | None = None
    approach_slab: ApproachSlab | None = None
    layers: tuple[Layer, ...] | None = None
    stack: LayeredTrack | None = None
    bridge: Bridge | None = None
    failed_fasteners: tuple[FailedFasteners, ...] = ()

    @model_validator(mode="after")
    def _layered(self) -> Self:
        layered = self.type is SegmentType.LAYERED
        if layered and self.stack is None:
            raise ValueError("a 'layered' segment needs [segments.stack] (its beam layers)")
        for part in ("stack", "bridge"):
            if getattr(self, part) is not None and not layered:
                raise ValueError(
                    f"{part} is only allowed in a 'layered' segment, not '{self.type}'"
                )
        if self.stack is None:
            return self
        if self.bridge is not None:
            check_bridge(self.bridge, self.stack, self.x0, self.x1)
        else:
            check_layers(self.stack, self.x1 - self.x0, "the segment (x1 - x0)")
        return self

    @model_validator(mode="after")
    def _extent(self) -> Self:
        if self.x1 <= self.x0:
            raise ValueError(f"x1 = {self.x1} must be greater than x0 = {self.x0}")
        if self.first_seat is not None and self.first_seat > self.x1 - self.x0:
            raise ValueError(
                f"first_seat = {self.first_seat} lies beyond the segment length {self.x1 - self.x0}"
            )
        if self.slab is not None and self.type is not SegmentType.SLAB:
            raise ValueError(f"slab is only allowed in a 'slab' segment, not '{self.type}'")
        if self.sleeper is not None and self.type is not SegmentType.BALLASTED:
            raise ValueError(f"sleeper is only allowed in a 'ballasted' segment, not '{self.type}'")
        if self.ballast is not None:
            if self.type is not SegmentType.BALLASTED:
                raise ValueError(
                    f"ballast is only allowed in a 'ballasted' segment, not '{self.type}'"
                )
            for other in ("support", "sleeper"):
                if getattr(self, other) is not None:
                    raise ValueError(
                        f"ballast and {other} exclude each other: with [segments.ballast] the "
                        "sleeper is the rigid mass ballast.sleeper_mass per rail on discrete "
                        "ballast blocks (Zhai's model), not a beam on an elastic bed"
                    )
        return self

    @property
    def support_model(self) -> SupportModel:
        """What carries the seats under the segment's sleepers, slab or layers: ballast blocks
        (``[segments.ballast]``), a bridge (``[segments.bridge]``) or a bed (an elastic bed, or
        the substructure)."""
        if self.bridge is not None:
            return SupportModel.BRIDGE
        return SupportModel.BALLAST_BLOCKS if self.ballast is not None else SupportModel.BED

    @property
    def seat_offset(self) -> float:
        """Distance from ``x0`` to the first rail seat, m (half a spacing by default)."""
        return 0.5 * self.rail_seat_spacing if self.first_seat is None else self.first_seat


class AuxiliaryRails(CaseModel):
    """``[auxiliary_rails]``: extra rails between the main rails over ``x0..x1``."""

    count: Annotated[int, Field(ge=0, le=8)]
    x0: FiniteFloat
    x1: FiniteFloat
    section: str | RailSectionTable = "UIC60"
    lateral_positions: tuple[FiniteFloat, ...]
    railpads: Railpads | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        if self.x1 <= self.x0:
            raise ValueError(f"x1 = {self.x1} must be greater than x0 = {self.x0}")
        if len(self.lateral_positions) != self.count:
            raise ValueError(
                f"lateral_positions has {len(self.lateral_positions)} entries; "
                f"count = {self.count} needs as many"
            )
        return self
