"""``[[wheel_loads]]``: the wheel load at named points in ``summary.json``.

Reference: at 5 m/s on a uniform rigid deck a wheel's force stays at its static load
``m g`` (the half OBW 10's 13 t axle: 63.765 kN per wheel; ``tests/test_transition.py``
measures within 1 %), so the change at a point it passes is 0 % within 1 %, and against a
given static reference of 85 kN (seed 001's measured static load) it is
``100 (63.765/85 − 1) = −24.98 %``; a point the wheel did not pass has no value.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.model.model import build_model
from fetrack.post.write import write_result
from fetrack.run.analysis import simulate

CASE = """
name = "wheel-points"
[analysis]
type = "dynamic"
t_end = 0.45
[rail]
count = 1
[railpads]
k = 110e6
c = 30e3
[[segments]]
name = "deck"
x0 = 0.0
x1 = 20.0
type = "rigid"
[vehicle]
preset = "OBW10"
speed = 5.0
x0 = 8.0
{envelopes}
{points}
"""
ENVELOPES = '[[envelopes]]\nquantity = "wheel.force"'
POINTS = """
[[wheel_loads]]
name = "deck middle"
x = 9.5
[[wheel_loads]]
name = "measured 85 kN"
x = 9.5
static = 85e3
[[wheel_loads]]
name = "behind"
x = 18.0
"""


def test_wheel_load_points_in_summary(tmp_path: Path) -> None:
    case = Case.from_toml_string(CASE.format(envelopes=ENVELOPES, points=POINTS))
    files = write_result(simulate(build_model(case)), tmp_path)
    points = {p["name"]: p for p in json.loads(files["summary"].read_text())["wheel_loads"]}
    mid = points["deck middle"]
    assert mid["node_x_m"] == pytest.approx(9.5, abs=0.35)
    lead = mid["wheels"][0]
    assert lead["wheel"] == "wheelset1" and lead["static_N"] == pytest.approx(63765.0)
    assert lead["max_change_pct"] == pytest.approx(0.0, abs=1.0)
    assert lead["min_change_pct"] == pytest.approx(0.0, abs=1.0)
    assert mid["wheels"][1]["max_N"] is None  # the trailing wheelset stays behind 4.8 m
    measured = points["measured 85 kN"]
    assert measured["max_change_pct"] == pytest.approx(100 * (63765 / 85e3 - 1), abs=1.0)
    assert points["behind"]["max_change_pct"] is None


def test_wheel_load_points_need_the_envelope_and_a_vehicle() -> None:
    with pytest.raises(CaseError, match=r"wheel_loads\[0\]\.rail = 'left': needs an envelope"):
        Case.from_toml_string(CASE.format(envelopes="", points=POINTS))
    no_vehicle = CASE.format(envelopes="", points=POINTS)
    no_vehicle = no_vehicle[: no_vehicle.index("[vehicle]")] + POINTS
    with pytest.raises(CaseError, match=r"wheel_loads\[0\] \('deck middle'\): needs a \[vehicle\]"):
        Case.from_toml_string(no_vehicle)
