"""Envelopes of the layer stresses along the track (``[[stress_lines]]``).

:class:`StressLineTracker` holds the operators of the case's lines
(:func:`fetrack.model.stress_lines.build_stress_line`) and, per recorded state, updates per
sample point the extremes of σ_zz and of the principal stresses σ₁ (largest) and σ₃
(smallest), tension positive, of the solid displacement minus its value in the self-weight
state (so, like the envelopes along the rails, the stresses the traffic adds; the geostatic
and self-weight stresses are left out). The stress is elastic (``D B u``): a line in a layer
that yields in a Mohr–Coulomb run is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.case.stress_lines import StressBound, StressLine
from fetrack.errors import CaseError
from fetrack.mesh.solid import SolidMesh
from fetrack.model.model import Model
from fetrack.model.stress_lines import (
    StressLineOperator,
    build_stress_line,
    principal_stresses,
)

__all__ = ["StressLineEnvelope", "StressLineTracker", "line_positions", "stress_line_mesh"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StressLineEnvelope:
    """The extremes of one line over a run (Pa, tension positive) at ``x`` ``(n,)`` m,
    elevations ``z`` ``(n,)`` m; ``spec`` the case's line."""

    spec: StressLine
    x: FloatArray
    z: FloatArray
    sigma_zz_min: FloatArray
    sigma_zz_max: FloatArray
    sigma1_max: FloatArray
    sigma3_min: FloatArray

    def check(self) -> dict[str, Any]:
        """The line's entry of ``summary.json``: its largest compression and tension, and
        the allowable check (``passed``: ``None`` without an allowable)."""
        s = self.spec
        comp = -self.sigma_zz_min
        tens = self.sigma_zz_max
        i_c, i_t = int(np.nanargmax(comp)), int(np.nanargmax(tens))
        out: dict[str, Any] = {
            "name": s.label,
            "layer": s.layer,
            "depth_m": s.depth,
            "y_m": s.y,
            "n_points": int(self.x.size),
            "max_compression_sigma_zz_Pa": float(comp[i_c]),
            "x_of_max_compression_m": float(self.x[i_c]),
            "max_tension_sigma_zz_Pa": float(tens[i_t]),
            "x_of_max_tension_m": float(self.x[i_t]),
            "max_sigma1_Pa": float(np.nanmax(self.sigma1_max)),
            "min_sigma3_Pa": float(np.nanmin(self.sigma3_min)),
            "allowable_Pa": s.allowable,
            "bound": s.bound.value,
            "source": s.source,
            "passed": None,
            "check": None,
        }
        if s.allowable is not None:
            value = comp[i_c] if s.bound is StressBound.COMPRESSION else tens[i_t]
            passed = bool(value <= s.allowable)
            word = "compression" if s.bound is StressBound.COMPRESSION else "tension"
            out["passed"] = passed
            out["check"] = (
                f"{s.label} max {word} {value / 1e6:.3g} MPa "
                f"{'<=' if passed else '>'} {s.allowable / 1e6:.3g} MPa"
            )
        return out


def stress_line_mesh(model: Model) -> tuple[SolidMesh, dict[str, object]]:
    """The substructure mesh of ``model`` and its materials by name."""
    if model.coupled is not None:
        mesh = model.coupled.soil_mesh.mesh
    elif model.soil is not None:
        mesh = model.soil.mesh
    else:
        raise CaseError("stress_lines: the case has no substructure")
    return mesh, {name: model.case.material(name) for name in mesh.materials}


