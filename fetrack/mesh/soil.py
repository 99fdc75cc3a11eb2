"""Layered structured hexahedral mesh of the substructure.

The model spans ``x0 ≤ x ≤ x1`` along the track in *segments*, each with its own stack of
layers (top down), and ``−width/2 ≤ y ≤ width/2`` across it (the track axis is ``y = 0``).

Vertical datum: **the bottom of the model is** ``z = bottom`` (0 by default) **for every
segment**, ``z`` up; the top surface of a segment is ``bottom + Σ thickness`` of its layers, so
segments with different stacks (slab track: lean concrete + frost protection layer; ballasted
track: ballast + sub-ballast) have their own top elevation, given in
:attr:`SoilMesh.segment_tops`.

The mesh is one structured grid of x-, y- and z-lines over the whole model: the z-lines are the
union of every segment's layer interfaces (an interface that exists in only one segment still
splits the elements of the others), cells above a segment's top are dropped, and so the mesh
stays conforming. Mandatory lines from the caller (rail seats, sleepers, slab-grid lines, rail
positions, sleeper ends, slab edges) are kept exactly; the gaps between them are filled with
elements no larger than the sizes of :class:`MeshSizing`, graded by a growth ratio laterally
(outside the near zone under the track) and with depth.

Named sets (node sets hold node indices; face sets outward counter-clockwise quads):

``x_min, x_max, y_min, y_max, bottom``
    The outer boundaries.
``top``, ``top:<segment>``
    The free top surface (faces with normal +z), all of it and per segment.
``steps``
    Vertical free faces where neighbouring segments' tops differ.
``abutments``
    (Only with a void.) The vertical faces that end the soil at a *void*: a segment between
    two others without layers (``layers = ()``: the spans of a bridge, with no soil under
    them), whose columns have no cells.
``interface:<segment>:<upper>/<lower>``
    A layer interface of a segment (faces of the cells *below* it, normal +z; their nodes).
``<split>_upper``, ``<split>_lower``
    Both sides of an :class:`InterfaceSplit`. The node sets are ordered identically (node
    ``i`` of the upper set sits on node ``i`` of the lower set) and cover the closed split
    rectangle; on its perimeter, where the soil around the split is continuous, the two
    entries are the same node. Face sets: the upper cells' faces (normal −z) and the lower
    cells' faces (normal +z).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.elements.elastic import material_constants, wave_speeds
from fetrack.errors import CaseError
from fetrack.mesh.solid import HEX_CORNERS, SolidMesh
from fetrack.mesh.topology import boundary_faces

SizeFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class Layer:
    """One soil layer: ``material`` name and ``thickness``, m; ``implicit``: its elements are
    integrated with the track (:mod:`fetrack.integrators.partition`)."""

    material: str
    thickness: float
    implicit: bool = False


@dataclass(frozen=True)
class SoilSegment:
    """A stretch ``x0 ≤ x ≤ x1`` (m) of the model with its layers listed from the top down
    (none: a void between two other segments, e.g. a bridge's spans)."""

    name: str
    x0: float
    x1: float
    layers: tuple[Layer, ...]

    @property
    def depth(self) -> float:
        """Total thickness of the layers, m."""
        return float(sum(layer.thickness for layer in self.layers))


@dataclass(frozen=True)
class InterfaceSplit:
    """Nodes to split into an upper and a lower copy at ``z`` over ``[x0, x1] × [y0, y1]``.

    Used where a beam grid (an approach slab) is embedded at a layer interface: the springs
    above it connect to the upper copy, those below it to the lower copy. All in m.
    """

    name: str
    x0: float
    x1: float
    y0: float
    y1: float
    z: float


@dataclass(frozen=True)
class MeshSizing:
    """Largest element sizes, m, and the grading ratio.

    Parameters
    ----------
    along
        Along the track (x), everywhere.
    near
        Across the track (y) inside the near zone ``|y| ≤ near_half_width``.
    far
        Largest size anywhere, reached by grading laterally and with depth.
    top
        Vertical size at the highest top surface (default ``near``).
    growth
        Largest ratio of neighbouring element sizes when grading (≥ 1).
    near_half_width
        Half-width of the near zone (default: the outermost mandatory y-line).
    """

    along: float
    near: float
    far: float
    top: float | None = None
    growth: float = 1.3
    near_half_width: float | None = None

    def __post_init__(self) -> None:
        for name in ("along", "near", "far", "top", "near_half_width"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise CaseError(f"element_size.{name} = {v}: must be > 0 (m)")
        if not (np.isfinite(self.growth) and self.growth >= 1.0):
            raise CaseError(f"element_size.growth = {self.growth}: must be >= 1")


def wavelength_element_size(
    materials: Iterable[object], f_max: float, per_wavelength: int = 10
) -> float:
    """Largest element size ``l_max = V_s,min / (per_wavelength · f_max)``, m.

    Parameters
    ----------
    materials
        Materials (objects or mappings with ``young``, ``poisson``, ``density``).
    f_max
        Highest frequency of interest, Hz.
    per_wavelength
        Elements per shear wavelength (10 after Kuhlemeyer & Lysmer 1973).
    """
    if not (np.isfinite(f_max) and f_max > 0):
        raise CaseError(f"substructure.f_max = {f_max}: must be > 0 (Hz)")
    vs = [
        float(wave_speeds(*material_constants(m, f"materials[{i}]"))[1])
        for i, m in enumerate(materials)
    ]
    if not vs:
        raise CaseError("substructure: no materials to size the mesh from")
    return min(vs) / (per_wavelength * f_max)


def default_sizing(
    materials: Iterable[object],
    f_max: float,
    *,
    near: float | None = None,
    top: float | None = None,
    growth: float = 1.3,
    near_half_width: float | None = None,
) -> MeshSizing:
    """Sizes from the ten-elements-per-shear-wavelength rule.

    ``along = far = l_max`` (:func:`wavelength_element_size`); ``near`` and ``top`` default to
    ``l_max`` and are capped by it, so grading only coarsens from a finer near zone up to
    ``l_max``.
    """
    l_max = wavelength_element_size(materials, f_max)
    near_ = min(near, l_max) if near is not None else l_max
    top_ = min(top, l_max) if top is not None else near_
    return MeshSizing(
        along=l_max, near=near_, far=l_max, top=top_, growth=growth, near_half_width=near_half_width
    )


def interface_elevation(segment: SoilSegment, below_layer: int | str, bottom: float = 0.0) -> float:
    """Elevation (m) of the bottom of layer ``below_layer`` (index or material name)."""
    names = [layer.material for layer in segment.layers]
    k = names.index(below_layer) if isinstance(below_layer, str) else int(below_layer)
    return bottom + float(sum(layer.thickness for layer in segment.layers[k + 1 :]))


def _merge_lines(priority: ArrayLike, extra: ArrayLike, tol: float) -> NDArray[np.float64]:
    """Sorted union of two line sets; lines within ``tol`` of each other are one line, and a
    priority line (segment boundary, model end) wins over an extra one."""
    p = np.asarray(priority, dtype=np.float64).ravel()
    e = np.asarray(extra, dtype=np.float64).ravel()
    vals = np.concatenate([p, e])
    prio = np.concatenate([np.ones(p.size, bool), np.zeros(e.size, bool)])
    order = np.lexsort((~prio, vals))
    vals, prio = vals[order], prio[order]
    cluster = np.cumsum(np.r_[True, np.diff(vals) > tol]) - 1
    out = np.empty(cluster[-1] + 1)
    for c in range(out.size):
        members = cluster == c
        pick = members & prio if np.any(members & prio) else members
        out[c] = vals[np.flatnonzero(pick)[0]]
    return out


def graded_lines(fixed: ArrayLike, size: SizeFunction) -> NDArray[np.float64]:
    """Fill the gaps between fixed lines so that element sizes follow ``size``.

    In each gap ``[a, b]`` the number of elements is ``n = ceil(∫ ds / h(s))`` and the nodes
    are placed at equal increments of that integral, so the sizes vary smoothly as ``h`` does
    and never exceed it (up to the sampling of ``h``).

    Parameters
    ----------
    fixed
        Sorted lines to keep, m (the first and last are the ends).
    size
        Vectorised target size ``h(s) > 0``, m.

    Returns
    -------
    numpy.ndarray
        Increasing coordinates including every fixed line.
    """
    f = np.asarray(fixed, dtype=np.float64)
    out: list[ArrayLike] = [f[:1]]
    for a, b in itertools.pairwise(f):
        s = np.linspace(a, b, 129)
        inv = 1.0 / np.asarray(size(s), dtype=np.float64)
        F = np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s))])
        n = max(1, int(np.ceil(F[-1] - 1e-6)))
        inner = np.interp(F[-1] * np.arange(1, n) / n, F, s)
        out.extend([inner, [b]])
    return np.concatenate(out)


