"""A bridge support's settlement history in time (``settlements[i].history``, seed 003 eq. 11
with the base's velocity in the dashpot: ``F = C (ż + ḋ) + K (z + d)``, z up).

- Closed form: one girder, stiff in bending, on a spring–dashpot at each end; the end support
  settles along a piecewise linear ``d(t)``. The girder is a rigid body whose bounce and pitch
  decouple (equal end springs): with ``y = −d/2`` the centre's bounce obeys
  ``M z̈ + 2c ż + 2k z = 2c ẏ + 2k y`` and the end's pitch displacement ``φ = θ L/2`` the same
  with the mass ``4J/L² = M/3``. Each is a damped oscillator on a moving base: ``z = y + w``,
  ``ẅ + 2ζω ẇ + ω² w = −ÿ``, and ``ÿ`` of a piecewise linear base is a train of impulses (the
  slope changes ``Δs_j`` at the knots ``t_j``), so ``w = −Σ Δs_j e^{−ζω τ} sin(ω_d τ)/ω_d``,
  ``τ = t − t_j > 0``. Written here, from the equations above; the girder's deck probes are
  compared with ``z + φ (2ξ/L)`` (ξ from the girder's centre). The damping is heavy (ζ = 0.2 in
  bounce), so that leaving the dashpot's ``C ḋ`` out would lag the girder by ``c ḋ / k``: ~5 %.
- Quasi-static on piers: the same girder on pier springs (the settlement lowers the pier
  spring's base), a ramp held until the vibration has decayed, ends at the static state of
  the same girder with ``value`` = the ramp's end.
- Quasi-static: the example bridge (seed 003, 24 m girders), its middle support settled by
  10 mm along a slow ramp in a dynamic run, ends at the static settled state of
  ``value = 0.010`` (the existing static solution).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fetrack.case import Case
from fetrack.model import build_model
from fetrack.run.analysis import run_dynamic, run_static

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples/seed003_bridge.toml"

LENGTH, GAP = 32.6, 0.1
AREA, YOUNG, DENSITY = 8.83, 3.55e10, 2500.0
INERTIA = 1.0e3  # m⁴: the girder's first bending mode 29x the pitch frequency (a rigid body)
MASS = AREA * DENSITY * LENGTH  # kg
SPRING = 1.0e8  # N/m per girder end
DAMPING = 2.4e6  # N s/m per girder end: ζ = c / sqrt(2 k M) = 0.2 in bounce
START = 0.5 * GAP
HISTORY = ((0.05, 0.0), (0.35, 0.010), (0.60, 0.004))  # s, m (down positive)
T_END, DT = 1.2, 1.0e-3
XS = (START + 0.5, START + 0.25 * LENGTH, START + 0.5 * LENGTH, START + LENGTH - 0.5)


def _girder_case(
    settlement: dict | None = None, piers: dict | None = None, t_end: float = T_END
) -> Case:
    """One girder (bearings at its ends) under a track that carries nothing: a weightless,
    almost flexible rail and stack layer on stiff pads and a stiff deck layer; support 1
    settles along ``HISTORY`` unless ``settlement`` says otherwise."""
    settlement = settlement or {"pier": 1, "history": [list(r) for r in HISTORY]}
    return Case.from_dict(
        {
            "name": "settling-girder",
            "analysis": {
                "type": "dynamic",
                "gravity": True,
                "t_end": t_end,
                "dt": DT,
                "initial_state": "static",
            },
            "materials": [
                {"name": "girder", "E": YOUNG, "nu": 0.2, "rho": DENSITY},
                {"name": "limp", "E": 1e3, "nu": 0.2, "rho": 1e-6},
            ],
            "rail": {
                "section": {"E": 2.1e11, "A": 1e-4, "Iy": 5e-8, "Iz": 5e-8, "rho": 1e-3},
                "element_length": 0.25,
                "count": 1,
                "ends": "free",
            },
            "railpads": {"k": 1e11},
            "segments": [
                {
                    "name": "bridge",
                    "type": "layered",
                    "x0": 0.0,
                    "x1": LENGTH + GAP,
                    "rail_seat_spacing": 0.5,
                    "stack": {
                        "element_length": 0.25,
                        "layers": [
                            {
                                "name": "limp",
                                "width": 1.0,
                                "thickness": 0.01,
                                "material": "limp",
                                "below": {"stiffness": 1e13},
                            }
                        ],
                    },
                    "bridge": {
                        "gap": GAP,
                        "girder": {
                            "length": LENGTH,
                            "area": AREA,
                            "second_moment": INERTIA,
                            "material": "girder",
                        },
                        "bearings": {"stiffness": SPRING, "damping": DAMPING},
                        "piers": piers or {},
                        "settlements": [settlement],
                    },
                }
            ],
            "probes": [
                {"name": f"deck{i}", "quantity": "deck.uz", "x": x} for i, x in enumerate(XS)
            ],
        }
    )


def _oscillator_on_moving_base(
    t: np.ndarray, mass: float, k: float, c: float, knots: tuple[tuple[float, float], ...]
) -> np.ndarray:
    """``x(t)`` of ``m ẍ + c ẋ + k x = c ẏ + k y`` at rest at ``y(0) = 0``, ``y`` piecewise
    linear through ``knots`` (held outside): ``x = y + w``, ``w`` the free vibrations after
    each knot's impulse ``−Δs_j`` (see the module docstring)."""
    times = np.array([r[0] for r in knots])
    ys = np.array([r[1] for r in knots])
    slopes = np.concatenate([[0.0], np.diff(ys) / np.diff(times), [0.0]])
    omega = np.sqrt(k / mass)
    zeta = c / (2.0 * np.sqrt(k * mass))
    omega_d = omega * np.sqrt(1.0 - zeta**2)
    x = np.interp(t, times, ys)
    for tj, ds in zip(times, np.diff(slopes), strict=True):
        tau = np.clip(t - tj, 0.0, None)
        x -= ds * np.exp(-zeta * omega * tau) * np.sin(omega_d * tau) / omega_d
    return x


