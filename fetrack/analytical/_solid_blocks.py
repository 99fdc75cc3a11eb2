"""Structured hexahedral blocks and sparse spring matrices for the separately written 3D models.

Helpers of :mod:`fetrack.analytical.solid_bridge`: grid lines, a builder of structured blocks of
hexahedra with shared nodes, the assembly of their stiffness and lumped nodal weight, and the
matrix of zero-length springs between DOFs. Node-major DOFs, three per node.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.elements.hex8 import HEX_CORNERS, unique_element_matrices
from fetrack.materials import GRAVITY

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class HasElastic(Protocol):
    """A solid's elastic constants and density (Pa, –, kg/m³)."""

    @property
    def young(self) -> float: ...

    @property
    def poisson(self) -> float: ...

    @property
    def density(self) -> float: ...


def grid_lines(points: list[float], step: float) -> FloatArray:
    """Sorted unique ``points`` with each interval split into equal parts at most ``step``."""
    p = np.unique(np.round(np.asarray(points, dtype=np.float64), 12))
    out = [p[:1]]
    for a, b in itertools.pairwise(p):
        n = max(1, math.ceil((b - a) / step - 1e-9))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def split_lines(points: list[float], cells: list[int]) -> FloatArray:
    """The sorted ``points`` with interval ``k`` split into ``cells[k]`` equal cells."""
    out = [np.array(points[:1], dtype=np.float64)]
    for a, b, n in zip(points[:-1], points[1:], cells, strict=True):
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def tributary(x: FloatArray) -> FloatArray:
    """Tributary length of each of the sorted points ``x``."""
    h = np.diff(x)
    return np.concatenate([[0.0], h]) / 2 + np.concatenate([h, [0.0]]) / 2


class BlockBuilder:
    """Nodes and hexahedra of structured blocks; node-major DOFs (three per node)."""

    def __init__(self) -> None:
        self.xyz: list[FloatArray] = []
        self.count = 0
        self.cells: list[IntArray] = []
        self.material: list[int] = []

    def block(
        self,
        xs: FloatArray,
        ys: FloatArray,
        zs: FloatArray,
        inside: NDArray[np.bool_],
        material: IntArray,
        given: IntArray | None = None,
    ) -> IntArray:
        """``(nx, ny, nz)`` node ids of the block's grid (``-1``: no cell uses it); its cells
        (those whose ``inside[j, k]`` (y cell, z cell) is true, of ``material[j, k]``) are
        appended; ``given`` nodes (``>= 0``) are reused instead of new ones."""
        nx, ny, nz = xs.size, ys.size, zs.size
        used = np.zeros((ny, nz), dtype=bool)
        for dj, dk in ((0, 0), (1, 0), (0, 1), (1, 1)):
            used[dj : ny - 1 + dj, dk : nz - 1 + dk] |= inside
        ids = np.full((nx, ny, nz), -1, dtype=np.int64) if given is None else given.copy()
        new = (ids < 0) & used[None, :, :]
        n_new = int(new.sum())
        ids[new] = self.count + np.arange(n_new)
        gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
        self.xyz.append(np.column_stack([gx[new], gy[new], gz[new]]))
        self.count += n_new
        ii, jj, kk = np.nonzero(np.broadcast_to(inside, (nx - 1, *inside.shape)))
        cells = np.column_stack([ids[ii + c[0], jj + c[1], kk + c[2]] for c in HEX_CORNERS]).astype(
            np.int64
        )
        self.cells.append(cells)
        self.material.extend(material[jj, kk].tolist())
        return ids

    def coords(self) -> FloatArray:
        return np.concatenate(self.xyz) if self.xyz else np.zeros((0, 3))


def assemble_hexahedra(
    coords: FloatArray, cells: IntArray, solids: Sequence[HasElastic], material: IntArray, n: int
) -> tuple[sp.csr_matrix, FloatArray]:
    """Stiffness ``(n, n)`` and nodal vertical weight ``(n,)`` (N, downward negative) of the
    hexahedra, ``n`` the system size."""
    x = coords[cells]
    young = np.array([solids[m].young for m in material])
    poisson = np.array([solids[m].poisson for m in material])
    density = np.array([solids[m].density for m in material])
    unique = unique_element_matrices(x, young, poisson, density)
    dofs = (3 * cells[:, :, None] + np.arange(3)[None, None, :]).reshape(-1, 24)
    rows = np.repeat(dofs, 24, axis=1).ravel()
    cols = np.tile(dofs, (1, 24)).ravel()
    k = sp.coo_matrix((unique.stiffness[unique.index].ravel(), (rows, cols)), shape=(n, n)).tocsr()
    f = np.zeros(n)
    np.add.at(f, 3 * cells.ravel() + 2, -GRAVITY * unique.lumped_mass[unique.index].ravel())
    return k, f


def spring_matrix(n: int, a: IntArray, b: IntArray, k: FloatArray) -> sp.csr_matrix:
    """Stiffness ``(n, n)`` of springs ``k`` between DOFs ``a`` and ``b`` (``b < 0``: ground)."""
    grounded = b < 0
    bb = np.where(grounded, 0, b)
    rows = np.concatenate([a, a, bb, bb])
    cols = np.concatenate([a, bb, a, bb])
    live = np.concatenate([np.ones_like(k), ~grounded, ~grounded, ~grounded]).astype(bool)
    vals = np.concatenate([k, -k, -k, k])
    return sp.coo_matrix((vals[live], (rows[live], cols[live])), shape=(n, n)).tocsr()