@dataclass(frozen=True)
class SoilMesh:
    """A layered mesh with the grid it was built on.

    Attributes
    ----------
    mesh
        The hexahedral mesh with its named sets (see the module docstring).
    x, y, z
        Grid lines, m.
    bottom
        Elevation of the model's bottom, m.
    segment_tops
        Top elevation of each segment, m.
    segments
        The segments, in x order.
    cell_segment
        ``(n_cells,)`` index of each cell's segment.
    cell_grid
        ``(n_cells, 3)`` structured indices ``(i, j, k)`` of each cell.
    sizing
        The sizes used.
    """

    mesh: SolidMesh
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    bottom: float
    segment_tops: dict[str, float]
    segments: tuple[SoilSegment, ...]
    cell_segment: NDArray[np.int64]
    cell_grid: NDArray[np.int64]
    sizing: MeshSizing

    def cell_layers(self) -> NDArray[np.int64]:
        """``(n_cells,)`` index of each cell's layer in its segment's stack (0 = top)."""
        centre_z = self.mesh.nodes[self.mesh.cells, 2].mean(axis=1)
        out = np.zeros(self.mesh.n_cells, dtype=np.int64)
        for si, seg in enumerate(self.segments):
            mine = self.cell_segment == si
            depth = self.segment_tops[seg.name] - centre_z[mine]
            bottoms = np.cumsum([la.thickness for la in seg.layers])
            out[mine] = np.minimum(np.searchsorted(bottoms, depth), len(seg.layers) - 1)
        return out

    def implicit_cells(self) -> NDArray[np.bool_]:
        """``(n_cells,)`` whether each cell belongs to a layer marked ``implicit``."""
        layer = self.cell_layers()
        flags = [np.array([la.implicit for la in seg.layers]) for seg in self.segments]
        out = np.zeros(self.mesh.n_cells, dtype=bool)
        for si, f in enumerate(flags):
            mine = self.cell_segment == si
            out[mine] = f[layer[mine]]
        return out

    def nodes_at(
        self, points: ArrayLike, node_set: str = "top", tol: float = 1e-6
    ) -> NDArray[np.int64]:
        """Nodes of ``node_set`` at given positions (e.g. the solid nodes under beam nodes).

        Parameters
        ----------
        points
            ``(p, 2)`` positions ``(x, y)`` or ``(p, 3)`` positions ``(x, y, z)``, m.
        node_set
            Where to look (``"top"``, ``"top:<segment>"``, ``"<split>_upper"``, ...).
        tol
            Largest distance between a point and its node, m.

        Returns
        -------
        numpy.ndarray
            ``(p,)`` node indices, in the order of ``points``.

        Raises
        ------
        CaseError
            A point has no node of the set within ``tol`` (give its position as a mandatory
            grid line).
        """
        from scipy.spatial import cKDTree

        if node_set not in self.mesh.node_sets:
            raise CaseError(f"no node set '{node_set}' in the soil mesh")
        ids = self.mesh.node_sets[node_set]
        P = np.atleast_2d(np.asarray(points, dtype=np.float64))
        dist, k = cKDTree(self.mesh.nodes[ids][:, : P.shape[1]]).query(P)
        bad = np.flatnonzero(dist > tol)
        if bad.size:
            raise CaseError(
                f"point {P[bad[0]].tolist()} has no node of '{node_set}' within "
                f"{tol} m (nearest {dist[bad[0]]:.3g} m): add it to the mesh lines"
            )
        return ids[k]