def test_rigid_girder_on_settling_bearings(verification):
    result = run_dynamic(build_model(_girder_case()))
    t = result.time
    base = tuple((tj, -0.5 * dj) for tj, dj in HISTORY)  # y = −d/2, z up
    bounce = _oscillator_on_moving_base(t, MASS, 2 * SPRING, 2 * DAMPING, base)
    pitch = _oscillator_on_moving_base(t, MASS / 3.0, 2 * SPRING, 2 * DAMPING, base)
    centre = START + 0.5 * LENGTH
    worst = 0.0
    for i, x in enumerate(XS):
        got = result.probe(f"deck{i}") - result.probe(f"deck{i}")[0]
        ref = bounce + pitch * (2.0 * (x - centre) / LENGTH)
        worst = max(worst, float(np.max(np.abs(got - ref)) / np.max(np.abs(ref))))
    # the reference is not the quasi-static tilt: the overshoot is there to be matched
    quasi = -np.interp(t, *zip(*HISTORY, strict=True)) * (XS[-1] - START) / LENGTH
    ref_end = bounce + pitch * (2.0 * (XS[-1] - centre) / LENGTH)
    assert np.max(np.abs(ref_end - quasi)) > 0.05 * np.max(np.abs(quasi))
    assert worst < 0.005
    verification.record(
        component="bridge support settlement history (seed 003 eq. 11)",
        reference="rigid girder on two spring-dashpots, bounce and pitch oscillators on a "
        "piecewise linear base motion, closed form",
        quantity="deck displacement histories at four points, max error / peak",
        measured_error=worst,
        tolerance=0.005,
    )


