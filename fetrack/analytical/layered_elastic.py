"""Vertical stress under a uniform circular load on a bonded multi-layer elastic system.

Burmister's problem (1945): horizontal, laterally infinite, linear elastic layers, fully bonded
at their interfaces, on an elastic half-space or a rigid (bonded) base, loaded by a uniform
pressure ``q`` on a circle of radius ``a``. Solved here by the Hankel transform of the
axisymmetric Navier equations, written as a first-order system in the depth ``z`` (down
positive) for each wavenumber ``m``:

    u_r = ∫ U(m, z) J₁(m r) m dm,   u_z = ∫ W J₀ m dm,
    τ_rz = ∫ T J₁ m dm,             σ_zz = ∫ S J₀ m dm,

    U' = m W + T/μ,                 W' = (S − λ m U)/(λ + 2μ),
    T' = 4 μ (λ + μ)/(λ + 2μ) m² U + λ m S/(λ + 2μ),
    S' = −m T

(derived from the two Navier equations with ``Δ = m U + W'`` the transformed dilatation and
``S = (λ + 2μ) Δ − 2 μ m U``). ``U, W, T, S`` are continuous across a bonded interface. At the
bottom the solution lies in the two-dimensional space of solutions decaying with depth (a
half-space: the null space of ``(A + m I)²``) or has ``U = W = 0`` (a rigid base); it is carried
up to the surface with the layers' transfer matrices ``exp(−A h)`` (re-orthonormalised after
each layer, as the decaying pair dominates), where ``T = 0`` and
``S = −q a J₁(m a)/m`` (the transform of ``−q`` on ``r < a``). The stress is the inverse
transform, integrated by composite Gauss–Legendre quadrature up to ``m z = 40`` (the integrand
decays like ``exp(−m z)``).

This is written separately from the FE code (it shares nothing with :mod:`fetrack.elements`)
to verify the layer stresses of the hex8 soil; for one material it reduces to Love's
closed form ``q [1 − z³/(z² + a²)^{3/2}]`` on the axis.

References
----------
Burmister, D. M. (1945). The general theory of stresses and displacements in layered systems.
*J. Applied Physics* 16(2) 89–94, 16(3) 126–127, 16(5) 296–302.
Huang, Y. H. (2004). *Pavement Analysis and Design*, 2nd ed., §2.2–2.3. Pearson.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm
from scipy.special import j0, j1

from fetrack.analytical._checks import positive

__all__ = ["ElasticLayer", "layered_stress_zz_under_circle"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ElasticLayer:
    """One layer: ``thickness`` (m, ``inf`` for the half-space at the bottom), Young's modulus
    ``young`` (Pa) and Poisson's ratio ``poisson``."""

    thickness: float
    young: float
    poisson: float

    def __post_init__(self) -> None:
        if not (self.thickness > 0 and self.young > 0 and -1.0 < self.poisson < 0.5):
            raise ValueError(
                f"ElasticLayer({self.thickness}, {self.young}, {self.poisson}): need "
                "thickness > 0, young > 0 and -1 < poisson < 0.5"
            )

    def lame(self) -> tuple[float, float]:
        """``(λ, μ)``, Pa."""
        E, nu = self.young, self.poisson
        return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def _system(m: FloatArray, layer: ElasticLayer) -> FloatArray:
    """``(n, 4, 4)`` the matrix ``A(m)`` of ``y' = A y``, ``y = (U, W, T, S)``."""
    lam, mu = layer.lame()
    c = lam + 2 * mu
    A = np.zeros((m.size, 4, 4))
    A[:, 0, 1] = m
    A[:, 0, 2] = 1.0 / mu
    A[:, 1, 0] = -lam * m / c
    A[:, 1, 3] = 1.0 / c
    A[:, 2, 0] = 4 * mu * (lam + mu) / c * m * m
    A[:, 2, 3] = lam * m / c
    A[:, 3, 2] = -m
    return A


def _decaying_basis(m: FloatArray, layer: ElasticLayer) -> FloatArray:
    """``(n, 4, 2)`` an orthonormal basis of the half-space's solutions that decay with
    depth: the null space of ``(A + m I)²``."""
    A = _system(m, layer) + m[:, None, None] * np.eye(4)[None]
    _, _, vt = np.linalg.svd(A @ A)
    return np.ascontiguousarray(vt[:, 2:, :].transpose(0, 2, 1))