def _check_segments(segments: Sequence[SoilSegment]) -> tuple[SoilSegment, ...]:
    segs = tuple(segments)
    if not segs:
        raise CaseError("segments: at least one segment is needed")
    names = [s.name for s in segs]
    for i, s in enumerate(segs):
        where = f"segments[{i}] ('{s.name}')"
        if not s.name:
            raise CaseError(f"segments[{i}].name: must not be empty")
        if names.count(s.name) > 1:
            raise CaseError(f"{where}.name: duplicate segment name '{s.name}'")
        if not (np.isfinite(s.x0) and np.isfinite(s.x1) and s.x1 > s.x0):
            raise CaseError(f"{where}: x1 = {s.x1} must be above x0 = {s.x0}")
        if i and abs(s.x0 - segs[i - 1].x1) > 1e-9:
            raise CaseError(
                f"{where}.x0 = {s.x0}: must equal the previous segment's "
                f"x1 = {segs[i - 1].x1} (segments are contiguous, in x order)"
            )
        if not s.layers and (i == 0 or i == len(segs) - 1):
            raise CaseError(
                f"{where}.layers: at least one layer is needed (only a segment between two "
                "others may be a void, e.g. a bridge's spans)"
            )
        for k, layer in enumerate(s.layers):
            if not (np.isfinite(layer.thickness) and layer.thickness > 0):
                raise CaseError(f"{where}.layers[{k}].thickness = {layer.thickness}: must be > 0")
    return segs


