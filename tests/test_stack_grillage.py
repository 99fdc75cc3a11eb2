"""The stack as a grillage (``[segments.stack] grillage = true``): a load on one rail bends and
twists the track slab.

One CRTS I track slab (2.4 m × 0.19 m, seed 003 Table 1) continuous over 30 m on a CA-mortar
layer (2e9 N/m² over the slab's width) to a rigid base, two rails (a rail that carries nothing:
almost no bending stiffness, stiff pads), 100 kN on the left rail at a seat mid-segment.
Reference, written here: the slab is an infinite beam on two Winkler foundations, one for
deflection and one for twist, which the load at the eccentricity ``e`` (the rail's y) splits
into a centric force ``P`` and a torque ``T = −P e`` about x:

- bending, ``EI w'''' + k w = −P δ(x)``: ``w = −P β/(2k) e^{−β|x|} (cos β|x| + sin β|x|)``,
  ``β = (k / 4EI)^{1/4}`` (Hetényi 1946);
- twist, ``−GJ θ'' + k_θ θ = T δ(x)`` with the mortar's ``k_θ = k b²/12`` (a layer of
  ``k`` N/m² evenly under the width ``b`` turned by θ): ``θ = T/(2 √(GJ k_θ)) e^{−λ|x|}``,
  ``λ = √(k_θ / GJ)``; the torsion constant from the exact series of a solid rectangle
  (Timoshenko & Goodier, Theory of Elasticity, §109), not the mesh's approximation;
- the rails' seats on rigid cross members: ``uz(x, y) = w + θ y``.

A second case, the slab on its mortar on the concrete base (2.88 m × 0.25 m) on an elastic bed
(1e8 N/m³), checks the twist through two layers: ``−GJ₁ θ₁'' + k_θ1 (θ₁ − θ₂) = T δ``,
``−GJ₂ θ₂'' − k_θ1 (θ₁ − θ₂) + k_θ2 θ₂ = 0`` with ``k_θ1 = k_m b₁²/12`` (the mortar under the
slab's width) and ``k_θ2 = K b₂³/12`` (the bed under the base's), solved in the eigenvectors of
``G^{-1/2} K G^{-1/2}`` (each a single exponential kernel); the bending is the exact two-beam
solution of :func:`fetrack.analytical.layered_beams.two_beams_on_winkler`.

What differs is the layers' springs lumped at the nodes (h = 0.025 m) with the twist linear
along each element, ``O((λh)²/12)`` (λ = 3.6 /m: 0.27 % of the twist with h = 0.05 m, 0.07 %
with 0.025 m), and Roark's approximation of J in the mesh (2e-5 here).
"""

from __future__ import annotations

import numpy as np
import pytest

from fetrack.analytical.layered_beams import two_beams_on_winkler
from fetrack.case import Case
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.model import build_model
from fetrack.model.loads import LoadSet
from fetrack.run.static import solve_track_static

WIDTH, THICK, YOUNG, NU = 2.4, 0.19, 3.5e10, 0.2
MORTAR = 2.0e9  # N/m²
LENGTH, LOAD_X, FORCE = 30.0, 15.25, 100e3  # m, m (a seat, 0.25 + 0.5 j), N


BASE_W, BASE_T, BASE_E, BED = 2.88, 0.25, 3.0e10, 1.0e8  # m, m, Pa, N/m³

SLAB_LAYER = {
    "name": "slab",
    "width": WIDTH,
    "thickness": THICK,
    "material": "slab",
    "below": {"stiffness": MORTAR},
}
BASE_LAYER = {"name": "base", "width": BASE_W, "thickness": BASE_T, "material": "base"}