def _interface_stress(
    m: FloatArray, layers: Sequence[ElasticLayer], depth: float, rigid_base: bool
) -> FloatArray:
    """``(n,)`` ``S(m, depth) / S(m, 0)``: the transformed σ_zz at ``depth`` for a unit
    transformed surface stress and no surface shear."""
    # split the layers at the depth asked for, so it is an interface of the stack
    pieces: list[ElasticLayer] = []
    top = 0.0
    split = -1
    for lay in layers:
        bottom = top + lay.thickness
        if top < depth < bottom:
            pieces.append(ElasticLayer(depth - top, lay.young, lay.poisson))
            split = len(pieces)
            pieces.append(ElasticLayer(bottom - depth, lay.young, lay.poisson))
        else:
            pieces.append(lay)
            if np.isclose(bottom, depth, rtol=0.0, atol=1e-12 * max(depth, 1.0)):
                split = len(pieces)
        top = bottom
    n = m.size
    last = pieces[-1]
    if np.isinf(last.thickness):
        basis = _decaying_basis(m, last)
        stack = pieces[:-1]
    else:
        if not rigid_base:
            raise ValueError("the last layer is finite: give rigid_base=True or an infinite one")
        basis = np.zeros((n, 4, 2))
        basis[:, 2, 0] = basis[:, 3, 1] = 1.0
        stack = pieces
    # carry the basis up; at the split remember it and the accumulated change of coordinates
    at_split = basis if split == len(stack) else None
    R_total = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
    for k in range(len(stack) - 1, -1, -1):
        lay = stack[k]
        # sub-steps of m h <= 20 at the largest m keep exp(m h) far from overflow
        n_sub = max(1, int(np.ceil(float(m.max()) * lay.thickness / 20.0)))
        P = expm(-_system(m, lay) * (lay.thickness / n_sub))
        for _ in range(n_sub):
            basis, R = np.linalg.qr(P @ basis)
            if at_split is not None:
                R_total = R @ R_total
        if k == split:
            at_split = basis
    assert at_split is not None
    # surface: T = 0, S = 1 for y(0) = basis R_total c
    M = (basis @ R_total)[:, 2:4, :]
    c = np.linalg.solve(M, np.broadcast_to(np.array([0.0, 1.0]), (n, 2))[..., None])
    return (at_split @ c)[:, 3, 0]


def layered_stress_zz_under_circle(
    r: ArrayLike,
    depth: float,
    layers: Sequence[ElasticLayer],
    pressure: float,
    radius: float,
    *,
    rigid_base: bool = False,
    nodes_per_panel: int = 12,
) -> FloatArray:
    """Vertical stress at ``depth`` under a uniformly loaded circle on bonded layers.

    Parameters
    ----------
    r
        Radial distances from the circle's centre, m; any shape.
    depth
        Depth below the surface, m (> 0); at an interface σ_zz is the same on both sides.
    layers
        The layers from the top down; the last one has ``thickness = inf`` (a half-space)
        unless ``rigid_base``.
    pressure
        Uniform pressure ``q`` on the circle, Pa, positive downward.
    radius
        Circle radius ``a``, m.
    rigid_base
        The last layer is finite and bonded to a rigid base at its bottom.
    nodes_per_panel
        Gauss–Legendre nodes per quadrature panel (a quarter period of ``J₁(m a)``).

    Returns
    -------
    numpy.ndarray
        σ_zz, Pa, **compression positive** (as :mod:`fetrack.analytical.soils`); shape of
        ``r``.
    """
    a = positive("radius", radius)
    z = positive("depth", depth)
    if not layers:
        raise ValueError("layers: at least one layer is needed")
    rr = np.asarray(r, dtype=np.float64)
    length = max(a, float(rr.max(initial=0.0)))
    m_max = 40.0 / z
    panel = 0.5 * np.pi / length
    n_panels = int(np.ceil(m_max / panel))
    xg, wg = np.polynomial.legendre.leggauss(nodes_per_panel)
    edges = np.arange(n_panels) * panel
    m = (edges[:, None] + 0.5 * panel * (xg[None, :] + 1.0)).ravel()
    w = np.tile(0.5 * panel * wg, n_panels)
    s = _interface_stress(m, layers, z, rigid_base)
    # σ_zz = ∫ S J₀(m r) m dm with S(m, 0) = −q a J₁(m a)/m: compression −σ_zz
    integrand = (w * s * j1(m * a))[None, :] * j0(np.outer(rr.ravel(), m))
    return (float(pressure) * a * integrand.sum(axis=1)).reshape(rr.shape)