def line_positions(mesh: SolidMesh, spec: StressLine, where: str) -> FloatArray:
    """The sample positions along x: ``x_min`` to ``x_max`` (default the layer's extent
    along x, 1e-6 of it in from each end) every ``spacing`` (default the layer's median cell
    length along x), both ends included."""
    if spec.layer not in mesh.materials:
        raise CaseError(
            f"{where}.layer = '{spec.layer}' is not a material of the substructure mesh; its "
            f"materials: {list(mesh.materials)}"
        )
    cells = mesh.cells[mesh.cell_material == mesh.materials.index(spec.layer)]
    X = mesh.nodes[cells][:, :, 0]
    lo, hi = float(X.min()), float(X.max())
    inset = 1e-6 * (hi - lo)
    x0 = lo + inset if spec.x_min is None else spec.x_min
    x1 = hi - inset if spec.x_max is None else spec.x_max
    for name, v in (("x_min", x0), ("x_max", x1)):
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise CaseError(
                f"{where}.{name} = {v} m is outside the layer '{spec.layer}': allowed "
                f"{lo:g} to {hi:g} m"
            )
    step = spec.spacing if spec.spacing is not None else float(np.median(np.ptp(X, axis=1)))
    n = max(1, int(np.ceil((x1 - x0) / step - 1e-9)))
    return np.linspace(x0, x1, n + 1) if x1 > x0 else np.array([x0])


class StressLineTracker:
    """Running extremes of the case's stress lines (see the module docstring).

    Parameters
    ----------
    model
        A model with a substructure and ``case.stress_lines``.
    reference
        ``(n_s,)`` the solid displacement of the self-weight state (``None``: zero).
    """

    def __init__(self, model: Model, reference: FloatArray | None = None) -> None:
        mesh, mats = stress_line_mesh(model)
        self.specs = model.case.stress_lines
        self.operators: list[StressLineOperator] = []
        for i, spec in enumerate(self.specs):
            where = f"stress_lines[{i}]"
            if getattr(mats.get(spec.layer), "plastic", False):
                raise NotImplementedError(
                    f"{where}.layer = '{spec.layer}' has model = 'mohr_coulomb': stress lines "
                    "read the elastic stress D B u, not the plastic one (not implemented)"
                )
            x = line_positions(mesh, spec, where)
            self.operators.append(
                build_stress_line(
                    mesh, mats, layer=spec.layer, depth=spec.depth, y=spec.y, x=x, field=where
                )
            )
        self._reference = reference
        n = [op.x.size for op in self.operators]
        self.zz_min = [np.full(k, np.inf) for k in n]
        self.zz_max = [np.full(k, -np.inf) for k in n]
        self.s1_max = [np.full(k, -np.inf) for k in n]
        self.s3_min = [np.full(k, np.inf) for k in n]

    def update(self, soil_u: FloatArray) -> None:
        """Take the extremes of the state with solid displacement ``soil_u`` ``(n_s,)``."""
        u = soil_u if self._reference is None else soil_u - self._reference
        for k, op in enumerate(self.operators):
            s = op.stress(u)
            p = principal_stresses(s)
            np.minimum(self.zz_min[k], s[:, 2], out=self.zz_min[k])
            np.maximum(self.zz_max[k], s[:, 2], out=self.zz_max[k])
            np.maximum(self.s1_max[k], p[:, 2], out=self.s1_max[k])
            np.minimum(self.s3_min[k], p[:, 0], out=self.s3_min[k])

    def checkpoint_state(self) -> dict[str, Any]:
        """The running extremes (the operators are rebuilt from the case)."""
        return {
            "zz_min": list(self.zz_min),
            "zz_max": list(self.zz_max),
            "s1_max": list(self.s1_max),
            "s3_min": list(self.s3_min),
        }

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Put :meth:`checkpoint_state`'s extremes back."""
        for name in ("zz_min", "zz_max", "s1_max", "s3_min"):
            setattr(self, name, [np.array(a, dtype=np.float64) for a in state[name]])

    def envelopes(self) -> tuple[StressLineEnvelope, ...]:
        """The lines' extremes so far."""
        return tuple(
            StressLineEnvelope(
                spec,
                op.x,
                op.z,
                self.zz_min[k].copy(),
                self.zz_max[k].copy(),
                self.s1_max[k].copy(),
                self.s3_min[k].copy(),
            )
            for k, (spec, op) in enumerate(zip(self.specs, self.operators, strict=True))
        )
