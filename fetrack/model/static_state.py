"""The static states of a :class:`~fetrack.model.coupled.CoupledModel`.

:func:`static_solution` is the static equilibrium of track + soil with the interface's tension
cut-off (an active-set Newton method with a line search, :func:`static_active_set`), from
which a dynamic run starts; :func:`geostatic_state` the settlement of the substructure (the
soil and the approach slabs cast into it) under its own weight (the construction stage before
the track is laid). In both, the faces
that are only absorbing (dashpots) in a dynamic run are held fixed; viscoelastic faces carry
the static load through their springs (part of ``soil_stiffness``) and hold nothing.
The :class:`~fetrack.model.coupled.CoupledModel` methods of the same names call these.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import scipy.sparse as sp

    from fetrack.linsolve import Factorization
    from fetrack.model.coupled import CoupledModel, JointOperators

__all__ = [
    "bilateral_gap",
    "gap_load",
    "geostatic_displacement",
    "geostatic_state",
    "static_active_set",
    "static_solution",
]

FloatArray = NDArray[np.float64]


def bilateral_gap(model: CoupledModel) -> FloatArray:
    """``(m,)`` the gap of each bilateral normal row (0 on tension-free pairs and other
    rows), m: the rest offset ``u_t − u_s = −g`` of a bonded pair, a settlement of the
    substructure's top under it (``[settlement]``, :mod:`fetrack.model.track_on_soil`)."""
    itf = model.interface
    return np.where(itf.unilateral_pairs[itf.pair], 0.0, itf.row_gap)


def gap_load(model: CoupledModel) -> tuple[FloatArray, FloatArray]:
    """``(n_t,)``, ``(n_s,)`` the loads of the bilateral rows' gaps, N.

    The mixed integrator's row force on the track is ``P = −k (u_t − u_s + g)``
    (:mod:`fetrack.integrators.mixed_soil`): a bonded pair with a gap is a spring pre-stressed
    by ``k g``, ``−k g`` on the track row and ``+k g`` on the solid (spread with the tie's
    weights). The static states add these loads so that a dynamic run starts in equilibrium
    with the integrator's own rows. Tension-free pairs keep their gap as a separation (not
    counted here)."""
    itf = model.interface
    p = -itf.stiffness * bilateral_gap(model)
    f_t = np.zeros(model.track.n_dofs)
    f_s = np.zeros(model.n_soil)
    if not np.any(p):
        return f_t, f_s
    if itf.track_partner is not None and np.any((itf.track_partner >= 0) & (p != 0)):
        raise NotImplementedError("a gap on an interface row between two track DOFs")
    np.add.at(f_t, itf.track_dofs, p)
    return f_t, itf.soil_scatter(-p, model.n_soil)