def grillage_case(two_layers: bool = False) -> Case:
    """The slab on its mortar layer under two rails (on the base on a bed with
    ``two_layers``), the load on the left rail."""
    layers = [SLAB_LAYER, BASE_LAYER] if two_layers else [SLAB_LAYER]
    bed = {"support": {"modulus": BED}} if two_layers else {}
    return Case.from_dict(
        {
            "name": "grillage",
            "materials": [
                {"name": "slab", "E": YOUNG, "nu": NU, "rho": 2500.0},
                {"name": "base", "E": BASE_E, "nu": NU, "rho": 2500.0},
            ],
            "rail": {
                "section": {"E": 2.1e11, "A": 1e-4, "Iy": 1e-9, "Iz": 1e-9, "rho": 1e-3},
                "element_length": 0.25,
                "count": 2,
            },
            "railpads": {"k": 1e11},
            "segments": [
                {
                    "name": "slab-track",
                    "type": "layered",
                    "x0": 0.0,
                    "x1": LENGTH,
                    "rail_seat_spacing": 0.5,
                    "stack": {"element_length": 0.025, "grillage": True, "layers": layers},
                    **bed,
                }
            ],
            "loads": [{"type": "point", "x": LOAD_X, "force": -FORCE, "rail": "left"}],
        }
    )


def _rectangle_torsion(a: float, b: float, terms: int = 50) -> float:
    """St Venant torsion constant of an ``a × b`` rectangle (a ≥ b), the exact series, m⁴."""
    n = np.arange(1, 2 * terms, 2)
    tail = np.sum(np.tanh(n * np.pi * a / (2 * b)) / n**5)
    return a * b**3 / 3 * (1 - 192 / np.pi**5 * b / a * tail)


def _reference(x: np.ndarray, e: float) -> tuple[np.ndarray, np.ndarray]:
    """``w(x)`` (m, up) and ``θ(x)`` (rad about x) of the slab axis (module docstring)."""
    ei = YOUNG * WIDTH * THICK**3 / 12
    gj = YOUNG / (2 * (1 + NU)) * _rectangle_torsion(WIDTH, THICK)
    k_theta = MORTAR * WIDTH**2 / 12
    beta = (MORTAR / (4 * ei)) ** 0.25
    lam = np.sqrt(k_theta / gj)
    r = np.abs(x)
    w = -FORCE * beta / (2 * MORTAR) * np.exp(-beta * r) * (np.cos(beta * r) + np.sin(beta * r))
    theta = -FORCE * e / (2 * np.sqrt(gj * k_theta)) * np.exp(-lam * r)
    return w, theta


