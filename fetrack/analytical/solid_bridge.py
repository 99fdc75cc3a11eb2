"""A 3D solid model of a settled slab-track bridge: the reference of seed 003's ANSYS cross-check.

A separately written static linear-elastic model (it shares no code with :mod:`fetrack.mesh`
or :mod:`fetrack.model`; only the hexahedron's element matrices come from
:mod:`fetrack.elements.hex8`) of a run of simply supported girders carrying a CRTS I slab track,
the middle support settled, under self-weight — seed 003 §2.2 (1): rails as beams, the rest as
hexahedra. Built from the track axis outwards as the half ``y ≥ 0`` of a structure symmetric
about the rail's vertical plane (``u_y = 0`` on ``y = 0``; the rail, its weight and its pads are
halved, and the forces reported are the whole rail's):

- each girder a solid doubly symmetric I-section (:func:`i_section`: the given depth, flanges
  of the concrete base's width, flange and web thicknesses solved so that the area and second
  moment equal the given ones), on a line bearing across its bottom face at each bearing
  position (the vertical stiffness spread over the face's nodes by tributary width; the
  start bearing also holds the girder along x, the end bearing slides, as the fixed and movable
  bearings of a simply supported girder); a settled support lowers the base of its bearings;
- the concrete base as a solid block on each girder, joined to the girder's top face by
  zero-length springs (a given stiffness per metre of track, spread over the base's width,
  the same along x, y and z);
- the CA mortar and the track slabs as solids, the mortar bonded to the base (shared nodes)
  and to the slab, under each slab only; the slabs in equal pieces of at most the slab length
  with the joint between them, on each girder;
- the rail as Euler–Bernoulli (Hermite) beams with a node at each seat, its vertical pads tied
  to the slab's top edge on ``y = 0`` (linear interpolation between its nodes; a seat in a joint
  bears on the nearest slab end), pinned or free at the two ends of the bridge;
- the girders cambered for their permanent load (:class:`Camber`): a rest offset of the
  base–girder springs (a self-equilibrated force pair per spring), by default such that the
  track is level under the weight on unsettled supports.

The body loads are the elements' lumped (``ρ ∫ N_a dV``, exact for a uniform gravity field)
nodal weights; :attr:`SolidBridgeResult.weight` is the weight counted from the geometry.
Solved by a sparse LU factorisation (``scipy.sparse.linalg.factorized``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import brentq
from scipy.sparse.linalg import factorized, spsolve

from fetrack.analytical._checks import positive
from fetrack.analytical._solid_blocks import (
    BlockBuilder,
    assemble_hexahedra,
    grid_lines,
    split_lines,
    spring_matrix,
    tributary,
)
from fetrack.materials import GRAVITY

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "Camber",
    "ISection",
    "Solid",
    "SolidBridge",
    "SolidBridgeResult",
    "SolidMesh",
    "i_section",
    "solve_solid_bridge",
]


class Camber(Enum):
    """How the girders are cambered for their permanent load (the ``z(x)`` of seed 003 eq. 10).

    ``IN_PLACE``: so that the track is level in the whole structure under its weight on the
    unsettled supports (the base's underside at rest; the rest offsets of the base–girder
    springs found by repeated solves, each subtracting the base's remaining displacement).
    ``GIRDER``: by the deflection of each girder alone on its bearings under its weight and the
    track's as a uniform load (the rule of fetrack's beam model). ``NONE``: not cambered.
    """

    IN_PLACE = "in_place"
    GIRDER = "girder"
    NONE = "none"


CAMBER_ITERATIONS = 20
"""Most solves that level the track for :attr:`Camber.IN_PLACE`."""

CAMBER_TOLERANCE = 1e-5
"""The base's largest vertical displacement under the unsettled permanent load, relative to the
largest camber, at which the track counts as level."""


@dataclass(frozen=True)
class Solid:
    """An isotropic linear-elastic material: ``young`` Pa, ``poisson``, ``density`` kg/m³."""

    young: float
    poisson: float
    density: float


@dataclass(frozen=True)
class ISection:
    """A doubly symmetric I-section, m: ``depth``, flange ``width`` and ``flange`` thickness,
    ``web`` thickness."""

    depth: float
    width: float
    flange: float
    web: float

    @property
    def area(self) -> float:
        """Cross-section area, m²."""
        return 2.0 * self.width * self.flange + self.web * (self.depth - 2.0 * self.flange)

    @property
    def second_moment(self) -> float:
        """Second moment about the horizontal centroidal axis, m⁴."""
        inner = self.depth - 2.0 * self.flange
        return (self.width * self.depth**3 - (self.width - self.web) * inner**3) / 12.0


def i_section(area: float, second_moment: float, depth: float, width: float) -> ISection:
    """The doubly symmetric I-section of ``depth`` and flange ``width`` (m) whose area (m²) and
    second moment (m⁴) are the given ones.

    For a flange thickness ``t`` the web thickness follows from the area; ``t`` is the root of
    the second-moment equation.

    Raises
    ------
    ValueError
        No such section (the area and second moment are out of reach of the depth and width).
    """
    for name, value in (
        ("area", area),
        ("second_moment", second_moment),
        ("depth", depth),
        ("width", width),
    ):
        positive(name, value)

    def web(t: float) -> float:
        return (area - 2.0 * width * t) / (depth - 2.0 * t)

    def residual(t: float) -> float:
        return ISection(depth, width, t, web(t)).second_moment - second_moment

    t_max = min(0.5 * area / width, 0.5 * depth) * (1.0 - 1e-9)
    lo, hi = 1e-6 * depth, t_max
    if residual(lo) * residual(hi) > 0.0:
        raise ValueError(
            f"no I-section of depth {depth} m and flange width {width} m has area {area} m² "
            f"and second moment {second_moment} m⁴"
        )
    t = float(brentq(residual, lo, hi, xtol=1e-14))
    section = ISection(depth, width, t, web(t))
    if not 0.0 < section.web <= width:
        raise ValueError(f"the I-section's web ({section.web:.4g} m) is not within its flanges")
    return section


@dataclass(frozen=True)
class SolidBridge:
    """The bridge: girders, bearings, the slab track on them and the settled support.

    Girder ``i`` spans ``[gap/2 + i (L + gap), … + L]`` (``L = girder_length``), its bearings
    ``(L − bearing_span)/2`` in from its ends; supports ``0 … n_girders`` (0 and
    ``n_girders`` at the bridge's ends ``0`` and ``n_girders (L + gap)``). Stiffnesses are the
    whole modelled structure's (one rail's share of a wider deck is the caller's choice):
    ``bearing`` N/m vertical per girder end (and along x at the fixed end), ``contact`` the
    base–girder contact per metre of track (N/m², spread over the base's width), ``pad`` N/m;
    ``rail_bending`` N m², ``rail_mass`` kg/m; lengths in m; ``settlement`` m, down positive.
    ``contact_horizontal`` (N/m², default ``contact``) is the contact's stiffness along x and y:
    stiff, the base acts compositely with the girder.
    """

    n_girders: int
    girder_length: float
    bearing_span: float
    gap: float
    girder_area: float
    girder_inertia: float
    girder_depth: float
    girder: Solid
    base_width: float
    base_thickness: float
    base: Solid
    mortar_thickness: float
    mortar: Solid
    slab_width: float
    slab_thickness: float
    slab_length: float
    slab_joint: float
    slab: Solid
    contact: float
    bearing: float
    rail_bending: float
    rail_mass: float
    seat_spacing: float
    pad: float
    settled_support: int
    settlement: float
    contact_horizontal: float | None = None
    rail_pinned: bool = True
    camber: Camber = Camber.IN_PLACE

    @property
    def length(self) -> float:
        """The bridge's length, m."""
        return self.n_girders * (self.girder_length + self.gap)

    def girder_x(self, i: int) -> tuple[float, float]:
        """Start and end of girder ``i``, m."""
        a = 0.5 * self.gap + i * (self.girder_length + self.gap)
        return a, a + self.girder_length

    def slabs(self, i: int) -> list[tuple[float, float]]:
        """The slab pieces on girder ``i``: the fewest equal pieces no longer than
        ``slab_length`` with ``slab_joint`` between them covering the girder, m."""
        a, b = self.girder_x(i)
        count = math.ceil((b - a + self.slab_joint) / (self.slab_length + self.slab_joint) - 1e-9)
        piece = (b - a - (count - 1) * self.slab_joint) / count
        step = piece + self.slab_joint
        return [(a + k * step, a + k * step + piece) for k in range(count)]

    def seats(self) -> FloatArray:
        """Rail seats, half a spacing from the start and then every ``seat_spacing``, m."""
        n = math.floor(self.length / self.seat_spacing - 0.5 + 1e-9) + 1
        return np.asarray(0.5 * self.seat_spacing + self.seat_spacing * np.arange(n), np.float64)

    def weight(self) -> float:
        """The structure's weight counted from its dimensions and densities, N."""
        slab_length = sum(q - p for i in range(self.n_girders) for p, q in self.slabs(i))
        mortar = self.mortar.density * self.slab_width * self.mortar_thickness * slab_length
        slab = self.slab.density * self.slab_width * self.slab_thickness * slab_length
        per_girder = (
            self.girder.density * self.girder_area
            + self.base.density * self.base_width * self.base_thickness
        ) * self.girder_length
        return GRAVITY * (
            self.rail_mass * self.length + mortar + slab + self.n_girders * per_girder
        )


@dataclass(frozen=True)
class SolidMesh:
    """Mesh density: ``dx`` the largest element length along x (m); ``web`` the cells through
    the girder web's depth; ``refine`` the cells per interval across (y: web, slab edge, base
    edge) and through each of the flanges, base, mortar and slab."""

    dx: float = 0.625
    web: int = 4
    refine: int = 1


@dataclass(frozen=True)
class SolidBridgeResult:
    """The static state under self-weight on the settled support.

    ``seat_x`` ``(n,)`` seats (m), ``rail_uz`` ``(n,)`` the rail's vertical displacement at
    them (m, up positive), ``pad_force`` ``(n,)`` the pad forces (N, compression positive, the
    whole rail's); ``support_reaction`` ``(n_girders + 1,)`` the upward force of each support's
    bearings on the girders and ``rail_end_reaction`` ``(2,)`` that of the rail's end supports
    (N, the whole structure's); ``weight`` its weight counted by hand (N); ``dofs`` the size of
    the solved system; ``section`` the girders' I-section.
    """

    seat_x: FloatArray
    rail_uz: FloatArray
    pad_force: FloatArray
    support_reaction: FloatArray
    rail_end_reaction: FloatArray
    weight: float
    dofs: int
    section: ISection


@dataclass(frozen=True)
class _Girder:
    """One girder's nodes: its x grid, ``top`` ``(nx, ny)`` top-face nodes, ``base``
    ``(nx, ny)`` the base's bottom nodes over them, ``bearings`` ``(2, ny)`` the bottom-face
    nodes at its two bearings, ``slab_top`` each slab's x grid and top nodes on ``y = 0``."""

    xs: FloatArray
    top: IntArray
    base: IntArray
    bearings: IntArray
    slab_top: list[tuple[FloatArray, IntArray]]


@dataclass(frozen=True)
class _Mesh:
    """The solids: node ``coords`` ``(n, 3)``, ``cells`` ``(m, 8)``, ``material`` ``(m,)``
    (0 girder, 1 base, 2 mortar, 3 slab), the ``ys`` grid across and the girders."""

    coords: FloatArray
    cells: IntArray
    material: IntArray
    ys: FloatArray
    girders: list[_Girder]
    section: ISection


def _mesh(b: SolidBridge, mesh: SolidMesh) -> _Mesh:
    """The hexahedra of the girders, bases, mortar and slabs (half the width, ``y ≥ 0``)."""
    sec = i_section(b.girder_area, b.girder_inertia, b.girder_depth, b.base_width)
    if not 0.5 * sec.web < 0.5 * b.slab_width < 0.5 * b.base_width:
        raise ValueError(
            f"the girder's web ({sec.web:.4g} m), the slab ({b.slab_width} m) and the base "
            f"({b.base_width} m) must be ever wider"
        )
    r = mesh.refine
    ys = split_lines([0.0, 0.5 * sec.web, 0.5 * b.slab_width, 0.5 * b.base_width], [r, r, r])
    ny_slab = 2 * r + 1
    z_girder = split_lines(
        [-sec.depth, -sec.depth + sec.flange, -sec.flange, 0.0], [r, mesh.web, r]
    )
    yc = 0.5 * (ys[:-1] + ys[1:])
    zc = 0.5 * (z_girder[:-1] + z_girder[1:])
    flange = (zc < -sec.depth + sec.flange) | (zc > -sec.flange)
    girder_inside = flange[None, :] | (yc[:, None] < 0.5 * sec.web)
    z_base = split_lines([0.0, b.base_thickness], [r])
    top = b.base_thickness + b.mortar_thickness
    z_slab = split_lines([b.base_thickness, top, top + b.slab_thickness], [r, r])
    # the slab block's lowest r cells are the mortar (material 2), the rest the slab (3)
    layers = np.broadcast_to(np.where(np.arange(2 * r) < r, 2, 3), (ny_slab - 1, 2 * r))
    build = BlockBuilder()
    inset = 0.5 * (b.girder_length - b.bearing_span)
    girders: list[_Girder] = []
    for i in range(b.n_girders):
        x0, x1 = b.girder_x(i)
        pieces = b.slabs(i)
        xs = grid_lines([x0, x1, x0 + inset, x1 - inset, *[e for p in pieces for e in p]], mesh.dx)
        g = build.block(xs, ys, z_girder, girder_inside, np.zeros(girder_inside.shape, np.int64))
        full = np.ones((ys.size - 1, r), dtype=bool)
        base = build.block(xs, ys, z_base, full, np.ones(full.shape, np.int64))
        slab_top = []
        for p, q in pieces:
            ix = np.flatnonzero((xs >= p - 1e-9) & (xs <= q + 1e-9))
            given = np.full((ix.size, ny_slab, z_slab.size), -1, dtype=np.int64)
            given[:, :, 0] = base[ix][:, :ny_slab, -1]  # the mortar is bonded to the base
            inside = np.ones((ny_slab - 1, 2 * r), dtype=bool)
            ids = build.block(xs[ix], ys[:ny_slab], z_slab, inside, layers, given)
            slab_top.append((xs[ix], ids[:, 0, -1]))
        ib = [int(np.argmin(np.abs(xs - (x0 + inset)))), int(np.argmin(np.abs(xs - (x1 - inset))))]
        girders.append(_Girder(xs, g[:, :, -1], base[:, :, 0], g[ib, :, 0], slab_top))
    return _Mesh(
        build.coords(),
        np.concatenate(build.cells),
        np.array(build.material, dtype=np.int64),
        ys,
        girders,
        sec,
    )


@dataclass(frozen=True)
class _Bearings:
    """The bearings' vertical DOFs ``dof``, stiffness ``k``, support ``support`` and
    settlement ``drop`` (m), each ``(p,)``; their matrix ``(n, n)`` (the horizontal springs at
    the fixed ends included) and the settlement's load ``(n,)``, N."""

    dof: IntArray
    k: FloatArray
    support: IntArray
    drop: FloatArray
    matrix: sp.csr_matrix
    load: FloatArray


def _bearings(b: SolidBridge, m: _Mesh, n: int) -> _Bearings:
    """Line bearings across each girder's bottom face, the settled support's lowered."""
    kv = b.bearing * tributary(m.ys) / b.base_width  # the half face: half the stiffness
    dof = np.concatenate([3 * g.bearings[end] + 2 for g in m.girders for end in range(2)])
    support = np.concatenate(
        [np.full(m.ys.size, i + end) for i in range(b.n_girders) for end in range(2)]
    )
    k = np.tile(kv, 2 * b.n_girders)
    fixed = np.concatenate([3 * g.bearings[0] for g in m.girders])  # x at the fixed bearing
    matrix = spring_matrix(n, dof, np.full(dof.size, -1), k) + spring_matrix(
        n, fixed, np.full(fixed.size, -1), np.tile(kv, b.n_girders)
    )
    drop = np.where(support == b.settled_support, b.settlement, 0.0)
    load = np.zeros(n)
    np.add.at(load, dof, -k * drop)
    return _Bearings(dof, k, support, drop, matrix, load)


def _contact(
    b: SolidBridge, m: _Mesh, n: int
) -> tuple[sp.csr_matrix, IntArray, IntArray, FloatArray]:
    """The base–girder springs: their matrix ``(n, n)``, and per spring the vertical DOF of
    its base (upper) and girder (lower) end and its vertical stiffness."""
    ca, cb, ck, upper, lower, k_z = [], [], [], [], [], []
    horizontal = b.contact if b.contact_horizontal is None else b.contact_horizontal
    for g in m.girders:
        area = np.outer(tributary(g.xs), tributary(m.ys)).ravel() / b.base_width
        for c, stiffness in enumerate((horizontal, horizontal, b.contact)):
            ca.append(3 * g.base.ravel() + c)
            cb.append(3 * g.top.ravel() + c)
            ck.append(stiffness * area)
        upper.append(3 * g.base.ravel() + 2)
        lower.append(3 * g.top.ravel() + 2)
        k_z.append(b.contact * area)
    matrix = spring_matrix(n, np.concatenate(ca), np.concatenate(cb), np.concatenate(ck))
    return matrix, np.concatenate(upper), np.concatenate(lower), np.concatenate(k_z)


Pad = tuple[int, int, int, float, float]
"""A pad: the rail's DOF, the two slab-top DOFs under it and their weights."""


def _rail(
    b: SolidBridge, m: _Mesh, n_solid: int, rail_x: FloatArray
) -> tuple[sp.csr_matrix, FloatArray, list[Pad]]:
    """The half rail (Hermite beams, DOFs ``w, θ`` per node after the solids') and its pads:
    their matrix ``(n, n)``, the rail's weight ``(n,)`` and the pads."""
    n = n_solid + 2 * rail_x.size
    ei, q = 0.5 * b.rail_bending, -0.5 * GRAVITY * b.rail_mass
    rows, cols, vals = [], [], []
    f = np.zeros(n)
    for e, h in enumerate(np.diff(rail_x)):
        ke = (ei / h**3) * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
        d = n_solid + 2 * e + np.arange(4)
        rows.append(np.repeat(d, 4))
        cols.append(np.tile(d, 4))
        vals.append(ke.ravel())
        f[d] += q * np.array([h / 2, h * h / 12, h / 2, -h * h / 12])
    edges = [e for g in m.girders for e in g.slab_top]
    pads: list[Pad] = []
    for x in b.seats():
        # the slab under the seat, or the nearest one (a seat in a joint: on its end)
        ex, en = min(edges, key=lambda e: max(e[0][0] - x, x - e[0][-1], 0.0))
        xc = min(max(x, ex[0]), ex[-1])
        j = min(int(np.searchsorted(ex, xc, side="right")) - 1, ex.size - 2)
        t = float((xc - ex[j]) / (ex[j + 1] - ex[j]))
        s = n_solid + 2 * int(np.searchsorted(rail_x, x))
        pads.append((s, 3 * int(en[j]) + 2, 3 * int(en[j + 1]) + 2, 1.0 - t, t))
        d = np.array(pads[-1][:3])
        v = np.array([1.0, t - 1.0, -t])
        rows.append(np.repeat(d, 3))
        cols.append(np.tile(d, 3))
        vals.append(0.5 * b.pad * np.outer(v, v).ravel())
    matrix = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
    return matrix, f, pads


def _girder_sag(
    b: SolidBridge, m: _Mesh, k_girder: sp.csr_matrix, f_girder: FloatArray
) -> FloatArray:
    """``(n,)`` the displacement (m) of the girders alone on their bearings (stiffness
    ``k_girder``) under their weight ``f_girder`` and the track's as a pressure on their top
    faces (the layers taken as continuous)."""
    pressure = (GRAVITY / b.base_width) * (
        b.rail_mass
        + b.slab.density * b.slab_width * b.slab_thickness
        + b.mortar.density * b.slab_width * b.mortar_thickness
        + b.base.density * b.base_width * b.base_thickness
    )
    f = f_girder.copy()
    for g in m.girders:
        area = np.outer(tributary(g.xs), tributary(m.ys)).ravel()
        np.add.at(f, 3 * g.top.ravel() + 2, -pressure * area)
    girder = m.cells[m.material == 0].ravel()
    live = np.unique(3 * girder[:, None] + np.arange(3)).astype(np.int64)
    live = live[~np.isin(live, 3 * np.flatnonzero(np.abs(m.coords[:, 1]) < 1e-12) + 1)]
    u = np.zeros(f.size)
    u[live] = spsolve(k_girder[live][:, live].tocsc(), f[live])
    return u


def solve_solid_bridge(bridge: SolidBridge, mesh: SolidMesh = SolidMesh()) -> SolidBridgeResult:
    """The static state of ``bridge`` under self-weight on its settled support (module
    docstring), meshed with ``mesh``.

    Raises
    ------
    ValueError
        A non-positive stiffness or mesh density, a settled support that does not exist, a
        girder section that cannot be built.
    RuntimeError
        The in-place camber does not level the track in ``CAMBER_ITERATIONS`` solves.
    """
    b = bridge
    for name, value in (
        ("bearing", b.bearing),
        ("contact", b.contact),
        ("pad", b.pad),
        ("mesh.dx", mesh.dx),
        ("mesh.web", mesh.web),
        ("mesh.refine", mesh.refine),
    ):
        positive(name, value)
    if not 0 <= b.settled_support <= b.n_girders:
        raise ValueError(f"settled_support = {b.settled_support} is not in 0 … {b.n_girders}")
    m = _mesh(b, mesh)
    n_solid = 3 * m.coords.shape[0]
    rail_x = np.unique(np.concatenate([[0.0, b.length], b.seats()]))
    n = n_solid + 2 * rail_x.size
    solids = [b.girder, b.base, b.mortar, b.slab]
    k_solid, f_solid = assemble_hexahedra(m.coords, m.cells, solids, m.material, n)
    bearings = _bearings(b, m, n)
    k_contact, upper, lower, k_z = _contact(b, m, n)
    k_rail, f_rail, pads = _rail(b, m, n_solid, rail_x)
    k_all = (k_solid + bearings.matrix + k_contact + k_rail).tocsr()
    weight = f_solid + f_rail
    fixed = [3 * np.flatnonzero(np.abs(m.coords[:, 1]) < 1e-12) + 1]  # symmetry: u_y = 0
    rail_ends = np.array([n_solid, n - 2], dtype=np.int64)
    if b.rail_pinned:
        fixed.append(rail_ends)
    is_fixed = np.zeros(n, dtype=bool)
    is_fixed[np.concatenate(fixed)] = True
    free = np.flatnonzero(~is_fixed)
    solve = factorized(k_all[free][:, free].tocsc())

    def state(load: FloatArray, camber: FloatArray) -> FloatArray:
        # the camber is the springs' rest offset: a self-equilibrated pair k c per spring
        total = load.copy()
        np.add.at(total, upper, k_z * camber)
        np.add.at(total, lower, -k_z * camber)
        out = np.zeros(n)
        out[free] = solve(total[free])
        return out

    camber = np.zeros(upper.size)
    if b.camber is Camber.GIRDER:
        girder = m.material == 0
        k_girder, f_girder = assemble_hexahedra(
            m.coords, m.cells[girder], solids, m.material[girder], n
        )
        camber = -_girder_sag(b, m, k_girder + bearings.matrix, f_girder)[lower]
    elif b.camber is Camber.IN_PLACE:
        for _ in range(CAMBER_ITERATIONS):
            level = state(weight, camber)[upper]
            camber -= level
            if np.max(np.abs(level)) <= CAMBER_TOLERANCE * np.max(np.abs(camber)):
                break
        else:
            raise RuntimeError("the in-place camber did not level the track")  # pragma: no cover
    load = weight + bearings.load
    u = state(load, camber)

    pad_force = np.array([b.pad * (na * u[da] + nb * u[db] - u[s]) for s, da, db, na, nb in pads])
    up = -bearings.k * (u[bearings.dof] + bearings.drop)  # on the girders; two halves
    support: FloatArray = np.asarray(
        2.0 * np.bincount(bearings.support, weights=up, minlength=b.n_girders + 1), np.float64
    )
    ends = 2.0 * (k_all @ u - load)[rail_ends] if b.rail_pinned else np.zeros(2)
    return SolidBridgeResult(
        seat_x=b.seats(),
        rail_uz=u[[p[0] for p in pads]],
        pad_force=pad_force,
        support_reaction=support,
        rail_end_reaction=ends,
        weight=b.weight(),
        dofs=int(free.size),
        section=m.section,
    )