@pytest.mark.slow
def test_slow_ramp_ends_at_the_static_settled_state(verification):
    """10 mm over 1 s (after 0.1 s at rest), held for 2.9 s: rail, pads and deck at the end
    against the static solution of ``value = 0.010``, to 1e-4 of the settlement's change. The
    example's bearings are overdamped (c/k = 0.1 s); the slowest creep after the ramp, the
    bearing dashpots against the softer track over the neighbouring supports, decays with
    ~0.35 s (measured: 2e-3 of the change left at 2.5 s, 6e-6 at 4 s)."""
    base = Case.from_toml(EXAMPLE)
    probes = [
        {"name": "rail", "quantity": "rail.uz", "x": 98.8},
        {"name": "rail_next", "quantity": "rail.uz", "x": 74.1},
        {"name": "pad", "quantity": "pad.force", "x": 98.8},
        {"name": "pad_next", "quantity": "pad.force", "x": 74.1},  # support 3
        {"name": "deck", "quantity": "deck.uz", "x": 86.45},  # girder 3's mid-span
    ]
    settled = run_static(build_model(base.with_values({"probes": probes})))
    level = run_static(
        build_model(
            base.with_values(
                {"probes": probes, "segments[bridge].bridge.settlements[0].value": 0.0}
            )
        )
    )
    ramp = base.with_values(
        {
            "probes": probes,
            "analysis": {
                "type": "dynamic",
                "gravity": True,
                "t_end": 4.0,
                "dt": 1e-2,
                "initial_state": "static",
            },
            "segments[bridge].bridge.settlements[0]": {
                "pier": 4,
                "history": [[0.1, 0.0], [1.1, 0.010]],
            },
        }
    )
    dynamic = run_dynamic(build_model(ramp))
    worst = 0.0
    for p in probes:
        name = p["name"]
        change = settled.probe(name)[0] - level.probe(name)[0]
        assert dynamic.probe(name)[0] == pytest.approx(level.probe(name)[0], rel=1e-9, abs=1e-12)
        worst = max(worst, abs(dynamic.probe(name)[-1] - settled.probe(name)[0]) / abs(change))
    assert worst < 1e-4
    verification.record(
        component="bridge support settlement history (seed 003 eq. 11)",
        reference="the static settled state (value = 10 mm), solved separately",
        quantity="slow ramp's end state (rail, pads, deck), error / settlement-induced change",
        measured_error=worst,
        tolerance=1e-4,
    )


def test_ramp_on_pier_springs_ends_at_the_static_state(verification):
    piers = {"stiffness": 2.0e8, "damping": 2.0e7, "mass": 5.0e3}
    ramp = _girder_case({"pier": 1, "history": [[0.0, 0.0], [0.3, 0.008]]}, piers=piers, t_end=2.5)
    dynamic = run_dynamic(build_model(ramp))
    static = _girder_case({"pier": 1, "value": 0.008}, piers=piers).with_values(
        {"analysis.type": "static"}
    )
    settled = run_static(build_model(static))
    level = run_static(
        build_model(static.with_values({"segments[bridge].bridge.settlements[0].value": 0.0}))
    )
    change = np.array([settled.probe(f"deck{i}")[0] - level.probe(f"deck{i}")[0] for i in range(4)])
    got = np.array([dynamic.probe(f"deck{i}")[-1] - dynamic.probe(f"deck{i}")[0] for i in range(4)])
    worst = float(np.max(np.abs(got - change)) / np.max(np.abs(change)))
    # the static reference itself: a girder on two springs (each a bearing and a pier in
    # series) tilts rigidly when one base goes down, whatever the springs
    end = settled.probe(f"deck{len(XS) - 1}")[0] - level.probe(f"deck{len(XS) - 1}")[0]
    assert end == pytest.approx(-0.008 * (XS[-1] - START) / LENGTH, rel=1e-5)
    assert worst < 1e-3
    verification.record(
        component="bridge support settlement history (seed 003 eq. 11)",
        reference="rigid tilt of the girder under the static settlement (pier springs)",
        quantity="ramp's end state on pier springs, error / settlement-induced change",
        measured_error=worst,
        tolerance=1e-3,
    )
