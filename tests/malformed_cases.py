"""Data of the malformed-input test set (tests/test_malformed_inputs.py).

Each entry is a user's mistake in a case file, written as dotted-path overrides of one of the
valid base cases below, and the part of the error message that must name the mistake (the
field path, and where it helps the value or the rule). ``DROP`` removes a key. Paths:
``a.b[0].c``; an index one past the end appends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

DROP = object()

PROFILE = "{profile}"  # replaced by the path of a valid irregularity profile
MESH = "{mesh}"  # replaced by the path of a valid hexahedral box mesh (.msh)

BASES: dict[str, dict[str, Any]] = {
    # a static track: rigid deck then a slab on an elastic bed, one rail
    "track": {
        "name": "track",
        "analysis": {"type": "static"},
        "rail": {"count": 1, "element_length": 0.3},
        "railpads": {"k": 110e6, "c": 30e3},
        "materials": [{"name": "concrete", "E": 30e9, "nu": 0.2, "rho": 2500.0}],
        "segments": [
            {"name": "deck", "x0": 0.0, "x1": 6.0, "type": "rigid"},
            {
                "name": "slab",
                "x0": 6.0,
                "x1": 12.0,
                "type": "slab",
                "slab": {"width": 3.0, "thickness": 0.35, "grid_spacing": 0.3},
                "support": {"modulus": 3e8},
            },
        ],
        "loads": [{"type": "point", "x": 3.3, "force": -100e3}],
        "probes": [
            {"name": "rail", "quantity": "rail.uz", "x": 3.3},
            {"name": "pad", "quantity": "pad.force", "x": 3.3},
        ],
        "envelopes": [{"quantity": "rail.uz"}],
        "quick": {"rail.element_length": 0.6},
    },
    # the OBW 10 vehicle on a short slab track with a measured profile, two rails
    "vehicle": {
        "name": "vehicle",
        "analysis": {"type": "dynamic", "t_end": 0.01, "gravity": True},
        "rail": {"count": 2},
        "railpads": {"k": 110e6, "c": 30e3},
        "segments": [
            {
                "name": "slab",
                "x0": 0.0,
                "x1": 20.0,
                "type": "slab",
                "slab": {"width": 3.0, "thickness": 0.35, "grid_spacing": 0.6},
                "support": {"modulus": 3e8, "damping": 1e5},
            }
        ],
        "vehicle": {"preset": "OBW10", "speed_kmh": 100, "x0": 8.0},
        "irregularities": [{"type": "csv", "file": PROFILE}],
        "probes": [
            {"name": "F1L", "quantity": "wheel.force", "wheel": "wheelset1.left"},
            {"name": "rail", "quantity": "rail.uz", "x": 10.3},
        ],
        "envelopes": [{"quantity": "wheel.force", "rail": "left"}],
    },
    # a two-rail track standing on a layered 3D substructure (static)
    "coupled": {
        "name": "coupled",
        "analysis": {"type": "static"},
        "rail": {"count": 2, "element_length": 0.6},
        "railpads": {"k": 110e6},
        "segments": [
            {
                "name": "slab",
                "x0": 0.0,
                "x1": 3.6,
                "type": "slab",
                "slab": {"width": 3.0, "thickness": 0.35, "grid_spacing": 0.6},
                "layers": [
                    {"material": "fpl", "thickness": 0.3},
                    {"material": "subsoil", "thickness": 0.9},
                ],
            },
            {
                "name": "ballasted",
                "x0": 3.6,
                "x1": 7.2,
                "type": "ballasted",
                "sleeper": {"length": 2.6},
                "layers": [
                    {"material": "ballast", "thickness": 0.3},
                    {"material": "subsoil", "thickness": 0.9},
                ],
            },
        ],
        "substructure": {
            "width": 4.0,
            "element_size": {"near": 0.6, "far": 1.2, "grading": 1.3},
            "boundaries": {"sides": "roller", "ends": "roller", "bottom": "fixed"},
        },
        "probes": [
            {"name": "rail", "quantity": "rail.uz", "x": 1.5},
            {"name": "itf", "quantity": "interface.force", "x": 5.1},
            {"name": "soil", "quantity": "soil.uz", "x": 2.0, "z": -0.6},
        ],
    },
    # soil only: a generated homogeneous block under a surface load
    "soil": {
        "name": "soil",
        "analysis": {"type": "static"},
        "materials": [{"name": "soil", "E": 60e6, "nu": 0.25, "rho": 1800.0}],
        "substructure": {
            "length": 6.0,
            "width": 4.0,
            "layers": [{"material": "soil", "thickness": 3.0}],
            "element_size": {"near": 1.0, "far": 1.5, "grading": 1.3},
            "boundaries": {"sides": "roller", "ends": "roller", "bottom": "fixed"},
        },
        "loads": [{"type": "point", "on": "soil", "x": 3.0, "y": 0.0, "force": -20e3}],
        "probes": [
            {"name": "surface", "quantity": "soil.uz", "x": 3.5},
            {"name": "deep", "quantity": "soil.uz", "x": 3.0, "z": -1.5},
        ],
    },
    # soil only on a user mesh (a box written as gmsh; material "soil")
    "mesh": {
        "name": "mesh",
        "analysis": {"type": "static"},
        "materials": [{"name": "soil", "E": 60e6, "nu": 0.25, "rho": 1800.0}],
        "substructure": {
            "mesh": MESH,
            "mesh_boundaries": {"bottom": "fixed", "x_min": "roller", "x_max": "roller"},
        },
        "loads": [{"type": "point", "on": "soil", "x": 3.0, "y": 0.0, "force": -20e3}],
        "probes": [{"name": "surface", "quantity": "soil.uz", "x": 3.5}],
    },
    # a slab track on the same user mesh (its supports tied to the mesh's top faces)
    "mesh_track": {
        "name": "mesh-track",
        "analysis": {"type": "static"},
        "rail": {"count": 1, "element_length": 0.3},
        "railpads": {"k": 110e6},
        "materials": [{"name": "soil", "E": 60e6, "nu": 0.25, "rho": 1800.0}],
        "segments": [
            {
                "name": "slab",
                "x0": 0.3,
                "x1": 5.7,
                "type": "slab",
                "slab": {"width": 3.0, "thickness": 0.35, "grid_spacing": 0.3},
            }
        ],
        "substructure": {"mesh": MESH, "mesh_boundaries": {"bottom": "fixed"}},
        "loads": [{"type": "point", "x": 3.0, "force": -100e3}],
        "probes": [{"name": "rail", "quantity": "rail.uz", "x": 3.0}],
    },
}


@dataclass(frozen=True)
class Edit:
    """A mistake: ``overrides`` of base case ``base``; ``expected`` must be in the message.

    ``args``: extra arguments of ``fetrack check``/``run`` (``--quick``). ``built``: the
    mistake shows only once the model is built (so both commands must build it first, yet
    refuse before the analysis).
    """

    id: str
    base: str
    overrides: dict[str, Any]
    expected: tuple[str, ...]
    args: tuple[str, ...] = ()
    built: bool = False
    note: str = field(default="", compare=False)


def _e(id: str, base: str, overrides: dict[str, Any], *expected: str, **kw: Any) -> Edit:
    return Edit(id, base, overrides, expected, **kw)


#: A car of a consist 0.5 m into the car ahead.
CAR_OVERLAP = {"preset": "OBW10", "gap": -0.5}

SECTION = {"E": 210e9, "A": 7.7e-3, "Iy": 3.0e-5, "Iz": 5.1e-6, "rho": 7850.0}

CASE_EDITS: list[Edit] = [
    # --- materials: negative or out-of-range constants, wrong types, aliases, unknown keys
    _e("young-negative", "track", {"materials[0].E": -30e9}, "materials[0].E = -30000000000.0"),
    _e(
        "young-negative-canonical",
        "track",
        {"materials[0]": {"name": "c", "young": -1.0, "poisson": 0.2, "density": 2500.0}},
        "materials[0].young = -1.0",
        "greater than 0",
    ),
    _e("poisson-half", "track", {"materials[0].nu": 0.5}, "materials[0].nu = 0.5", "less than 0.5"),
    _e("poisson-negative", "track", {"materials[0].nu": -0.1}, "materials[0].nu = -0.1"),
    _e("density-zero", "track", {"materials[0].rho": 0.0}, "materials[0].rho = 0.0"),
    _e("young-text", "track", {"materials[0].E": "stiff"}, "materials[0].E = 'stiff'"),
    _e(
        "young-and-alias",
        "track",
        {"materials[0].young": 3e10},
        "materials[0]: give one of `young` or its alias `E`, not both",
    ),
    # --- Mohr–Coulomb materials
    _e(
        "mc-friction-90",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": 5e3,
            "materials[0].friction_angle": 90.0,
        },
        "materials[0].friction_angle = 90.0",
        "less than 90",
    ),
    _e(
        "mc-friction-negative",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": 5e3,
            "materials[0].friction_angle": -5.0,
        },
        "materials[0].friction_angle = -5.0",
    ),
    _e(
        "mc-cohesion-negative",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": -1.0,
            "materials[0].friction_angle": 30.0,
        },
        "materials[0].cohesion = -1.0",
    ),
    _e(
        "mc-dilatancy-above-friction",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": 5e3,
            "materials[0].friction_angle": 30.0,
            "materials[0].dilatancy_angle": 40.0,
        },
        "dilatancy_angle = 40.0 must be <= friction_angle = 30.0",
    ),
    _e(
        "mc-no-friction-angle",
        "soil",
        {"materials[0].model": "mohr_coulomb", "materials[0].cohesion": 5e3},
        "needs friction_angle",
    ),
    _e(
        "mc-dilatancy-on-elastic",
        "soil",
        {"materials[0].dilatancy_angle": 5.0, "materials[0].friction_angle": 30.0},
        "dilatancy_angle apply to model = 'mohr_coulomb' only",
    ),
    _e("mc-unknown-model", "soil", {"materials[0].model": "cam_clay"}, "materials[0].model"),
    _e(
        "mc-dilatancy-negative",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": 5e3,
            "materials[0].friction_angle": 30.0,
            "materials[0].dilatancy_angle": -5.0,
        },
        "materials[0].dilatancy_angle = -5.0",
    ),
    _e(
        "mc-tension-cutoff-negative",
        "soil",
        {
            "materials[0].model": "mohr_coulomb",
            "materials[0].cohesion": 5e3,
            "materials[0].friction_angle": 30.0,
            "materials[0].tension_cutoff": -1.0,
        },
        "materials[0].tension_cutoff = -1.0",
    ),
    _e(
        "wheel-load-static-negative",
        "vehicle",
        {"wheel_loads": [{"name": "P2", "x": 10.0, "static": -85e3}]},
        "wheel_loads[0].static",
    ),
    _e(
        "wheel-load-without-envelope",
        "vehicle",
        {"wheel_loads": [{"name": "P2", "x": 10.0, "rail": "right"}]},
        "wheel_loads[0].rail = 'right': needs an envelope",
    ),
    _e(
        "mesh-track-stress-line-below-layer",
        "mesh_track",
        {"stress_lines": [{"layer": "soil", "depth": 50.0}]},
        "stress_lines[0].depth = 50.0 m is outside the layer 'soil'",
        built=True,
    ),
    _e(
        "mesh-track-stress-line-unknown-layer",
        "mesh_track",
        {"stress_lines": [{"layer": "TCL", "depth": 0.0}]},
        "stress_lines[0].layer = 'TCL'",
        built=True,
    ),
    _e("material-no-name", "track", {"materials[0].name": DROP}, "materials[0].name: required"),
    _e("material-unknown-key", "track", {"materials[0].colour": "grey"}, "materials[0].colour"),
    _e(
        "materials-as-table",
        "track",
        {"materials": {"name": "c", "E": 1e9, "nu": 0.2, "rho": 2000.0}},
        "materials:",
        "array",
    ),
    _e("materials-empty-table", "track", {"materials[1]": {}}, "materials[1].name: required"),
    _e(
        "material-damping-incomplete",
        "track",
        {"materials[0].damping": {"ratio": 0.02}},
        "materials[0].damping: ratio, f1 and f2 must all be given",
    ),
    # --- railpads: the alias k is the field stiffness
    _e("pad-negative", "track", {"railpads.k": -1.0}, "railpads.k = -1.0", "greater than 0"),
    _e("pad-zero", "track", {"railpads.k": 0.0}, "railpads.k = 0.0"),
    _e(
        "pad-stiffness-and-k",
        "track",
        {"railpads.stiffness": 1e8},
        "railpads: give one of `stiffness` or its alias `k`, not both",
    ),
    _e(
        "pad-damping-and-c",
        "track",
        {"railpads.damping": 1e4},
        "railpads: give one of `damping` or its alias `c`, not both",
    ),
    _e("pad-damping-negative", "track", {"railpads.c": -5.0}, "railpads.c = -5.0"),
    _e("pad-misspelt", "track", {"railpads.kk": 1.0}, "railpads.kk = 1.0: unknown field"),
    _e("pad-text", "track", {"railpads.k": "110 kN/mm"}, "railpads.k = '110 kN/mm'"),
    _e("pad-missing-stiffness", "track", {"railpads.k": DROP}, "railpads.stiffness: required"),
    _e(
        "pad-end-negative",
        "track",
        {"railpads.stiffness_end": -1.0},
        "railpads.stiffness_end = -1.0",
    ),
    _e("no-railpads", "track", {"railpads": DROP}, "segments[0] ('deck') has rail seats"),
    # --- rail
    _e("rail-count-3", "track", {"rail.count": 3}, "rail.count = 3"),
    _e("rail-section-unknown", "track", {"rail.section": "UIC99"}, "rail.section = 'UIC99'"),
    _e(
        "rail-section-negative-area",
        "track",
        {"rail.section": {**SECTION, "A": -1.0}},
        "rail.section.A = -1.0: Input should be greater than 0",
    ),
    _e(
        "rail-section-negative-area-canonical",
        "track",
        {"rail.section": {**{k: v for k, v in SECTION.items() if k != "A"}, "area": -1}},
        "rail.section.area = -1: Input should be greater than 0",
    ),
    _e(
        "rail-section-missing-constant",
        "track",
        {"rail.section": {k: v for k, v in SECTION.items() if k != "Iy"}},
        "rail.section.second_moment_vertical: required",
    ),
    _e(
        "rail-section-unknown-constant",
        "track",
        {"rail.section": {**SECTION, "height": 0.172}},
        "rail.section.height = 0.172: unknown field",
    ),
    _e("rail-section-number", "track", {"rail.section": 60}, "rail.section = 60"),
    _e("rail-element-zero", "track", {"rail.element_length": 0.0}, "rail.element_length = 0.0"),
    _e(
        "rail-element-text",
        "track",
        {"rail.element_length": "long"},
        "rail.element_length = 'long'",
    ),
    _e("rail-ends-unknown", "track", {"rail.ends": "hinged"}, "rail.ends = 'hinged'"),
    _e(
        "rail-ends-table-unknown",
        "track",
        {"rail.ends": {"start": "hinge"}},
        "rail.ends.start = 'hinge'",
    ),
    _e("rail-gauge-negative", "track", {"rail.gauge": -1.435}, "rail.gauge = -1.435"),
    _e(
        "rail-damping-f2-below-f1",
        "track",
        {"rail.damping": {"ratio": 0.02, "f1": 10.0, "f2": 5.0}},
        "rail.damping.f2 = 5.0 must be above f1 = 10.0",
    ),
    _e(
        "rail-damping-two-forms",
        "track",
        {"rail.damping": {"alpha": 1.0, "ratio": 0.02, "f1": 1.0, "f2": 50.0}},
        "rail.damping: give either alpha/beta or ratio/f1/f2",
    ),
    _e(
        "rail-damping-ratio-1.5",
        "track",
        {"rail.damping": {"ratio": 1.5, "f1": 1.0, "f2": 50.0}},
        "rail.damping.ratio = 1.5",
    ),
    # --- analysis
    _e("analysis-type", "track", {"analysis.type": "transient"}, "analysis.type = 'transient'"),
    _e(
        "dynamic-without-t_end",
        "track",
        {"analysis.type": "dynamic"},
        "analysis: a dynamic analysis needs t_end",
    ),
    _e(
        "t_end-zero",
        "track",
        {"analysis.type": "dynamic", "analysis.t_end": 0.0},
        "analysis.t_end = 0.0",
        "greater than 0",
    ),
    _e("t_end-negative", "track", {"analysis.t_end": -1.0}, "analysis.t_end = -1.0"),
    _e("t_end-text", "track", {"analysis.t_end": "forever"}, "analysis.t_end = 'forever'"),
    _e("dt-negative", "track", {"analysis.dt": -1e-4}, "analysis.dt = -0.0001"),
    _e("dt_safety-above-1", "track", {"analysis.dt_safety": 1.5}, "analysis.dt_safety = 1.5"),
    _e("n_modes-zero", "track", {"analysis.n_modes": 0}, "analysis.n_modes = 0"),
    _e("n_modes-fraction", "track", {"analysis.n_modes": 2.5}, "analysis.n_modes = 2.5"),
    _e(
        "n_modes-above-dofs",
        "track",
        {
            "analysis.type": "modal",
            "analysis.n_modes": 100,
            "segments": [{"name": "deck", "x0": 0.0, "x1": 1.2, "type": "rigid"}],
            "loads": DROP,
            "probes": DROP,
            "envelopes": DROP,
        },
        "analysis.n_modes = 100 must be below the DOF count",
        built=True,
    ),
    _e("newmark-gamma", "track", {"analysis.newmark.gamma": 0.4}, "analysis.newmark.gamma = 0.4"),
    _e("newmark-beta", "track", {"analysis.newmark.beta": 0.1}, "analysis.newmark.beta = 0.1"),
    _e("solver-unknown", "track", {"analysis.solver": "mumps"}, "analysis.solver = 'mumps'"),
    _e("mass-unknown", "track", {"analysis.mass": "diagonal"}, "analysis.mass = 'diagonal'"),
    _e("gravity-number", "track", {"analysis.gravity": 2}, "analysis.gravity = 2", "boolean"),
    _e(
        "initial-state-unknown",
        "track",
        {"analysis.initial_state": "moving"},
        "analysis.initial_state = 'moving'",
    ),
    _e("analysis-unknown-key", "track", {"analysis.steps": 100}, "analysis.steps = 100: unknown"),
    # --- top level
    _e("name-empty", "track", {"name": ""}, "name = ''"),
    _e("name-missing", "track", {"name": DROP}, "name: required"),
    _e("name-number", "track", {"name": 7}, "name = 7"),
    _e("top-level-unknown", "track", {"outputs": {"plots": False}}, "outputs: unknown field"),
    # --- segments: order, gaps, overlaps, parts
    _e(
        "segment-reversed",
        "track",
        {"segments[0].x1": -1.0},
        "segments[0].x1 = -1.0 must be greater than x0 = 0.0",
    ),
    _e("segments-overlap", "track", {"segments[1].x0": 5.0}, "segments[1].x0 = 5.0 must equal"),
    _e("segments-gap", "track", {"segments[1].x0": 7.0}, "segments[1].x0 = 7.0 must equal"),
    _e("segment-type", "track", {"segments[0].type": "concrete"}, "segments[0].type = 'concrete'"),
    _e(
        "segment-name-repeated",
        "track",
        {"segments[1].name": "deck"},
        "segments[1].name = 'deck' repeats segments[0].name",
    ),
    _e(
        "seat-spacing-zero",
        "track",
        {"segments[0].rail_seat_spacing": 0.0},
        "segments[0].rail_seat_spacing = 0.0",
    ),
    _e(
        "first-seat-beyond",
        "track",
        {"segments[0].first_seat": 100.0},
        "segments[0].first_seat = 100.0 lies beyond",
    ),
    _e(
        "no-segments-no-substructure",
        "track",
        {"segments": [], "loads": DROP, "probes": DROP},
        "a case needs [[segments]]",
    ),
    _e(
        "slab-missing",
        "track",
        {"segments[1].slab": DROP},
        "segments[1].slab is required for the first 'slab' segment",
    ),
    _e(
        "sleeper-on-rigid",
        "track",
        {"segments[0].sleeper": {"length": 2.6}},
        "segments[0].sleeper is only allowed in a 'ballasted' segment",
    ),
    _e(
        "segment-pads-negative",
        "track",
        {"segments[0].railpads": {"k": -1.0}},
        "segments[0].railpads.k = -1.0",
    ),
    _e(
        "slab-thickness-zero",
        "track",
        {"segments[1].slab.thickness": 0.0},
        "segments[1].slab.thickness = 0.0",
    ),
    _e(
        "slab-material-undefined",
        "track",
        {"segments[1].slab.material": "granite"},
        "segments[1].slab.material = 'granite' is not defined",
    ),
    _e(
        "bed-modulus-negative",
        "track",
        {"segments[1].support.modulus": -3e8},
        "segments[1].support.modulus = -300000000.0",
    ),
    _e(
        "layers-without-substructure",
        "track",
        {"segments[0].layers": [{"material": "fpl", "thickness": 0.3}]},
        "segments[0].layers needs a [substructure]",
    ),
    _e("segment-x0-text", "track", {"segments[0].x0": "start"}, "segments[0].x0 = 'start'"),
    # --- loads
    _e("load-outside", "track", {"loads[0].x": 50.0}, "loads[0].x = 50.0 is outside the model"),
    _e("load-type", "track", {"loads[0].type": "pointy"}, "loads[0].type = 'pointy'", "'point'"),
    _e("load-force-text", "track", {"loads[0].force": "heavy"}, "loads[0].force = 'heavy'"),
    _e("load-right-rail", "track", {"loads[0].rail": "right"}, "loads[0].rail = 'right'"),
    _e("load-rail-unknown", "track", {"loads[0].rail": "middle"}, "loads[0].rail = 'middle'"),
    _e(
        "load-history-unsorted",
        "track",
        {"loads[0].history": [[0.0, 1.0], [0.0, 2.0]]},
        "loads[0].history times must be strictly increasing",
    ),
    _e(
        "load-history-and-frequency",
        "track",
        {"loads[0].history": [[0.0, 1.0], [1.0, 2.0]], "loads[0].frequency": 5.0},
        "loads[0]: give history or frequency, not both",
    ),
    _e(
        "load-history-short-row",
        "track",
        {"loads[0].history": [[0.0, 1.0], [1.0]]},
        "loads[0].history[1][1]: required",
    ),
    _e(
        "load-frequency-negative",
        "track",
        {"loads[0].frequency": -5.0},
        "loads[0].frequency = -5.0",
    ),
    _e(
        "moving-speed-negative",
        "track",
        {"loads[1]": {"type": "moving", "x0": 0.0, "speed": -10.0, "force": -1e5}},
        "loads[1].speed = -10.0",
    ),
    _e(
        "moving-speed-twice",
        "track",
        {"loads[1]": {"type": "moving", "x0": 0.0, "speed": 10.0, "speed_kmh": 36, "force": -1}},
        "loads[1]: give speed (m/s) or speed_kmh, not both",
    ),
    _e(
        "moving-speed-text",
        "track",
        {"loads[1]": {"type": "moving", "x0": 0.0, "speed_kmh": "fast", "force": -1.0}},
        "loads[1].speed_kmh = 'fast' must be a number",
    ),
    _e("soil-load-on-track", "track", {"loads[0].on": "soil"}, "loads[0].on = 'soil' needs"),
    _e("load-x-missing", "track", {"loads[0].x": DROP}, "loads[0].x: required"),
    _e("load-tag-missing", "track", {"loads[0].type": DROP}, "loads[0].type: required"),
    # --- probes
    _e(
        "probe-quantity",
        "track",
        {"probes[0].quantity": "rail.ux"},
        "probes[0].quantity = 'rail.ux'",
    ),
    _e("probe-x-missing", "track", {"probes[0].x": DROP}, "probes[0].quantity 'rail.uz' needs x"),
    _e("probe-outside", "track", {"probes[0].x": 100.0}, "probes[0].x = 100.0 is outside"),
    _e(
        "probe-name-repeated",
        "track",
        {"probes[1].name": "rail"},
        "probes[1].name = 'rail' repeats probes[0].name",
    ),
    _e("probe-name-comma", "track", {"probes[0].name": "a,b"}, "probes[0].name = 'a,b'"),
    _e(
        "probe-right-rail",
        "track",
        {"probes[0].rail": "right"},
        "probes[0].rail = 'right' but rail.count = 1",
    ),
    _e("probe-z-on-rail", "track", {"probes[0].z": -1.0}, "probes[0].z is only used by soil"),
    _e(
        "wheel-probe-without-vehicle",
        "track",
        {"probes[0]": {"name": "F", "quantity": "wheel.force", "wheel": "wheelset1"}},
        "probes[0].quantity = 'wheel.force' needs a [vehicle]",
    ),
    _e(
        "soil-probe-without-substructure",
        "track",
        {"probes[0].quantity": "soil.uz"},
        "probes[0].quantity = 'soil.uz' needs a [substructure]",
    ),
    _e(
        "interface-probe-without-substructure",
        "track",
        {"probes[0].quantity": "interface.force"},
        "probes[0].quantity = 'interface.force' needs a track on a [substructure]",
    ),
    _e(
        "sleeper-probe-over-rigid-base",
        "track",
        {"probes[0].quantity": "sleeper.uz"},
        "probes[0] ('rail'): sleeper.uz at x = 3.3 m",
        "rigid base",
        built=True,
    ),
    # --- envelopes
    _e(
        "envelope-right-rail",
        "track",
        {"envelopes[0].rail": "right"},
        "envelopes[0].rail = 'right' but rail.count = 1",
    ),
    _e(
        "wheel-envelope-without-vehicle",
        "track",
        {"envelopes[0].quantity": "wheel.force"},
        "envelopes[0].quantity = 'wheel.force' needs a [vehicle]",
    ),
    _e("envelope-quantity", "track", {"envelopes[0].quantity": "soil.uz"}, "envelopes[0].quantity"),
    _e("envelope-unknown-key", "track", {"envelopes[0].side": "left"}, "envelopes[0].side"),
    # --- output
    _e("vtk-every-zero", "track", {"output.vtk": {"every": 0.0}}, "output.vtk.every = 0.0"),
    _e(
        "vtk-no-fields",
        "track",
        {"output.vtk": {"every": 0.01, "fields": []}},
        "output.vtk.fields must name at least one",
    ),
    _e(
        "vtk-field-unknown",
        "track",
        {"output.vtk": {"every": 0.01, "fields": ["p"]}},
        "output.vtk.fields[0] = 'p'",
    ),
    _e(
        "checkpoint-negative",
        "track",
        {"output.checkpoint_every": -1.0},
        "output.checkpoint_every = -1.0",
    ),
    _e("plots-text", "track", {"output.plots": "maybe"}, "output.plots = 'maybe'"),
    # --- auxiliary rails
    _e(
        "aux-positions-count",
        "track",
        {"auxiliary_rails": {"count": 2, "x0": 1.0, "x1": 5.0, "lateral_positions": [0.3]}},
        "auxiliary_rails.lateral_positions has 1 entries",
    ),
    _e(
        "aux-beyond-track",
        "track",
        {"auxiliary_rails": {"count": 1, "x0": 1.0, "x1": 50.0, "lateral_positions": [0.3]}},
        "auxiliary_rails x0..x1 = 1.0..50.0",
    ),
    _e(
        "aux-section-negative-area",
        "track",
        {
            "auxiliary_rails": {
                "count": 1,
                "x0": 1.0,
                "x1": 5.0,
                "lateral_positions": [0.3],
                "section": {**SECTION, "A": -1.0},
            }
        },
        "auxiliary_rails.section.A = -1.0",
    ),
    _e(
        "aux-count-9",
        "track",
        {"auxiliary_rails": {"count": 9, "x0": 1.0, "x1": 5.0, "lateral_positions": [0.3]}},
        "auxiliary_rails.count = 9",
    ),
    # --- the quick variant
    _e(
        "quick-path-unknown",
        "track",
        {"quick": {"rail.element_lenght": 0.6}},
        "element_lenght",
        args=("--quick",),
    ),
    _e(
        "quick-value-invalid",
        "track",
        {"quick": {"rail.element_length": -0.6}},
        "rail.element_length = -0.6",
        args=("--quick",),
    ),
    _e("quick-missing", "track", {"quick": DROP}, "has no [quick] table", args=("--quick",)),
    # --- vehicle, wheels, irregularities
    _e("preset-unknown", "vehicle", {"vehicle.preset": "TGV"}, "vehicle.preset = 'TGV'", "OBW10"),
    _e(
        "vehicle-speed-zero",
        "vehicle",
        {"vehicle.speed_kmh": DROP, "vehicle.speed": 0.0},
        "vehicle.speed = 0.0",
    ),
    _e(
        "vehicle-speed-twice",
        "vehicle",
        {"vehicle.speed": 10.0},
        "vehicle: give speed (m/s) or speed_kmh, not both",
    ),
    _e("vehicle-outside", "vehicle", {"vehicle.x0": 100.0}, "vehicle.x0 = 100 puts wheelset1"),
    _e("vehicle-tread", "vehicle", {"vehicle.tread": "flat"}, "vehicle.tread = 'flat'"),
    _e("axle-load-negative", "vehicle", {"vehicle.axle_load": -1.0}, "vehicle.axle_load = -1.0"),
    # --- trains (vehicle.consist) and the direction of travel
    _e(
        "consist-overlapping-cars",
        "vehicle",
        {"vehicle.preset": DROP, "vehicle.consist": [{"preset": "OBW10"}, CAR_OVERLAP]},
        "vehicle.consist[1].gap = -0.5 m: the car would overlap the car ahead",
        ">= 0",
    ),
    _e(
        "consist-preset-unknown",
        "vehicle",
        {"vehicle.preset": DROP, "vehicle.consist": [{"preset": "OBW10"}, {"preset": "TGV"}]},
        "vehicle.consist[1].preset = 'TGV' is not a known vehicle",
        "209HS",
    ),
    _e(
        "consist-count-zero",
        "vehicle",
        {"vehicle.preset": DROP, "vehicle.consist": [{"preset": "OBW10", "count": 0}]},
        "vehicle.consist[0].count = 0",
        "greater than or equal to 1",
    ),
    _e(
        "consist-empty",
        "vehicle",
        {"vehicle.preset": DROP, "vehicle.consist": []},
        "vehicle.consist = []: a train needs at least one car",
    ),
    _e(
        "consist-and-preset",
        "vehicle",
        {"vehicle.consist": [{"preset": "OBW10"}]},
        "vehicle.preset = 'OBW10' and consist exclude each other",
    ),
    _e(
        "vehicle-without-preset-or-consist",
        "vehicle",
        {"vehicle.preset": DROP},
        "vehicle.preset or consist is required",
    ),
    _e(
        "consist-train-axle-load",
        "vehicle",
        {
            "vehicle.preset": DROP,
            "vehicle.consist": [{"preset": "OBW10"}],
            "vehicle.axle_load": 200e3,
        },
        "vehicle.axle_load = 200000 N applies to a single preset",
        "vehicle.consist[i].axle_load",
    ),
    _e(
        "consist-parameter-unknown",
        "vehicle",
        {
            "vehicle.preset": DROP,
            "vehicle.consist": [{"preset": "OBW10", "parameters": {"carbody_mas": 1e4}}],
        },
        "vehicle.consist[0].parameters has no 'carbody_mas'",
        "carbody_mass",
    ),
    _e(
        "consist-parameter-negative",
        "vehicle",
        {
            "vehicle.preset": DROP,
            "vehicle.consist": [{"preset": "OBW10", "parameters": {"wheelbase": -6.5}}],
        },
        "vehicle.consist[0]: parameters.wheelbase = -6.5 must be finite and > 0",
    ),
    _e(
        "consist-car-shorter-than-its-wheelbase",
        "vehicle",
        {
            "vehicle.preset": DROP,
            "vehicle.consist": [{"preset": "OBW10", "length_over_buffers": 5.0}],
        },
        "vehicle.consist[0].length_over_buffers = 5 m must exceed the 6.5 m",
    ),
    _e(
        "direction-unknown",
        "vehicle",
        {"vehicle.direction": "north"},
        "vehicle.direction = 'north'",
        "'+x' or '-x'",
    ),
    _e(
        "direction-start-off-the-track",
        "vehicle",
        {"vehicle.direction": "-x", "vehicle.x0": 16.0},
        "vehicle.x0 = 16 puts wheelset2",
        "x = 22.5 m",
        "vehicle.x0 <= 13.5",
    ),
    _e(
        "vehicle-on-soil-only",
        "soil",
        {"vehicle": {"preset": "OBW10", "speed": 10.0}},
        "a [vehicle] needs a track",
    ),
    _e(
        "wheel-unknown",
        "vehicle",
        {"probes[0].wheel": "wheelset9.left"},
        "probes[0].wheel = 'wheelset9.left' is not a wheel",
        "wheelset2.right",
    ),
    _e(
        "wheel-side-on-one-rail",
        "vehicle",
        {"rail.count": 1},
        "probes[0].wheel = 'wheelset1.left' is not a wheel",
        "single-rail model",
    ),
    _e(
        "wheel-missing",
        "vehicle",
        {"probes[0].wheel": DROP},
        "probes[0].quantity 'wheel.force' needs wheel",
    ),
    _e(
        "unloading-wheel-unknown",
        "vehicle",
        {"probes[0].quantity": "wheel.unloading", "probes[0].wheel": "front"},
        "probes[0].wheel = 'front'",
    ),
    _e(
        "vehicle-envelope-right-one-rail",
        "vehicle",
        {"rail.count": 1, "envelopes[0].rail": "right", "probes[0].wheel": "wheelset1"},
        "envelopes[0].rail = 'right' but rail.count = 1",
    ),
    _e(
        "profile-missing",
        "vehicle",
        {"irregularities[0].file": "no-such-profile.csv"},
        "irregularities[0].file = 'no-such-profile.csv'",
        "no such file",
    ),
    _e(
        "profile-is-folder",
        "vehicle",
        {"irregularities[0].file": "."},
        "irregularities[0].file = '.'",
        "folder",
    ),
    _e(
        "irregularity-type", "vehicle", {"irregularities[0].type": "sine"}, "irregularities[0].type"
    ),
    _e(
        "settlement-without-amplitude",
        "vehicle",
        {"irregularities[0]": {"type": "cosine_settlement", "length": 10.0}},
        "irregularities[0].type = 'cosine_settlement' needs amplitude",
    ),
    _e(
        "spectrum-unknown",
        "vehicle",
        {"irregularities[0]": {"type": "random", "spectrum": "fra_9"}},
        "irregularities[0].spectrum = 'fra_9'",
    ),
    _e(
        "wavelengths-reversed",
        "vehicle",
        {
            "irregularities[0]": {
                "type": "random",
                "spectrum": "fra_5",
                "wavelength_min": 20.0,
                "wavelength_max": 2.0,
            }
        },
        "irregularities[0].wavelength_max = 2.0 must exceed wavelength_min = 20.0",
    ),
    _e(
        "irregularity-rail",
        "vehicle",
        {"irregularities[0].rail": "centre"},
        "irregularities[0].rail",
    ),
    _e(
        "vehicle-dt-above-bound",
        "vehicle",
        {"analysis.dt": 0.005},
        "analysis.dt = 0.005 s is above the stability bound",
        built=True,
    ),
    # --- a track on the substructure
    _e(
        "soil-probe-above-surface",
        "coupled",
        {"probes[2].z": 0.5},
        "probes[2].z = 0.5 is above the substructure's top surface",
    ),
    _e(
        "soil-probe-below-block",
        "coupled",
        {"probes[2].z": -5.0},
        "probes[2].z = -5.0 is below the substructure",
        "[-1.2, 0]",
    ),
    _e(
        "soil-probe-beside-block", "coupled", {"probes[2].y": 10.0}, "probes[2].y = 10.0 is outside"
    ),
    _e(
        "interface-damping-ratio",
        "coupled",
        {"substructure.interface": {"damping_ratio": 2.0}},
        "substructure.interface.damping_ratio = 2.0",
    ),
    _e(
        "interface-stiffness-one-value",
        "coupled",
        {"substructure.interface": {"stiffness": [1e9]}},
        "substructure.interface.stiffness",
    ),
    _e(
        "interface-stiffness-negative",
        "coupled",
        {"substructure.interface": {"stiffness": [1e9, -1e9]}},
        "substructure.interface.stiffness[1] = -1000000000.0",
    ),
    _e(
        "interface-penalty-zero",
        "coupled",
        {"substructure.interface": {"penalty": 0.0}},
        "substructure.interface.penalty = 0.0",
    ),
    _e(
        "interface-unknown-key",
        "coupled",
        {"substructure.interface": {"friction": 0.3}},
        "substructure.interface.friction",
    ),
    _e(
        "layer-integration-unknown",
        "coupled",
        {"segments[0].layers[1].integration": "semi"},
        "segments[0].layers[1].integration = 'semi'",
        "'explicit' or 'implicit'",
    ),
    _e(
        "layer-material-undefined",
        "coupled",
        {"segments[0].layers[0].material": "granite"},
        "segments[0].layers[0].material = 'granite' is not defined",
    ),
    _e(
        "layer-thickness-negative",
        "coupled",
        {"segments[0].layers[0].thickness": -0.3},
        "segments[0].layers[0].thickness = -0.3",
    ),
    _e(
        "first-layers-missing",
        "coupled",
        {"segments[0].layers": DROP},
        "segments[0].layers is required",
    ),
    _e("substructure-no-width", "coupled", {"substructure.width": DROP}, "give width"),
    _e(
        "element-size-reversed",
        "coupled",
        {"substructure.element_size": {"near": 1.2, "far": 0.6}},
        "substructure.element_size.far = 0.6 must be >= near = 1.2",
    ),
    _e(
        "element-size-grading",
        "coupled",
        {"substructure.element_size.grading": 5.0},
        "substructure.element_size.grading = 5.0",
    ),
    _e(
        "boundary-unknown",
        "coupled",
        {"substructure.boundaries.sides": "sticky"},
        "substructure.boundaries.sides = 'sticky'",
    ),
    _e("f_max-negative", "coupled", {"substructure.f_max": -40.0}, "substructure.f_max = -40.0"),
    _e(
        "mesh-under-track",
        "coupled",
        {"substructure.mesh": "block.msh"},
        "substructure: width, element_size, boundaries cannot be combined with mesh",
    ),
    _e(
        "boundary-coefficient-negative",
        "coupled",
        {"substructure.boundary_coefficients": [1.0, -1.0]},
        "substructure.boundary_coefficients[1] = -1.0",
    ),
    # --- soil only
    _e(
        "block-length-negative", "soil", {"substructure.length": -6.0}, "substructure.length = -6.0"
    ),
    _e(
        "block-no-layers",
        "soil",
        {"substructure.layers": []},
        "substructure.layers must list at least one layer",
    ),
    _e(
        "block-layer-material",
        "soil",
        {"substructure.layers[0].material": "mud"},
        "substructure.layers[0].material = 'mud' is not defined",
    ),
    _e("block-probe-above", "soil", {"probes[1].z": 0.5}, "probes[1].z = 0.5 is outside the block"),
    _e("block-probe-below", "soil", {"probes[1].z": -10.0}, "probes[1].z = -10.0 is outside"),
    _e("block-load-beside", "soil", {"loads[0].y": 10.0}, "loads[0].y = 10.0 is outside the block"),
    _e(
        "block-viscoelastic",
        "soil",
        {"substructure.boundaries.bottom": "viscoelastic"},
        "substructure.boundaries.bottom = 'viscoelastic' is available under a track only",
    ),
    _e(
        "block-material-young-missing",
        "soil",
        {"materials[0].E": DROP},
        "materials[0].young: required",
    ),
    _e(
        "block-mesh-boundaries-without-mesh",
        "soil",
        {"substructure.mesh_boundaries": {"bottom": "fixed"}},
        "substructure.mesh_boundaries needs mesh",
    ),
    _e(
        "block-without-length",
        "soil",
        {"substructure.length": DROP},
        "needs substructure.length and substructure.layers",
    ),
    # --- a track on a user mesh
    _e(
        "mesh-track-layers",
        "mesh_track",
        {"segments[0].layers": [{"material": "soil", "thickness": 1.0}]},
        "segments[0].layers cannot be combined with substructure.mesh",
    ),
    _e(
        "mesh-track-not-covered",
        "mesh_track",
        {"segments[0].x1": 7.5},
        "substructure.mesh = ",
        "the top surface does not cover the track",
        "of segments[0] ('slab')",
        "at (x, y) = (",
        built=True,
    ),
    _e(
        "mesh-track-viscoelastic",
        "mesh_track",
        {"substructure.mesh_boundaries.bottom": "viscoelastic"},
        "substructure.mesh_boundaries.bottom = 'viscoelastic': not available on a user mesh",
    ),
    _e(
        "mesh-track-sleepers-without-support",
        "mesh_track",
        {
            "segments[0].type": "ballasted",
            "segments[0].slab": DROP,
            "segments[0].sleeper": {"length": 2.6},
        },
        "segments[0].support = { modulus = ... } (N/m³) is required on a user mesh",
    ),
    _e(
        "mesh-track-tie-unknown",
        "mesh_track",
        {"substructure.interface": {"tie": "nodes"}},
        "substructure.interface.tie = 'nodes'",
    ),
    _e(
        "tie-without-mesh",
        "coupled",
        {"substructure.interface": {"tie": "area"}},
        "interface.tie = 'area' applies to a user mesh (substructure.mesh) only",
    ),
    # --- user meshes (the mesh file itself: tests/test_malformed_inputs.py)
    _e(
        "mesh-missing-file",
        "mesh",
        {"substructure.mesh": "no-such-mesh.msh"},
        "substructure.mesh = 'no-such-mesh.msh': no such file",
    ),
    _e(
        "mesh-suffix",
        "mesh",
        {"substructure.mesh": "{mesh_stl}"},
        "substructure.mesh = ",
        "unknown mesh file type '.stl'",
    ),
    _e("mesh-empty-name", "mesh", {"substructure.mesh": ""}, "substructure.mesh = ''"),
    _e(
        "mesh-with-layers",
        "mesh",
        {"substructure.length": 6.0},
        "substructure.length cannot be combined with mesh",
    ),
    _e(
        "mesh-face-set-unknown",
        "mesh",
        {"substructure.mesh_boundaries.base": "fixed"},
        "substructure.mesh_boundaries: no face set 'base'",
        built=True,
    ),
    _e(
        "mesh-material-undefined",
        "mesh",
        {"materials[0].name": "clay"},
        "substructure.mesh = ",
        "['soil'] of its hexahedra name no material",
        built=True,
    ),
    _e(
        "mesh-viscoelastic",
        "mesh",
        {"substructure.mesh_boundaries.bottom": "viscoelastic"},
        "substructure.mesh_boundaries.bottom = 'viscoelastic' is available under a track only",
    ),
    _e(
        "mesh-probe-outside",
        "mesh",
        {"probes[0].z": -50.0},
        "probes[0] ('surface'): (3.5, 0, -50) m is outside the mesh",
        built=True,
    ),
    _e(
        "mesh-load-outside",
        "mesh",
        {"loads[0].x": 30.0},
        "loads[0]: no upward-facing boundary face",
        built=True,
    ),
    _e(
        "mesh-boundary-unknown",
        "mesh",
        {"substructure.mesh_boundaries.bottom": "glued"},
        "substructure.mesh_boundaries.bottom = 'glued'",
    ),
    # --- failed fasteners (issue 18): a set outside the track, a rail or count that is not
    _e(
        "fasteners-outside",
        "track",
        {"segments[0].failed_fasteners": [{"rail": "left", "first_x": 20.0, "count": 5}]},
        "segments[0].failed_fasteners[0].first_x = 20.0 m lies outside segment 'deck'",
        built=True,
    ),
    _e(
        "fasteners-too-many",
        "track",
        {"segments[0].failed_fasteners": [{"first_x": 3.0, "count": 50}]},
        "segments[0].failed_fasteners[0].count = 50",
        "has only 5 seats",
        built=True,
    ),
    _e(
        "fasteners-seat-index",
        "track",
        {"segments[0].failed_fasteners": [{"seats": [2, 10]}]},
        "segments[0].failed_fasteners[0].seats = [2, 10]",
        built=True,
    ),
    _e(
        "fasteners-count-zero",
        "track",
        {"segments[0].failed_fasteners": [{"first_x": 3.0, "count": 0}]},
        "segments[0].failed_fasteners[0].count = 0",
    ),
    _e(
        "fasteners-rail-unknown",
        "track",
        {"segments[0].failed_fasteners": [{"rail": "middle", "first_x": 3.0, "count": 2}]},
        "segments[0].failed_fasteners[0].rail = 'middle'",
    ),
    _e(
        "fasteners-rail-missing",
        "track",
        {"segments[0].failed_fasteners": [{"rail": "right", "first_x": 3.0, "count": 2}]},
        "segments[0].failed_fasteners[0].rail = 'right'",
        built=True,
    ),
    _e(
        "fasteners-low-straight",
        "track",
        {"segments[0].failed_fasteners": [{"rail": "low", "first_x": 3.0, "count": 2}]},
        "segments[0].failed_fasteners[0].rail = 'low' needs two rails on a curve",
        built=True,
    ),
    _e(
        "fasteners-factor",
        "track",
        {"segments[0].failed_fasteners": [{"first_x": 3.0, "count": 2, "factor": 1.5}]},
        "segments[0].failed_fasteners[0].factor = 1.5",
    ),
    # --- curves (issue 18): a zero radius, a negative length, a cant beyond the limit
    _e(
        "curve-radius-zero",
        "track",
        {"alignment": [{"start": 0.0, "radius": 0.0, "arc_length": 10.0}]},
        "alignment[0].radius = 0.0",
    ),
    _e(
        "curve-length-negative",
        "track",
        {"alignment": [{"start": 0.0, "radius": 7000.0, "arc_length": 10.0, "entry_length": -5}]},
        "alignment[0].entry_length = -5",
    ),
    _e(
        "curve-cant-mm",
        "track",
        {"alignment": [{"start": 0.0, "radius": 7000.0, "arc_length": 10.0, "cant": 150.0}]},
        "alignment[0]",
        "cant = 150.0 m is above the maximum 0.18 m",
    ),
    _e(
        "curve-overlap",
        "track",
        {
            "alignment": [
                {"start": 0.0, "radius": 7000.0, "arc_length": 10.0},
                {"start": 5.0, "radius": 3000.0, "arc_length": 10.0},
            ]
        },
        "alignment[1].start = 5.0 m lies before alignment[0] ends",
    ),
]
