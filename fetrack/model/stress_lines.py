"""Stresses along a line in a named layer of the substructure (``[[stress_lines]]``).

A stress line samples the hex8 stresses of one material (a layer of the layered mesher, or a
physical group of a user mesh) at a given ``depth`` below that layer's top surface, at
points ``(x_j, y)`` along the track. At each ``(x, y)`` the layer's **column** is found by
walking down through its cells (:class:`~fetrack.mesh.locate.HexLocator` on the layer's cells
alone, so a point on the layer's boundary is never read from a neighbouring material): the
layer's top ``z_top`` (its top-most upward face over ``(x, y)``), its bottom ``z_bot`` and,
per cell of the column, the stress at the cell's **mid-height** ``ζ = 0`` at the point's plan
coordinates ``(ξ, η)``. The sample at ``z = z_top − depth`` is the quadratic (Lagrange)
interpolation in ``z`` through the mid-heights of the three column cells nearest to it
(extrapolated from the three outermost cells above the first or below the last mid-height;
linear in a two-cell layer, constant in a one-cell layer).

Why mid-height and a quadratic: in a stiff layer that bends, the trilinear element's σ_zz
is a small difference of large bending terms, and its value at a face (ζ = ±1) carries the
element's first-order error; at ζ = 0 it is second-order accurate. Measured in
``tests/test_stress_lines.py`` (σ_zz at the interface under a stiff layer on the axis of a
circular load, against Burmister): −24 % read at the stiff cell's face, −3.4 % extrapolated
linearly from two mid-heights, +0.5 % from the quadratic through three. In plan the
stress is read at the point itself, averaged over the cells that meet there (a point on a
face or an edge between cells takes the mean of the cells' values at it, each read in its
own column: the one-sided value at a face carries the element's first-order error, +8 to
+12 % in the test, the mean of the two sides −0.3 %; on a mesh boundary such as a symmetry
plane there is one side, whose value is accurate there by symmetry, as
``tests/test_boussinesq_circle.py`` measures).

The stress is linear in the displacement, so a line is a sparse operator
``σ = S u`` ``(6 n, 3 n_nodes)`` in Voigt order ``(xx, yy, zz, yz, xz, xy)``, Pa, tension
positive, built once and applied at every recorded step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fetrack.elements.hex8 import hex8_gauss_gradients, lame_parameters
from fetrack.errors import CaseError
from fetrack.mesh.locate import HexLocator, hex_shape
from fetrack.mesh.solid import SolidMesh
from fetrack.model.substructure import cell_constants

__all__ = ["StressLineOperator", "build_stress_line", "layer_columns", "principal_stresses"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_MAX_COLUMN = 10_000  # cells in one column: a guard against a walk that does not advance


@dataclass(frozen=True)
class LayerColumn:
    """The layer's cells over one plan point, from the top down.

    ``cells`` ``(k,)``; ``xi`` ``(k, 3)`` the natural coordinates of the mid-height points
    (``ζ = 0``); ``z_mid`` ``(k,)`` their elevations, m; ``z_top``, ``z_bottom`` the layer's
    top and bottom there, m.
    """

    cells: IntArray
    xi: FloatArray
    z_mid: FloatArray
    z_top: float
    z_bottom: float


@dataclass(frozen=True)
class StressLineOperator:
    """The stresses of a line: ``x`` ``(n,)`` and ``z`` ``(n,)`` the sample points (m) and
    ``matrix`` the sparse ``(6 n, n_dofs)`` operator (Pa per m)."""

    x: FloatArray
    z: FloatArray
    matrix: sp.csr_matrix

    def stress(self, u: ArrayLike) -> FloatArray:
        """``(n, 6)`` Voigt stresses of the displacement ``u`` ``(n_dofs,)``, Pa."""
        return np.asarray(self.matrix @ np.asarray(u, dtype=np.float64)).reshape(-1, 6)


def principal_stresses(stress: ArrayLike) -> FloatArray:
    """``(n, 3)`` principal stresses ``σ₃ ≤ σ₂ ≤ σ₁`` (ascending, tension positive, Pa) of
    ``(n, 6)`` Voigt stresses."""
    s = np.asarray(stress, dtype=np.float64).reshape(-1, 6)
    T = np.empty((s.shape[0], 3, 3))
    T[:, 0, 0], T[:, 1, 1], T[:, 2, 2] = s[:, 0], s[:, 1], s[:, 2]
    T[:, 1, 2] = T[:, 2, 1] = s[:, 3]
    T[:, 0, 2] = T[:, 2, 0] = s[:, 4]
    T[:, 0, 1] = T[:, 1, 0] = s[:, 5]
    return np.asarray(np.linalg.eigvalsh(T), dtype=np.float64)


def _layer_mesh(mesh: SolidMesh, layer: str, field: str) -> tuple[SolidMesh, IntArray]:
    if layer not in mesh.materials:
        raise CaseError(
            f"{field}.layer = '{layer}' is not a material of the substructure mesh; "
            f"its materials: {list(mesh.materials)}"
        )
    cells = np.flatnonzero(mesh.cell_material == mesh.materials.index(layer))
    sub = SolidMesh(
        nodes=mesh.nodes,
        cells=mesh.cells[cells],
        cell_material=np.zeros(cells.size, dtype=np.int64),
        materials=(layer,),
    )
    return sub, cells


def _column(loc: HexLocator, cells: IntArray, x: float, y: float) -> LayerColumn | None:
    top = loc.surface(x, y)
    if top is None:
        return None
    mesh = loc.mesh
    step = 1e-7 * loc.scale
    z = top.z - step
    found: list[tuple[int, FloatArray, float]] = []
    z_bottom = top.z
    while len(found) < _MAX_COLUMN:
        hit = loc.find((x, y, z))
        if hit is None:
            break
        cell, xi = hit
        X = mesh.nodes[mesh.cells[cell]]
        mid = np.array([xi[0], xi[1], 0.0])
        z_mid = float(hex_shape(mid)[0] @ X[:, 2])
        z_bottom = float(hex_shape(np.array([xi[0], xi[1], -1.0]))[0] @ X[:, 2])
        found.append((int(cells[cell]), mid, z_mid))
        z = z_bottom - step
    if not found:
        return None
    return LayerColumn(
        cells=np.array([f[0] for f in found], dtype=np.int64),
        xi=np.array([f[1] for f in found]),
        z_mid=np.array([f[2] for f in found]),
        z_top=top.z,
        z_bottom=z_bottom,
    )


def layer_columns(
    mesh: SolidMesh, layer: str, x: ArrayLike, y: float, field: str = "stress_lines"
) -> list[list[LayerColumn]]:
    """The columns of ``layer`` around each ``(x_j, y)``: one per plan quadrant (the point
    moved by ``±1e-7`` of the mesh's size in x and y) that lies over the layer, so a point on
    a face or edge between cells gets the columns of every cell that meets there (empty
    where the layer is absent)."""
    sub, cells = _layer_mesh(mesh, layer, field)
    loc = HexLocator(sub)
    eps = 1e-7 * loc.scale
    out: list[list[LayerColumn]] = []
    for xj in np.asarray(x, dtype=np.float64):
        found = []
        for dx, dy in ((-eps, -eps), (eps, -eps), (eps, eps), (-eps, eps)):
            col = _column(loc, cells, float(xj) + dx, float(y) + dy)
            if col is not None:
                found.append(col)
        out.append(found)
    return out


def _stress_rows(X: FloatArray, young: float, poisson: float, xi: FloatArray) -> FloatArray:
    """``(6, 24)`` the Voigt stress of a cell at natural point ``xi`` per nodal displacement
    (node-major)."""
    G = hex8_gauss_gradients(X[None], xi[None])[0][0, 0]  # (8, 3): dN_a/dx_i
    B = np.zeros((6, 8, 3))
    for i in range(3):
        B[i, :, i] = G[:, i]
    # engineering shear strains γ_yz, γ_xz, γ_xy
    B[3, :, 1], B[3, :, 2] = G[:, 2], G[:, 1]
    B[4, :, 0], B[4, :, 2] = G[:, 2], G[:, 0]
    B[5, :, 0], B[5, :, 1] = G[:, 1], G[:, 0]
    lam, mu = (float(v) for v in lame_parameters(young, poisson))
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[np.arange(3), np.arange(3)] += 2.0 * mu
    D[np.arange(3, 6), np.arange(3, 6)] = mu
    return D @ B.reshape(6, 24)


def _weights(z_mid: FloatArray, zp: float) -> tuple[list[int], list[float]]:
    """Column cells and Lagrange weights of the sample at ``zp``: the quadratic through the
    three mid-heights nearest to it (linear with two cells, constant with one)."""
    k = z_mid.size
    n = min(k, 3)
    if n == 1:
        return [0], [1.0]
    if n == 2:
        idx = [0, 1]
    else:  # the three consecutive cells centred on the mid-height nearest zp
        centre = int(np.clip(np.argmin(np.abs(z_mid - zp)), 1, k - 2))
        idx = [centre - 1, centre, centre + 1]
    zs = z_mid[idx]
    w = []
    for a in range(n):
        others = [zs[b] for b in range(n) if b != a]
        w.append(float(np.prod([(zp - zb) / (zs[a] - zb) for zb in others])))
    return idx, w


def build_stress_line(
    mesh: SolidMesh,
    materials: Mapping[str, object],
    *,
    layer: str,
    depth: float,
    y: float,
    x: ArrayLike,
    field: str = "stress_lines",
) -> StressLineOperator:
    """The stress operator of a line at ``depth`` below the top of ``layer``.

    Parameters
    ----------
    mesh
        The substructure mesh.
    materials
        Every material of ``mesh`` by name (elastic constants).
    layer
        The material (layer, physical group) to sample.
    depth
        Depth below the layer's top at each point, m, within ``[0, thickness]``.
    y
        The lateral line, m.
    x
        ``(n,)`` sample positions along the track, m.
    field
        The case field, for errors.

    Raises
    ------
    CaseError
        ``layer`` is not a material of the mesh, the layer is absent at a sample point, or
        ``depth`` exceeds the layer's thickness there (the message names the field, the value
        and the allowed range).
    """
    xs = np.asarray(x, dtype=np.float64)
    if depth < 0.0:
        raise CaseError(f"{field}.depth = {depth} m: must be >= 0 (below the layer's top)")
    cols = layer_columns(mesh, layer, xs, y, field)
    c = cell_constants(mesh, materials)
    rows: list[int] = []
    cols_idx: list[IntArray] = []
    vals: list[FloatArray] = []
    z_out = np.empty(xs.size)
    for j, around in enumerate(cols):
        if not around:
            raise CaseError(
                f"{field}.layer = '{layer}': the layer is not under (x, y) = "
                f"({xs[j]:g}, {y:g}) m (give x_min / x_max / y over the layer)"
            )
        z_out[j] = np.mean([col.z_top for col in around]) - depth
        for col in around:
            thick = col.z_top - col.z_bottom
            if depth > thick * (1.0 + 1e-9) + 1e-12:
                raise CaseError(
                    f"{field}.depth = {depth} m is outside the layer '{layer}' at x = "
                    f"{xs[j]:g} m: allowed 0 to {thick:.6g} m (its thickness there)"
                )
            pick, w = _weights(col.z_mid, col.z_top - depth)
            for p, wt in zip(pick, w, strict=True):
                cell = int(col.cells[p])
                R = _stress_rows(
                    mesh.nodes[mesh.cells[cell]], c.young[cell], c.poisson[cell], col.xi[p]
                )
                dofs = (3 * mesh.cells[cell][:, None] + np.arange(3)[None, :]).ravel()
                for r in range(6):
                    rows.append(6 * j + r)
                    cols_idx.append(dofs)
                    vals.append(wt / len(around) * R[r])
    n_rows = np.repeat(np.array(rows, dtype=np.int64), 24)
    S = sp.csr_matrix(
        (np.concatenate(vals), (n_rows, np.concatenate(cols_idx))),
        shape=(6 * xs.size, 3 * mesh.n_nodes),
    )
    return StressLineOperator(x=xs, z=z_out, matrix=S)
