"""How many soil steps one track step could span if the track were sub-cycled (issue #15 item 1c).

In a sub-cycled mixed scheme the explicit soil takes ``m`` steps of ``h`` per implicit step
``H = m h``; the soil's inner steps need the implicit side's motion at times where it has not
been solved, so the implicit DOFs become explicit *in their coupling* to the explicit soil
(extrapolated or interpolated). A necessary condition for stability is then that each implicit
DOF, moving against the explicit side it is tied to, stays inside the explicit limit at ``H``:
``ω_i H ≤ 2`` with ``ω_i² ≤ Σ_j |K_ij| / m_i`` over its explicit neighbours ``j`` (a
Gershgorin bound): the lean concrete's nodes on the frost protection layer (``K_IE``), and the
track nodes on the sleeper–ballast / approach-slab springs whose other end is explicit. This
script prints those frequencies and the largest ``m`` they allow, for the quick and full
reference case.

It also checks the scheme itself on the smallest model that has the coupling: a track node
(mass ``m_t``) on an interface spring ``k`` to a soil node (mass ``m_s``) on a spring ``k_g`` to
the ground. Sub-cycled with ``m`` soil steps of Zhai's scheme (ψ = φ = 1/2) per average-
acceleration track step, the track extrapolated (``u + τ v + τ²/2 a``) for the inner soil
steps, the track solved at the end of the macro step with the spring implicit, as the run
does for ``m = 1``. The spectral radius of the map from one macro step to the next is printed
against ``ω_t h = √(k/m_t) h`` with the soil node at 0.8 of its own explicit limit.

Usage::

    .venv/bin/python benchmarks/subcycle_bound.py [--quick] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fetrack.case import Case
from fetrack.model.model import build_model
from fetrack.run.coupled import coupled_time_step
from fetrack.run.time_grid import time_grid
from fetrack.study.variants import quick_case

CASE = Path(__file__).resolve().parent.parent / "examples" / "combined_transition.toml"


PSI = PHI = 0.5  # Zhai's parameters (fetrack.integrators.zhai.ZhaiParameters defaults)


def _zhai_predict(u: float, v: float, a: float, a_prev: float, h: float) -> tuple[float, float]:
    return (
        u + h * v + (0.5 + PSI) * a * h * h - PSI * a_prev * h * h,
        v + (1.0 + PHI) * a * h - PHI * a_prev * h,
    )


def _macro_step(x: np.ndarray, m: int, mt: float, ms: float, k: float, kg: float) -> np.ndarray:
    """One macro step ``H = m h`` (``h = 1``) of the sub-cycled two-node model; the state is
    ``(u_t, v_t, a_t, u_s, v_s, a_s, a_s_prev)``."""
    ut, vt, at, us, vs, a_s, a_sp = (float(c) for c in x)
    h = 1.0
    for j in range(1, m):
        us, vs = _zhai_predict(us, vs, a_s, a_sp, h)
        tau = j * h
        ut_star = ut + tau * vt + 0.5 * tau * tau * at  # the track, not yet solved
        a_sp, a_s = a_s, (-kg * us - k * (us - ut_star)) / ms
    us, vs = _zhai_predict(us, vs, a_s, a_sp, h)
    big = m * h
    c0 = 4.0 / big**2
    ut1 = (mt * (c0 * ut + 4.0 / big * vt + at) + k * us) / (c0 * mt + k)
    at1 = c0 * (ut1 - ut) - 4.0 / big * vt - at
    vt1 = vt + 0.5 * big * (at + at1)
    a_sp, a_s = a_s, (-kg * us - k * (us - ut1)) / ms
    return np.array([ut1, vt1, at1, us, vs, a_s, a_sp])


def macro_radius(m: int, wt_h: float, soil_h: float = 1.6, share: float = 0.5) -> float:
    """Spectral radius of one macro step for ``ω_t h`` (track node on its spring), the soil
    node at ``ω_s h = soil_h`` of which ``share`` of ``ω_s²`` comes from the interface."""
    ms = 1.0
    k = share * soil_h**2 * ms
    kg = (1.0 - share) * soil_h**2 * ms
    mt = k / wt_h**2
    amp = np.column_stack([_macro_step(e, m, mt, ms, k, kg) for e in np.eye(7)])
    return float(np.max(np.abs(np.linalg.eigvals(amp))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", type=Path, help="also write the record here")
    args = parser.parse_args()
    case = Case.from_toml(CASE)
    if args.quick:
        case = quick_case(case)
    model = build_model(case)
    cm = model.coupled
    grid, _ = coupled_time_step(model, time_grid(model))
    h = grid.dt
    imp = cm.implicit_soil()
    out: dict[str, object] = {"variant": "quick" if args.quick else "full", "dt_s": h}
    if imp is not None and imp.n_dofs:
        k_ie = abs(imp.coupling_stiffness).sum(axis=1)
        w2 = np.asarray(k_ie).ravel() / imp.mass
        w = float(np.sqrt(w2.max()))
        out["lean_concrete_on_explicit_soil"] = {
            "omega_max_rad_s": w,
            "omega_h": w * h,
            "m_max": int(np.floor(2.0 / (w * h))),
            "coupled_dofs": int(np.count_nonzero(w2)),
        }
    itf = cm.interface
    explicit_side = np.asarray(itf.soil_dofs) >= 0
    if imp is not None and imp.n_dofs:
        explicit_side &= ~np.isin(itf.soil_dofs, imp.dofs)
    m_t = np.asarray(abs(cm.track.mass).sum(axis=1)).ravel()  # row sums: the lumped share
    k_t = np.bincount(
        itf.track_dofs[explicit_side], weights=itf.stiffness[explicit_side], minlength=m_t.size
    )
    on = k_t > 0
    w_t = np.sqrt(k_t[on] / m_t[on])
    out["track_on_explicit_springs"] = {
        "omega_max_rad_s": float(w_t.max()),
        "omega_h": float(w_t.max() * h),
        "m_max": int(np.floor(2.0 / (w_t.max() * h))),
        "rows": int(np.count_nonzero(explicit_side)),
    }
    w_h = out["track_on_explicit_springs"]["omega_h"]  # type: ignore[index]
    out["two_node_macro_radius"] = {
        f"m={m}": {
            f"wt_h={w:.3g}": macro_radius(m, w) for w in (0.1, 0.2, 0.4, float(w_h), 1.0, 1.5)
        }
        for m in (1, 2, 3)
    }
    out["steps"] = grid.n_steps
    print(json.dumps(out, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