def static_solution(
    model: CoupledModel,
    track_load: FloatArray,
    soil_load: FloatArray,
    joint: JointOperators | None = None,
    factorization: Factorization | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Static equilibrium of track + soil, ``K_joint u = f``, with the tension cut-off.

    Tension-free pairs (``interface.unilateral``) that the bilateral solution puts in
    tension are opened, and open pairs that would penetrate are closed again, until the
    contact set no longer changes (Newton's method with a line search,
    :func:`static_active_set`). The dynamic run that starts from this state finds the same
    set open.

    Parameters
    ----------
    model
        The track, soil and interface.
    track_load, soil_load
        ``(n_t,)`` and ``(n_s,)`` loads, N (e.g. ``track.gravity``, ``soil_gravity``).
    joint, factorization
        ``joint_operators(static=True)`` and a factorisation of its stiffness, to reuse
        them (both or neither).

    Returns
    -------
    u_track, u_soil, held_reactions
        ``(n_t,)``, ``(n_s,)`` displacements (m) and ``(n_s,)`` the reactions of the DOFs
        held statically but free in a dynamic run (absorbing faces), N: add them to the
        soil's load of the dynamic run so that it starts in equilibrium.

    Raises
    ------
    SolverError
        The contact set does not settle in 100 passes.
    """
    from fetrack.linsolve import factorize

    gap_t, gap_s = gap_load(model)
    track_load = np.asarray(track_load) + gap_t
    soil_load = np.asarray(soil_load) + gap_s
    if joint is None or factorization is None:
        joint = model.joint_operators(static=True)
        with factorize(joint.stiffness, symmetric=True) as fact:
            ut, us, closed = static_active_set(model, joint, fact, track_load, soil_load)
    else:
        ut, us, closed = static_active_set(model, joint, factorization, track_load, soil_load)
    itf = model.interface
    f_int = np.zeros(model.n_soil)
    if itf.soil_tie is not None:
        rel = ut[itf.track_dofs] - itf.soil_side(us)
        f_int = itf.soil_scatter(np.where(closed, itf.stiffness * rel, 0.0), model.n_soil)
    else:
        rel = ut[itf.track_dofs] - us[itf.soil_dofs]
        np.add.at(f_int, itf.soil_dofs, np.where(closed, itf.stiffness * rel, 0.0))
    reaction = model.soil_stiffness @ us - np.asarray(soil_load) - f_int
    held = np.zeros(model.n_soil)
    extra = np.setdiff1d(model.fixed_static, model.fixed_dynamic)
    held[extra] = reaction[extra]
    return ut, us, held


def static_active_set(
    model: CoupledModel,
    joint: JointOperators,
    fact: Factorization,
    track_load: FloatArray,
    soil_load: FloatArray,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Displacements and the closed interface rows ``(m,)`` of the static state of
    ``model`` (``joint``: its static joint operators, ``fact`` their factorisation).

    The tension-free springs make the static problem the minimum of the convex, piecewise
    quadratic energy ``Π(u) = ½ uᵀK u − fᵀu − Σ_open ½ k g²`` (``g`` the separation of a
    normal row; the joint ``K`` holds every spring). Newton's method with the contact set
    of the current iterate (a factorisation without the open springs) and a backtracking
    line search on ``Π`` converges; without the line search it can cycle. Without any
    pair in tension (the usual case under self-weight) the first solve is the answer.
    """
    from fetrack.errors import SolverError

    itf = model.interface
    solve = fact.solve
    f = joint.join(track_load, soil_load)
    y = solve(f)
    free_pair = itf.unilateral_pairs
    if not free_pair.any():
        ut, us = joint.split(y, model.n_soil)
        return ut, us, np.ones(itf.n_rows, dtype=bool)
    pos = np.full(model.n_soil, -1, dtype=np.int64)
    pos[joint.soil_free] = joint.n_track + np.arange(joint.soil_free.size)
    normal = np.flatnonzero(itf.normal)
    normal = normal[np.argsort(itf.pair[normal])]  # the normal row of each pair
    # only the normal rows open here: a lifted sleeper would otherwise have no horizontal
    # support at all, a mechanism of the static problem (the dynamic run opens every row;
    # its mass keeps it regular); under vertical loads the horizontal rows carry ~nothing.
    d, q, k = itf.track_dofs[normal], pos[itf.soil_dofs[normal]], itf.stiffness[normal]
    # an open normal row keeps 1e-6 of its spring: a sleeper lifted off all its pairs
    # would otherwise roll freely about its pad, another mechanism of the static problem
    k = (1.0 - 1e-6) * k
    inside = q >= 0
    n_joint = joint.stiffness.shape[0]
    # a tie (user mesh): each normal row's b = e_track − Σ w e_solid on the joint DOFs
    tied = None if itf.soil_tie is None else _tie_rows(itf.soil_tie[normal], d, pos, n_joint)

    def separation(u: FloatArray) -> FloatArray:
        if tied is not None:
            return np.asarray(tied @ u, dtype=np.float64)
        return u[d] - np.where(inside, u[np.maximum(q, 0)], 0.0)

    def solve_open(is_open: NDArray[np.bool_]) -> FloatArray:
        rows = np.flatnonzero(is_open)
        if not rows.size:
            return y
        # a new factorisation without the open springs: exact and well conditioned (a
        # Woodbury update on the one factorisation loses digits here, the removed
        # penalty springs being much stiffer than what is left)
        import scipy.sparse as sp

        from fetrack.integrators.open_rows import rows_matrix
        from fetrack.linsolve import factorize

        if tied is not None:
            b = tied[rows]
            removed = sp.csr_matrix(b.T @ sp.diags(k[rows]) @ b)
        else:
            removed = rows_matrix(d[rows], q[rows], k[rows], n_joint)
        reduced = joint.stiffness - removed
        with factorize(reduced.tocsr(), symmetric=True) as refact:
            return np.asarray(refact.solve(f))

    K = joint.stiffness
    u = y
    for _ in range(100):
        g = separation(u)
        is_open = free_pair & (g > 0.0)
        trial = solve_open(is_open)
        if np.array_equal(free_pair & (separation(trial) > 0.0), is_open):
            ut, us = joint.split(trial, model.n_soil)
            closed = np.ones(itf.n_rows, dtype=bool)
            closed[normal[is_open]] = False
            return ut, us, closed
        step = trial - u
        h = separation(step)
        kp = K @ step
        lin, quad = float(u @ kp - f @ step), float(step @ kp)
        kf = k[free_pair]

        def energy(
            alpha: float,
            g: FloatArray = g,
            h: FloatArray = h,
            lin: float = lin,
            quad: float = quad,
            kf: FloatArray = kf,
        ) -> float:
            sep = np.maximum(g + alpha * h, 0.0)[free_pair]
            return alpha * lin + 0.5 * alpha**2 * quad - 0.5 * float(kf @ sep**2)

        base = energy(0.0)
        slope = lin - float(kf @ (np.maximum(g, 0.0) * h)[free_pair])  # dΠ/dα at 0, < 0
        alpha = 1.0
        while energy(alpha) > base + 1e-4 * alpha * slope and alpha > 1e-8:
            alpha *= 0.5
        u = u + alpha * step
    raise SolverError("static initial state: the interface contact set did not settle")


def _tie_rows(
    tie: sp.csr_matrix, d: NDArray[np.int64], pos: NDArray[np.int64], n: int
) -> sp.csr_matrix:
    """``(r, n)`` the rows ``b = e_d − Σ w e_solid`` of tied interface rows on the joint
    DOFs (``pos``: joint index of each solid DOF, −1 where held; held DOFs drop out)."""
    import scipy.sparse as sp

    t = sp.coo_matrix(tie)
    j = pos[t.col]
    keep = j >= 0
    r = np.arange(d.size)
    return sp.csr_matrix(
        (
            np.concatenate([np.ones(d.size), -t.data[keep]]),
            (np.concatenate([r, t.row[keep]]), np.concatenate([d, j[keep]])),
        ),
        shape=(d.size, n),
    )


def geostatic_displacement(model: CoupledModel) -> FloatArray:
    """``(n_s,)`` settlement of the substructure under its self-weight, m: the soil part of
    :func:`geostatic_state`."""
    return geostatic_state(model)[1]


def geostatic_state(model: CoupledModel) -> tuple[FloatArray, FloatArray]:
    """The geostatic stage: the substructure — the solid and the embedded slabs
    (:mod:`fetrack.model.embedded_slab`) — settled under its own weight (static supports:
    the absorbing faces held).

    Construction staging: the soil, with the approach slabs cast into it, settles under its
    own weight before the track is laid, so this field loads neither the sleepers' interface
    nor the track; the case-file runs add it to the soil stress probes only
    (``analysis.gravity``). The system is the solid, the slabs' grillages
    (``model.embedded_dofs`` of the track's stiffness) and the slabs' own interface pairs;
    the load the solid's weight and the slabs' (``model.embedded_gravity``: their density
    minus that of the soil they replace).

    Returns
    -------
    u_track, u_soil
        ``(n_t,)`` (non-zero on the embedded slabs' DOFs only) and ``(n_s,)``, m.
    """
    import scipy.sparse as sp

    from fetrack.linsolve import factorize
    from fetrack.model.substructure import solve_static

    n_t, n_s = model.track.n_dofs, model.n_soil
    slab = model.embedded_dofs
    if not slab.size or model.embedded_gravity is None:
        return np.zeros(n_t), solve_static(
            model.soil_stiffness, model.soil_gravity, model.fixed_static
        )
    itf = model.interface
    free = np.setdiff1d(np.arange(n_s), model.fixed_static)
    local = np.full(n_t, -1, dtype=np.int64)
    local[slab] = np.arange(slab.size)
    pos = np.full(n_s, -1, dtype=np.int64)
    pos[free] = slab.size + np.arange(free.size)
    rows = np.flatnonzero(local[itf.track_dofs] >= 0)  # the slabs' own pairs
    d, q, k = local[itf.track_dofs[rows]], pos[itf.soil_dofs[rows]], itf.stiffness[rows]
    inside = q >= 0
    r = np.concatenate([d, q[inside], d[inside], q[inside]])
    c = np.concatenate([d, q[inside], q[inside], d[inside]])
    v = np.concatenate([k, k[inside], -k[inside], -k[inside]])
    n = slab.size + free.size
    K = sp.block_diag(
        [model.track.stiffness[slab][:, slab], model.soil_stiffness[free][:, free]], format="csr"
    ) + sp.csr_matrix((v, (r, c)), shape=(n, n))
    f = np.concatenate([model.embedded_gravity[slab], model.soil_gravity[free]])
    with factorize(K.tocsr(), symmetric=True) as fact:
        y = np.asarray(fact.solve(f))
    u_t = np.zeros(n_t)
    u_t[slab] = y[: slab.size]
    u_s = np.zeros(n_s)
    u_s[free] = y[slab.size :]
    return u_t, u_s
