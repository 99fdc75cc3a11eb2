"""Bad bridge and stack input: a CaseError naming the field, and exit status 2 from the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
import tomli_w

from fetrack import cli
from fetrack.case import Case
from fetrack.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples/seed003_bridge.toml"
DROP = object()  # removes the entry

MISTAKES = {
    "girders do not fill the segment": (
        {("bridge", "girder", "length"): 30.0},
        r"bridge.girder.length = 30.0 m .* does not fit the segment",
    ),
    "span longer than the girder": (
        {("bridge", "girder", "span"): 25.0},
        r"bridge.girder.span = 25.0 m exceeds bridge.girder.length = 24.6 m",
    ),
    "settlement of a support that does not exist": (
        {("bridge", "settlements", 0, "pier"): 9},
        r"bridge.settlements\[0\].pier = 9 does not exist: .* supports 0 … 8",
    ),
    "bearing without stiffness": (
        {("bridge", "bearings", "stiffness"): 0.0},
        r"segments\[0\].bridge.bearings.stiffness = 0.0",
    ),
    "negative bearing stiffness": (
        {("bridge", "bearings", "stiffness"): -7.5e8},
        r"segments\[0\].bridge.bearings.stiffness = -750000000.0",
    ),
    "slabs longer than the girder": (
        {("stack", "layers", 0, "length"): 30.0},
        r"stack.layers\[0\].length = 30.0 m is longer than the girder",
    ),
    "stack on a segment that is not layered": (
        {("type",): "slab"},
        r"stack is only allowed in a 'layered' segment",
    ),
    "settlement history with times not increasing": (
        {
            ("bridge", "settlements", 0, "value"): DROP,
            ("bridge", "settlements", 0, "history"): [[0.0, 0.0], [0.5, 0.004], [0.5, 0.01]],
        },
        r"segments\[0\].bridge.settlements\[0\].*history times must be strictly increasing: "
        r"history\[2\]\[0\] = 0.5 s is not after history\[1\]\[0\] = 0.5 s",
    ),
    "settlement history of a support that does not exist": (
        {
            ("bridge", "settlements", 0, "value"): DROP,
            ("bridge", "settlements", 0, "pier"): 12,
            ("bridge", "settlements", 0, "history"): [[0.0, 0.0], [1.0, 0.01]],
        },
        r"bridge.settlements\[0\].pier = 12 does not exist: .* supports 0 … 8",
    ),
    "settlement history of one row": (
        {
            ("bridge", "settlements", 0, "value"): DROP,
            ("bridge", "settlements", 0, "history"): [[0.0, 0.01]],
        },
        r"segments\[0\].bridge.settlements\[0\].*needs at least two rows",
    ),
    "settlement with both value and history": (
        {("bridge", "settlements", 0, "history"): [[0.0, 0.0], [1.0, 0.01]]},
        r"segments\[0\].bridge.settlements\[0\].*give value .* or history .* exactly one",
    ),
    "grillage without the bearings' lateral spacing": (
        {("stack", "grillage"): True, ("bridge", "girder", "torsion_constant"): 20.0},
        r"bridge.bearings.lateral_spacing \(m, > 0\) is required under a grillage stack",
    ),
    "grillage on pier springs": (
        {
            ("stack", "grillage"): True,
            ("bridge", "girder", "torsion_constant"): 20.0,
            ("bridge", "bearings", "lateral_spacing"): 4.5,
            ("bridge", "piers"): {"stiffness": 1e10},
        },
        r"bridge.piers.stiffness = 10000000000.0 N/m: a grillage stack .* needs rigid supports",
    ),
    "unknown girder material": (
        {("bridge", "girder", "material"): "unobtainium"},
        r"segments\[0\].bridge.girder.material = 'unobtainium' is not defined",
    ),
}


def _edited(values: dict) -> dict:
    """The example's data with the bridge segment's entries at the key paths changed."""
    data = Case.from_toml(EXAMPLE).to_dict()
    for path, value in values.items():
        node = data["segments"][0]
        for step in path[:-1]:
            node = node[step]
        if value is DROP:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return data


@pytest.mark.parametrize("name", sorted(MISTAKES))
def test_bad_bridge_input_names_the_field(name: str, tmp_path: Path, capsys):
    values, message = MISTAKES[name]
    data = _edited(values)
    with pytest.raises(CaseError, match=message):
        Case.from_dict(data)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert cli.main(["check", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_settlement_needs_gravity():
    case = Case.from_toml(EXAMPLE).with_values({"analysis.gravity": False})
    from fetrack.model import build_model

    with pytest.raises(CaseError, match=r"bridge.settlements need analysis.gravity = true"):
        build_model(case)


def test_example_passes_check(tmp_path: Path):
    assert cli.main(["check", str(EXAMPLE)]) == 0