def _layer_nodes(model, name: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    (group,) = [g for g in model.mesh.beams if g.name == f"stack:slab-track:{name}"]
    nodes = np.unique(group.connectivity)
    return nodes[np.argsort(model.mesh.nodes[nodes, 0])]


def _two_layer_twist(x: np.ndarray, e: float) -> tuple[np.ndarray, np.ndarray]:
    """``θ₁(x)``, ``θ₂(x)`` (rad) of slab and base under the torque ``−P e`` (docstring)."""
    gj = np.array(
        [
            YOUNG / (2 * (1 + NU)) * _rectangle_torsion(WIDTH, THICK),
            BASE_E / (2 * (1 + NU)) * _rectangle_torsion(BASE_W, BASE_T),
        ]
    )
    k1, k2 = MORTAR * WIDTH**2 / 12, BED * BASE_W**3 / 12
    k = np.array([[k1, -k1], [-k1, k1 + k2]])
    root = np.diag(1 / np.sqrt(gj))
    lam, q = np.linalg.eigh(root @ k @ root)
    c = q.T @ root @ np.array([-FORCE * e, 0.0])
    phi = c[:, None] / (2 * np.sqrt(lam[:, None])) * np.exp(-np.sqrt(lam[:, None]) * np.abs(x))
    theta = root @ q @ phi
    return theta[0], theta[1]


def test_eccentric_load_twists_the_slab(verification):
    """Slab deflection and twist within 3 m of the load, and both rails' seats under it,
    ≤ 0.5 % of the loaded seat's displacement."""
    model = build_model(grillage_case())
    u = solve_track_static(model, LoadSet(model).static_vector())
    nodes = _layer_nodes(model, "slab")
    x = model.mesh.nodes[nodes, 0] - LOAD_X
    near = np.abs(x) <= 3.0
    e = model.rail("left").y
    w, theta = _reference(x[near], e)
    got_w = u[model.node_dof(nodes[near], Dof.UZ)]
    got_theta = u[model.node_dof(nodes[near], Dof.RX)]
    seat = float(w[np.argmin(np.abs(x[near]))] + theta[np.argmin(np.abs(x[near]))] * e)
    errors = {
        "deflection": float(np.max(np.abs(got_w - w))) / abs(seat),
        "twist × e": float(np.max(np.abs(got_theta - theta))) * abs(e) / abs(seat),
    }
    (arms,) = [g for g in model.mesh.beams if g.name == "stack:slab-track:arms"]
    ends = np.unique(arms.connectivity[:, 1])
    at = ends[np.abs(model.mesh.nodes[ends, 0] - LOAD_X) < 1e-9]
    for node in at:
        y = model.mesh.nodes[node, 1]
        ref = w[np.argmin(np.abs(x[near]))] + theta[np.argmin(np.abs(x[near]))] * y
        errors[f"seat y = {y:+.4f}"] = abs(u[model.node_dof(node, Dof.UZ)] - ref) / abs(seat)
    # the twist is no detail: the loaded rail's seat goes down ~3x the slab axis
    assert abs(seat) > 2.0 * abs(w[np.argmin(np.abs(x[near]))])
    assert len(at) == 2
    error = max(errors.values())
    assert error < 0.005, errors
    verification.record(
        component="layered track as a grillage (two rails, slab torsion)",
        reference="infinite beam on Winkler foundations in bending and twist (Hetényi; "
        "St Venant torsion, exact series), an eccentric point load",
        quantity="slab deflection and twist within 3 m, both seats under the load, "
        "error / loaded seat",
        measured_error=error,
        tolerance=0.005,
    )


def test_eccentric_load_through_two_layers(verification):
    """Slab and base deflection and twist within 3 m of the load (slab on mortar on base on
    an elastic bed), ≤ 0.5 % of the loaded seat's displacement."""
    model = build_model(grillage_case(two_layers=True))
    u = solve_track_static(model, LoadSet(model).static_vector())
    e = model.rail("left").y
    ei = [YOUNG * WIDTH * THICK**3 / 12, BASE_E * BASE_W * BASE_T**3 / 12]
    results = {}
    for name in ("slab", "base"):
        nodes = _layer_nodes(model, name)
        x = model.mesh.nodes[nodes, 0] - LOAD_X
        near = np.abs(x) <= 3.0
        w = two_beams_on_winkler(x[near], FORCE, ei[0], ei[1], MORTAR, BED * BASE_W)
        theta = _two_layer_twist(x[near], e)
        i = 0 if name == "slab" else 1
        results[name] = (
            u[model.node_dof(nodes[near], Dof.UZ)],
            u[model.node_dof(nodes[near], Dof.RX)],
            -w[i],
            theta[i],
            int(np.argmin(np.abs(x[near]))),
        )
    _, _, w_slab, t_slab, i0 = results["slab"]
    seat = abs(w_slab[i0] + t_slab[i0] * e)
    error = max(
        max(float(np.max(np.abs(gw - rw))), float(np.max(np.abs(gt - rt))) * abs(e)) / seat
        for gw, gt, rw, rt, _ in results.values()
    )
    # the base twists too (its share is what the second layer adds)
    assert abs(results["base"][3][results["base"][4]]) > 0.1 * abs(t_slab[i0])
    assert error < 0.005
    verification.record(
        component="layered track as a grillage (two rails, slab torsion)",
        reference="two infinite beams on Winkler layers in bending (Hetényi) and twist "
        "(coupled St Venant torsion, modal closed form), an eccentric point load",
        quantity="slab and base deflection and twist within 3 m, error / loaded seat",
        measured_error=error,
        tolerance=0.005,
    )


def test_grillage_needs_the_3d_plane():
    case = grillage_case().with_values({"analysis.plane": "vertical"})
    with pytest.raises(CaseError, match=r"stack.grillage = true needs analysis.plane = '3d'"):
        build_model(case)


GIRDER_L, GIRDER_J, GIRDER_E = 32.6, 20.0, 3.55e10  # m, m⁴ (assumed for the test), Pa
BEARING_K, BEARING_S = 7.5e8, 4.5  # N/m per bearing (two per end), m across the deck
BRIDGE_LOAD_X = 10.25  # m, a seat (0.25 + 0.5 j)


def bridge_case() -> Case:
    """One girder under the slab (continuous over it) and two rails, the load on the left
    rail; rigid supports, bearings at the girder's ends on two lines across the deck."""
    slab = {**SLAB_LAYER, "below": {"stiffness": 1e13}}  # the deck contact: stiff
    return Case.from_dict(
        {
            "name": "grillage-bridge",
            "materials": [
                {"name": "slab", "E": YOUNG, "nu": NU, "rho": 2500.0},
                {"name": "girder", "E": GIRDER_E, "nu": NU, "rho": 2500.0},
            ],
            "rail": {
                "section": {"E": 2.1e11, "A": 1e-4, "Iy": 1e-9, "Iz": 1e-9, "rho": 1e-3},
                "element_length": 0.25,
                "count": 2,
                "ends": "free",
            },
            "railpads": {"k": 1e11},
            "segments": [
                {
                    "name": "bridge",
                    "type": "layered",
                    "x0": 0.0,
                    "x1": GIRDER_L + 0.1,
                    "rail_seat_spacing": 0.5,
                    "stack": {"element_length": 0.25, "grillage": True, "layers": [slab]},
                    "bridge": {
                        "gap": 0.1,
                        "girder": {
                            "length": GIRDER_L,
                            "area": 8.83,
                            "second_moment": 10.0,
                            "torsion_constant": GIRDER_J,
                            "material": "girder",
                        },
                        "bearings": {
                            "stiffness": BEARING_K,
                            "count": 2,
                            "lateral_spacing": BEARING_S,
                        },
                    },
                }
            ],
            "loads": [{"type": "point", "x": BRIDGE_LOAD_X, "force": -FORCE, "rail": "left"}],
        }
    )


def test_eccentric_load_twists_the_girder(verification):
    """The girder's twist along its length against a torsion bar on two end springs (the
    bearing pairs, ``2 k (s/2)²`` each) under the torque ``−P e`` at the load; the slab,
    stiffly bonded, twists with it and adds its ``GJ`` (0.1 %). Written here: the torque
    splits between the two ends as their stiffnesses ``1/(1/k_r + l/GJ)``, the twist is
    linear between the load and each end. ≤ 0.5 % of the twist at the load."""
    model = build_model(bridge_case())
    u = solve_track_static(model, LoadSet(model).static_vector())
    (group,) = [g for g in model.mesh.beams if g.name == "girder:bridge"]
    nodes = np.unique(group.connectivity)
    nodes = nodes[np.argsort(model.mesh.nodes[nodes, 0])]
    start = 0.05
    x = model.mesh.nodes[nodes, 0] - start
    e = model.rail("left").y
    gj = GIRDER_E / (2 * (1 + NU)) * GIRDER_J + YOUNG / (2 * (1 + NU)) * _rectangle_torsion(
        WIDTH, THICK
    )
    k_r = 2 * BEARING_K * (BEARING_S / 2) ** 2
    a = BRIDGE_LOAD_X - start
    k_left = 1 / (1 / k_r + a / gj)
    k_right = 1 / (1 / k_r + (GIRDER_L - a) / gj)
    theta_a = -FORCE * e / (k_left + k_right)
    theta_0 = k_left * theta_a / k_r
    theta_1 = k_right * theta_a / k_r
    ref = np.where(
        x <= a,
        theta_0 + (theta_a - theta_0) * x / a,
        theta_a + (theta_1 - theta_a) * (x - a) / (GIRDER_L - a),
    )
    got = u[model.node_dof(nodes, Dof.RX)]
    error = float(np.max(np.abs(got - ref)) / abs(theta_a))
    # both the bearings and the girder's own twist matter here
    assert 0.2 < abs(theta_0 / theta_a) < 0.9
    assert error < 0.005
    verification.record(
        component="layered track as a grillage (two rails, slab torsion)",
        reference="torsion bar on two end springs (the bearing pairs) under the load's "
        "torque, closed form",
        quantity="girder twist along the girder under a load on one rail, error / twist at "
        "the load",
        measured_error=error,
        tolerance=0.005,
    )


def test_grillage_on_a_bridge_needs_the_girder_torsion(tmp_path):
    from pathlib import Path

    import tomli_w

    from fetrack import cli

    example = Path(__file__).resolve().parents[1] / "examples/seed003_bridge.toml"
    data = Case.from_toml(example).to_dict()
    data["segments"][0]["stack"]["grillage"] = True
    with pytest.raises(CaseError, match=r"bridge.girder.torsion_constant .* is required"):
        Case.from_dict(data)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert cli.main(["check", str(path)]) == 2
