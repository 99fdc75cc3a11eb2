"""Envelopes of a run: the extremes along each rail of the track's and the wheels' indices.

:class:`EnvelopeTracker` folds every step of a run into running minima and maxima at the rail
nodes (``rail.uz``, ``rail.az``, ``wheel.force``, ``wheel.lift``) or seats (``pad.force``,
``sleeper.az``, ``ballast.az``, ``subgrade.stress``); the wheel quantities are kept per
wheel, since wheels of different static loads in one envelope would show which wheel passed
rather than the track. :func:`fetrack.post.transition.visited` tells which nodes a wheel or a
moving load passed over.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Envelope as EnvelopeSpec
from fetrack.case import Quantity
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.model.model import Model
from fetrack.run.result import Envelope

__all__ = ["EnvelopeTracker"]

_Kind = str
"""What an envelope reads: ``uz``/``az`` (rail nodes' DOFs ``(n,)``), ``pad`` (the pads'
rail DOFs, support DOFs, k, c), ``sleeper`` (the seats' support DOFs, -1: none),
``ballast``/``subgrade`` (:class:`~fetrack.run.ballast_probes.SeatBlocks`), ``force``/``lift``
(per wheel, nothing to read from the track)."""

_WHEEL_KINDS = ("force", "lift")


def _spec(
    model: Model, i: int, env: EnvelopeSpec
) -> tuple[EnvelopeSpec, NDArray[np.float64], Any, _Kind]:
    """What envelope ``i`` reads and where along x.

    Raises
    ------
    CaseError
        A wheel envelope without a vehicle; a sleeper envelope on a rail without sleepers; a
        ballast envelope on a rail without ballast blocks, or ``subgrade.stress`` on a
        [substructure] (whose solid replaces the subgrade springs).
    """
    q = env.quantity
    where = f"envelopes[{i}].quantity = '{q.value}'"
    line = model.rail(env.rail)
    if q in (Quantity.RAIL_UZ, Quantity.RAIL_AZ):
        kind = "uz" if q is Quantity.RAIL_UZ else "az"
        return env, line.x, model.node_dof(line.nodes, Dof.UZ), kind
    if q in (Quantity.WHEEL_FORCE, Quantity.WHEEL_LIFT):
        if model.case.vehicle is None:
            raise CaseError(f"{where} needs a [vehicle] (the wheels it follows)")
        return env, line.x, None, "force" if q is Quantity.WHEEL_FORCE else "lift"
    support = np.asarray(line.seat_support, dtype=np.int64)
    if q is Quantity.SLEEPER_AZ:
        if not np.any(support >= 0):
            raise CaseError(
                f"{where} on the {env.rail} rail, but its seats are all on a rigid base (no "
                "sleeper or slab)"
            )
        dofs = np.where(support >= 0, model.node_dof(np.maximum(support, 0), Dof.UZ), -1)
        return env, line.seat_x, dofs, "sleeper"
    if q in (Quantity.BALLAST_AZ, Quantity.SUBGRADE_STRESS):
        from fetrack.run.ballast_probes import seat_blocks

        if q is Quantity.SUBGRADE_STRESS and model.coupled is not None:
            raise CaseError(
                f"{where}: on a [substructure] the solid is the subgrade; probe soil.sigma_zz "
                "at its top instead"
            )
        blocks = seat_blocks(model, support, np.asarray(line.seat_x, dtype=np.float64))
        if not np.any(blocks.dof >= 0):
            raise CaseError(
                f"{where} on the {env.rail} rail, but none of its seats is on ballast blocks "
                "([segments.ballast])"
            )
        return env, line.seat_x, blocks, "ballast" if q is Quantity.BALLAST_AZ else "subgrade"
    assert model.mesh is not None  # a model with rails has a track mesh
    pads = model.mesh.spring_group("railpads")
    idx = line.seat_pad
    rd = model.node_dof(pads.node_a[idx], Dof.UZ)
    sb = pads.node_b[idx]
    sd = np.where(sb >= 0, model.node_dof(np.maximum(sb, 0), Dof.UZ), -1)
    k = pads.stiffness[idx, pads.column(Dof.UZ)]
    c = pads.damping[idx, pads.column(Dof.UZ)]
    return env, line.seat_x, (rd, sd, k, c), "pad"


class EnvelopeTracker:
    """Running min/max along each rail of the track's and the wheels' indices.

    ``rail.uz`` and ``rail.az`` are tracked at the rail nodes, ``pad.force``, ``sleeper.az``,
    ``ballast.az`` and ``subgrade.stress`` at the rail seats (NaN at seats without a sleeper or
    a block), from the track state of every step; displacements and forces are measured from
    :attr:`reference` when set: the runs pass the track's self-weight state, so that the
    envelopes are traffic-induced, as an LVDT or a pressure cell zeroed before the train would
    see them (:mod:`fetrack.run.traffic`). ``wheel.force`` and ``wheel.lift``
    (``max(0, −δ)``, m) are tracked at the rail nodes from each wheel running on that rail,
    one envelope per wheel (:meth:`update` with ``wheel_x``, ``wheel_force``, ``wheel_rails``
    and, for the lift, ``wheel_compression``; the names come from ``wheels``, else
    ``wheel0``, ``wheel1`` …). Binning of a wheel's value onto the nodes, per step:

    - the force of the step is given to the rail node nearest the wheel (if the wheel is on
      the rail, ``x_first <= x <= x_last``; midway between two nodes, to both): each node's
      value is the extreme of the samples taken while the wheel was nearer to it than to any
      other node;
    - the nodes strictly between the wheel's previous and current positions get the force
      interpolated linearly in x between the two samples (only when both positions are on the
      rail; a wheel entering or leaving the rail gives the nodes it passed its on-rail sample),
      so that no node is skipped when a step travels more than one element.

    Interpolated values lie between two samples, so the extreme of the envelope over x is the
    extreme of the sampled forces while the wheel was on the rail.

    The wheels' binning runs compiled (:func:`fetrack.kernels.envelopes.fold_wheels`);
    ``compiled = False`` runs its numpy/Python reference (the same numbers, bit for bit).

    Raises
    ------
    CaseError
        A quantity the model cannot give (:func:`_spec`).
    """

    def __init__(
        self,
        model: Model,
        reference: NDArray[np.float64] | None = None,
        wheels: Sequence[tuple[str, str]] | None = None,
        compiled: bool = True,
    ) -> None:
        self.compiled = compiled
        # (spec, x (n,) m, what to read, kind): see _Kind
        self.specs: list[tuple[EnvelopeSpec, NDArray[np.float64], Any, _Kind]] = []
        for i, env in enumerate(model.case.envelopes):
            self.specs.append(_spec(model, i, env))
        # wheel quantities: one row per wheel on the envelope's rail, set up with the wheels
        self.wheels: list[tuple[str, str]] | None = None
        self.rows: list[list[int] | None] = [None] * len(self.specs)
        self._wheel_rows: dict[int, NDArray[np.int64]] = {}
        self.lo = [np.full(s[1].size, np.inf) for s in self.specs]
        self.hi = [np.full(s[1].size, -np.inf) for s in self.specs]
        if wheels is not None:
            self._set_wheels(list(wheels))
        self._last_wheels: dict[_Kind, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        # displacements and forces are measured from this track displacement (the self-weight
        # state: what a sensor zeroed before the train sees); None: from the geometry
        self.reference = reference

    def _set_wheels(self, wheels: list[tuple[str, str]]) -> None:
        """``wheels``: ``(name, rail)`` of each wheel, in the order of the wheel arrays."""
        self.wheels = wheels
        for i, (env, x, _, kind) in enumerate(self.specs):
            if kind in _WHEEL_KINDS:
                rows = [j for j, (_, rail) in enumerate(wheels) if rail == env.rail]
                self.rows[i] = rows
                self._wheel_rows[i] = np.array(rows, dtype=np.int64)
                self.lo[i] = np.full((len(rows), x.size), np.inf)
                self.hi[i] = np.full((len(rows), x.size), -np.inf)

    def update(
        self,
        u: NDArray[np.float64],
        v: NDArray[np.float64],
        wheel_x: NDArray[np.float64] | None = None,
        wheel_force: NDArray[np.float64] | None = None,
        wheel_rails: Sequence[str] | None = None,
        a: NDArray[np.float64] | None = None,
        wheel_compression: NDArray[np.float64] | None = None,
    ) -> None:
        """Fold one step into the envelopes.

        Parameters
        ----------
        u, v
            Reduced track displacement and velocity ``(n_dofs,)``, m and m/s.
        wheel_x
            Wheel positions along x ``(w,)``, m (with a vehicle).
        wheel_force
            Wheel–rail contact forces ``(w,)``, N, compression positive.
        wheel_rails
            Rail name of each wheel (``left``/``right``), length ``w``.
        a
            Reduced track acceleration ``(n_dofs,)``, m/s²; ``None``: zero (a static state).
        wheel_compression
            Hertz compressions ``δ`` ``(w,)``, m (the lift is ``max(0, −δ)``); ``None``: the
            ``wheel.lift`` envelopes are not updated.
        """
        values: dict[str, NDArray[np.float64]] = {}
        xs = None
        if wheel_x is not None and wheel_force is not None and wheel_rails is not None:
            if self.wheels is None:
                self._set_wheels([(f"wheel{j}", str(r)) for j, r in enumerate(wheel_rails)])
            xs = np.asarray(wheel_x, dtype=np.float64).copy()
            values["force"] = np.asarray(wheel_force, dtype=np.float64).copy()
            if wheel_compression is not None:
                delta = np.asarray(wheel_compression, dtype=np.float64)
                values["lift"] = np.maximum(0.0, -delta)
        uu = u if self.reference is None else u - self.reference
        acc = np.zeros_like(u) if a is None else a
        for i, (_, x, read, kind) in enumerate(self.specs):
            if kind in _WHEEL_KINDS:
                if xs is not None and kind in values:
                    self._update_wheels(i, x, kind, (xs, values[kind]))
                continue
            if kind == "uz" or kind == "az":
                vec = uu if kind == "uz" else acc
                vals = np.where(read >= 0, vec[np.maximum(read, 0)], 0.0)
            elif kind == "sleeper":
                vals = np.where(read >= 0, acc[np.maximum(read, 0)], np.nan)
            elif kind == "ballast":
                vals = read.value(acc)
            elif kind == "subgrade":
                vals = read.stress(uu, v)
            else:
                rd, sd, k, c = read
                us = np.where(sd >= 0, uu[np.maximum(sd, 0)], 0.0)
                vs = np.where(sd >= 0, v[np.maximum(sd, 0)], 0.0)
                vals = k * (us - uu[rd]) + c * (vs - v[rd])
            np.minimum(self.lo[i], vals, out=self.lo[i])
            np.maximum(self.hi[i], vals, out=self.hi[i])
        if xs is not None:
            for kind, vals in values.items():
                self._last_wheels[kind] = (xs, vals)

    def _update_wheels(
        self,
        i: int,
        x: NDArray[np.float64],
        kind: str,
        wheels: tuple[NDArray[np.float64], NDArray[np.float64]],
    ) -> None:
        xs, fs = wheels
        last_wheels = self._last_wheels.get(kind)
        if self.compiled:
            from fetrack.kernels.envelopes import fold_wheels

            rows = self._wheel_rows.get(i, np.zeros(0, dtype=np.int64))
            prev_x, prev_f = (xs, fs) if last_wheels is None else last_wheels
            fold_wheels(
                x, self.lo[i], self.hi[i], rows, xs, fs, prev_x, prev_f, last_wheels is not None
            )
            return
        first, last = float(x[0]), float(x[-1])
        # every wheel's node and swept stretch at once (the loop below only folds them in)
        node_after = np.searchsorted(x, xs)
        if last_wheels is not None:
            xp_all = np.asarray(last_wheels[0], dtype=np.float64)
            fp_all = np.asarray(last_wheels[1], dtype=np.float64)
            starts = np.searchsorted(x, np.minimum(xp_all, xs), side="right")
            stops = np.searchsorted(x, np.maximum(xp_all, xs))
        for row, j in enumerate(self.rows[i] or ()):
            lo, hi = self.lo[i][row], self.hi[i][row]
            xc, fc = float(xs[j]), float(fs[j])
            on_c = first <= xc <= last
            if on_c:
                k = int(node_after[j])
                # the nearer node; midway (to 1e-9 m) both, whichever way the wheel travels
                excess = (x[k] - xc) - (xc - x[k - 1]) if k > 0 else -np.inf
                nodes = (k - 1, k) if abs(excess) <= 1e-9 else (k - 1,) if excess > 0 else (k,)
                for n in nodes:
                    lo[n], hi[n] = min(lo[n], fc), max(hi[n], fc)
            if last_wheels is None:
                continue
            xp, fp = float(xp_all[j]), float(fp_all[j])
            on_p = first <= xp <= last
            if xp == xc or not (on_p or on_c):
                continue
            sel = slice(int(starts[j]), int(stops[j]))
            if sel.stop <= sel.start:
                continue
            if on_p and on_c:
                vals = fp + (fc - fp) * (x[sel] - xp) / (xc - xp)
            else:
                vals = np.full(sel.stop - sel.start, fc if on_c else fp)
            np.minimum(lo[sel], vals, out=lo[sel])
            np.maximum(hi[sel], vals, out=hi[sel])

    def envelopes(self) -> tuple[Envelope, ...]:
        """The envelopes so far, one per wheel for ``wheel.force`` and ``wheel.lift``; points
        never reached (a wheel that did not pass) are NaN."""
        from fetrack.case import QUANTITY_UNITS

        out: list[Envelope] = []
        for i, ((env, x, _, kind), lo, hi) in enumerate(
            zip(self.specs, self.lo, self.hi, strict=True)
        ):
            unit = QUANTITY_UNITS[env.quantity]
            parts: list[tuple[str | None, NDArray[np.float64], NDArray[np.float64]]]
            if kind in _WHEEL_KINDS:
                rows = self.rows[i] or []
                names = [self.wheels[j][0] for j in rows] if self.wheels else []
                parts = [(name, lo[r], hi[r]) for r, name in enumerate(names)]
            else:
                parts = [(None, lo, hi)]
            out += [
                Envelope(
                    quantity=env.quantity.value,
                    rail=env.rail,
                    unit=unit,
                    x=x,
                    minimum=np.where(np.isfinite(a), a, np.nan),
                    maximum=np.where(np.isfinite(b), b, np.nan),
                    wheel=name,
                )
                for name, a, b in parts
            ]
        return tuple(out)