def _check_lines(values: ArrayLike, lo: float, hi: float, field: str) -> NDArray[np.float64]:
    v = np.asarray(values, dtype=np.float64).ravel()
    for i, x in enumerate(v):
        if not (np.isfinite(x) and lo - 1e-9 <= x <= hi + 1e-9):
            raise CaseError(f"{field}[{i}] = {x}: must be within [{lo}, {hi}] (m)")
    return np.clip(v, lo, hi)


def layered_mesh(
    segments: Sequence[SoilSegment],
    width: float,
    sizing: MeshSizing,
    *,
    x_lines: ArrayLike = (),
    y_lines: ArrayLike = (),
    z_lines: ArrayLike = (),
    splits: Sequence[InterfaceSplit] = (),
    bottom: float = 0.0,
    tol: float = 1e-6,
) -> SoilMesh:
    """Build the layered structured hexahedral mesh.

    Parameters
    ----------
    segments
        Contiguous segments in x order, each with its layers from the top down.
    width
        Model width across the track, m; the model spans ``|y| ≤ width / 2``.
    sizing
        Largest element sizes and grading (:class:`MeshSizing`, :func:`default_sizing`).
    x_lines, y_lines, z_lines
        Mandatory grid lines, m (segment boundaries, layer interfaces and split edges are
        added automatically). Lines closer than ``tol`` are merged.
    splits
        Interfaces whose nodes are split in two (approach slabs).
    bottom
        Elevation of the bottom of the model, m.
    tol
        Distance below which two lines are the same, m.

    Returns
    -------
    SoilMesh

    Raises
    ------
    CaseError
        Invalid segments, width, lines or splits (the message names the field and value).
    """
    segs = _check_segments(segments)
    if not (np.isfinite(width) and width > 0):
        raise CaseError(f"substructure.width = {width}: must be > 0 (m)")
    x0, x1, half = segs[0].x0, segs[-1].x1, 0.5 * width
    tops = np.array([bottom + s.depth for s in segs])
    z_top = float(tops.max())
    seg_bounds = np.array([s.x0 for s in segs] + [x1])
    interfaces = [bottom + np.cumsum([0.0] + [la.thickness for la in s.layers[::-1]]) for s in segs]
    _check_splits(splits, x0, x1, half, bottom, z_top)
    sx = [v for sp in splits for v in (sp.x0, sp.x1)]
    sy = [v for sp in splits for v in (sp.y0, sp.y1)]
    sz = [sp.z for sp in splits]

    x_fix = _merge_lines(np.r_[seg_bounds, sx], _check_lines(x_lines, x0, x1, "x_lines"), tol)
    y_fix = _merge_lines(np.r_[-half, half, sy], _check_lines(y_lines, -half, half, "y_lines"), tol)
    z_fix = _merge_lines(
        np.concatenate([*interfaces, np.asarray(sz)]),
        _check_lines(z_lines, bottom, z_top, "z_lines"),
        tol,
    )

    g = sizing.growth
    y_near = sizing.near_half_width
    if y_near is None:
        inner = np.abs(np.asarray(y_lines, dtype=np.float64).ravel())
        y_near = float(inner.max()) if inner.size else 0.0
    top_size = sizing.top if sizing.top is not None else sizing.near

    def hy(s: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.maximum(np.abs(s) - y_near, 0.0)
        h = np.where(d > 0, np.minimum(sizing.far, sizing.near + (g - 1.0) * d), sizing.near)
        return np.minimum(h, max(sizing.far, sizing.near))

    def hz(s: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.minimum(max(sizing.far, top_size), top_size + (g - 1.0) * (z_top - s))

    xs = graded_lines(x_fix, lambda s: np.full_like(s, sizing.along))
    ys = graded_lines(y_fix, hy)
    zs = graded_lines(z_fix, hz)
    nx, ny, nz = xs.size, ys.size, zs.size

    # Material of each (x-interval, z-interval): the segment's layer at that depth, or -1
    # above its top.
    materials: list[str] = []
    for s in segs:
        for la in s.layers:
            if la.material not in materials:
                materials.append(la.material)
    xm, zm = 0.5 * (xs[1:] + xs[:-1]), 0.5 * (zs[1:] + zs[:-1])
    col_seg = np.clip(np.searchsorted(seg_bounds, xm, side="right") - 1, 0, len(segs) - 1)
    seg_mat = np.full((len(segs), nz - 1), -1, dtype=np.int64)
    for si, s in enumerate(segs):
        names = [la.material for la in s.layers[::-1]]  # bottom up, matching interfaces[si]
        k = np.searchsorted(interfaces[si], zm, side="right") - 1
        ok = zm < tops[si]
        seg_mat[si, ok] = [materials.index(names[kk]) for kk in k[ok]]
    mat_grid = seg_mat[col_seg]  # (nx-1, nz-1)

    ci, cj, ck = (
        a.ravel(order="F")
        for a in np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(nz - 1), indexing="ij")
    )
    keep = mat_grid[ci, ck] >= 0
    ci, cj, ck = ci[keep], cj[keep], ck[keep]
    full_ids = np.column_stack([ci + a + nx * (cj + b + ny * (ck + c)) for a, b, c in HEX_CORNERS])
    used, cells = np.unique(full_ids, return_inverse=True)
    cells = cells.reshape(-1, 8).astype(np.int64)
    gi, gj, gk = used % nx, (used // nx) % ny, used // (nx * ny)
    nodes = np.column_stack([xs[gi], ys[gj], zs[gk]])
    node_of = np.full(nx * ny * nz, -1, dtype=np.int64)
    node_of[used] = np.arange(used.size)
    exists = np.zeros((nx - 1, ny - 1, nz - 1), dtype=bool)
    exists[ci, cj, ck] = True

    node_sets: dict[str, NDArray[np.int64]] = {}
    face_sets: dict[str, NDArray[np.int64]] = {}
    split_k: list[tuple[InterfaceSplit, int, int, int, int, int]] = []
    for sp in splits:
        i0, i1 = (int(np.argmin(np.abs(xs - v))) for v in (sp.x0, sp.x1))
        j0, j1 = (int(np.argmin(np.abs(ys - v))) for v in (sp.y0, sp.y1))
        k_s = int(np.argmin(np.abs(zs - sp.z)))
        split_k.append((sp, i0, i1, j0, j1, k_s))
        nodes, cells, lower, upper = _split_nodes(
            nodes, cells, (ci, cj, ck), exists, node_of, (nx, ny), (i0, i1, j0, j1, k_s)
        )
        node_sets[f"{sp.name}_upper"], node_sets[f"{sp.name}_lower"] = upper, lower

    faces, owner, local = boundary_faces(cells)
    fi, fj, fk = ci[owner], cj[owner], ck[owner]
    top_k = np.searchsorted(zs, tops[col_seg[fi]] - tol)  # z index of the column's top
    labels = np.full(faces.shape[0], "", dtype=object)
    labels[(local == 5) & (fi == 0)] = "x_min"
    labels[(local == 3) & (fi == nx - 2)] = "x_max"
    labels[(local == 2) & (fj == 0)] = "y_min"
    labels[(local == 4) & (fj == ny - 2)] = "y_max"
    labels[(local == 0) & (fk == 0)] = "bottom"
    labels[(local == 1) & (fk + 1 == top_k)] = "top"
    void = tops[col_seg] <= bottom + tol  # (nx-1,) columns of a void segment
    next_void = np.r_[void[1:], False][fi]
    prev_void = np.r_[False, void[:-1]][fi]
    labels[(((local == 3) & next_void) | ((local == 5) & prev_void)) & (labels == "")] = "abutments"
    labels[((local == 3) | (local == 5)) & (labels == "")] = "steps"
    for sp, i0, i1, j0, j1, k_s in split_k:
        inside = (fi >= i0) & (fi < i1) & (fj >= j0) & (fj < j1)
        labels[(local == 0) & (fk == k_s) & inside] = f"{sp.name}_upper"
        labels[(local == 1) & (fk + 1 == k_s) & inside & (labels == "")] = f"{sp.name}_lower"
    if np.any(labels == ""):  # pragma: no cover - a construction error, not an input error
        raise RuntimeError(f"{int(np.sum(labels == ''))} boundary faces left unclassified")
    named = ["x_min", "x_max", "y_min", "y_max", "bottom", "top", "steps"]
    for name in named + (["abutments"] if np.any(void) else []):
        face_sets[name] = faces[labels == name]
        node_sets[name] = np.unique(face_sets[name])
    for sp, *_ in split_k:
        for side in ("upper", "lower"):
            face_sets[f"{sp.name}_{side}"] = faces[labels == f"{sp.name}_{side}"]
    for si, s in enumerate(segs):
        mine = (labels == "top") & (col_seg[fi] == si)
        face_sets[f"top:{s.name}"] = faces[mine]
        node_sets[f"top:{s.name}"] = np.unique(faces[mine])
        _interface_sets(s, si, interfaces[si], zs, cells, (ci, ck), col_seg, face_sets, node_sets)

    mesh = SolidMesh(
        nodes=nodes,
        cells=cells,
        cell_material=mat_grid[ci, ck],
        materials=tuple(materials),
        node_sets=node_sets,
        face_sets=face_sets,
    )
    return SoilMesh(
        mesh=mesh,
        x=xs,
        y=ys,
        z=zs,
        bottom=float(bottom),
        segment_tops={s.name: float(t) for s, t in zip(segs, tops, strict=True)},
        segments=segs,
        cell_segment=col_seg[ci],
        cell_grid=np.column_stack([ci, cj, ck]),
        sizing=sizing,
    )


def _interface_sets(
    seg: SoilSegment,
    si: int,
    levels: NDArray[np.float64],
    zs: NDArray[np.float64],
    cells: NDArray[np.int64],
    cik: tuple[NDArray[np.int64], NDArray[np.int64]],
    col_seg: NDArray[np.int64],
    face_sets: dict[str, NDArray[np.int64]],
    node_sets: dict[str, NDArray[np.int64]],
) -> None:
    """Sets of the internal layer interfaces of one segment (lower side, normal +z)."""
    ci, ck = cik
    names = [la.material for la in seg.layers]
    for k in range(len(names) - 1):
        z_int = levels[len(names) - 1 - k]  # bottom of layer k, top of layer k + 1
        kz = int(np.argmin(np.abs(zs - z_int)))
        below = (ck == kz - 1) & (col_seg[ci] == si)
        name = f"interface:{seg.name}:{names[k]}/{names[k + 1]}"
        if name in face_sets:
            name = f"{name}#{k}"
        face_sets[name] = cells[below][:, [4, 5, 6, 7]]
        node_sets[name] = np.unique(face_sets[name])


def _check_splits(
    splits: Sequence[InterfaceSplit], x0: float, x1: float, half: float, bottom: float, z_top: float
) -> None:
    for n, sp in enumerate(splits):
        where = f"splits[{n}] ('{sp.name}')"
        if not sp.name:
            raise CaseError(f"splits[{n}].name: must not be empty")
        if not (x0 <= sp.x0 < sp.x1 <= x1):
            raise CaseError(
                f"{where}: x-range [{sp.x0}, {sp.x1}] must be increasing within [{x0}, {x1}]"
            )
        if not (-half <= sp.y0 < sp.y1 <= half):
            raise CaseError(
                f"{where}: y-range [{sp.y0}, {sp.y1}] must be increasing within [{-half}, {half}]"
            )
        if not (bottom < sp.z < z_top):
            raise CaseError(f"{where}.z = {sp.z}: must be inside the model ({bottom}, {z_top})")
        for m, other in enumerate(splits[:n]):
            if other.name == sp.name:
                raise CaseError(f"{where}.name: duplicate split name")
            if (
                abs(other.z - sp.z) < 1e-9
                and sp.x0 <= other.x1
                and other.x0 <= sp.x1
                and sp.y0 <= other.y1
                and other.y0 <= sp.y1
            ):
                raise CaseError(f"{where}: touches splits[{m}] ('{other.name}') at the same z")


def _split_nodes(
    nodes: NDArray[np.float64],
    cells: NDArray[np.int64],
    cijk: tuple[NDArray[np.int64], ...],
    exists: NDArray[np.bool_],
    node_of: NDArray[np.int64],
    nxy: tuple[int, int],
    rng: tuple[int, int, int, int, int],
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Give the cells above plane ``k_s`` inside the range their own copy of its nodes.

    A node is split when every existing cell around it lies inside the range (so the soil
    around the split stays continuous at its perimeter) and there are cells above and below.
    Returns the new nodes and cells and the ordered lower and upper node sets.
    """
    ci, cj, ck = cijk
    nx, ny = nxy
    i0, i1, j0, j1, k_s = rng
    ii, jj = (
        g.ravel(order="F")
        for g in np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    )
    full = ii + nx * (jj + ny * k_s)
    present = node_of[full] >= 0
    ii, jj, full = ii[present], jj[present], full[present]
    all_inside = np.ones(ii.size, dtype=bool)
    above = np.zeros(ii.size, dtype=bool)
    below = np.zeros(ii.size, dtype=bool)
    for di in (-1, 0):
        for dj in (-1, 0):
            a, b = ii + di, jj + dj
            valid = (a >= 0) & (a < nx - 1) & (b >= 0) & (b < ny - 1)
            inside = (a >= i0) & (a < i1) & (b >= j0) & (b < j1)
            for dk, flag in ((0, above), (-1, below)):
                k = k_s + dk
                if not 0 <= k < exists.shape[2]:
                    continue
                e = np.zeros(ii.size, dtype=bool)
                e[valid] = exists[a[valid], b[valid], k]
                all_inside &= inside | ~e
                flag |= e
    split = all_inside & above & below
    lower = node_of[full]
    upper = lower.copy()
    upper[split] = nodes.shape[0] + np.arange(int(split.sum()))
    new_nodes = np.vstack([nodes, nodes[lower[split]]])
    remap = np.arange(nodes.shape[0], dtype=np.int64)
    remap[lower[split]] = upper[split]
    cells = cells.copy()
    up_cells = (ck == k_s) & (ci >= i0) & (ci < i1) & (cj >= j0) & (cj < j1)
    cells[np.ix_(up_cells, [0, 1, 2, 3])] = remap[cells[np.ix_(up_cells, [0, 1, 2, 3])]]
    return new_nodes, cells, lower, upper
