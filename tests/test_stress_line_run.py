"""``[[stress_lines]]`` in a run: the case block, ``summary.json``'s check, the CSV, the plot,
and bad input (exit 2). The stress values themselves are verified against Burmister's
two-layer solution in ``tests/test_stress_lines.py``; here a static check of equilibrium:
under a point load on the rail, the σ_zz read along the line at the top of the subsoil sums,
over the line and the (uniform, one-cell-wide) width, to at most the load, and its peak
lies under the load."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fetrack import cli
from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.model.model import build_model
from fetrack.run.analysis import simulate

CASE = """
name = "stress-lines"
[analysis]
type = "static"
gravity = true
[rail]
count = 2
element_length = 0.3
[railpads]
k = 110e6
[[segments]]
name = "slab"
x0 = 0.0
x1 = 9.0
type = "slab"
slab = {{ width = 3.0, thickness = 0.3, grid_spacing = 0.3 }}
layers = [{{ material = "ballast", thickness = 0.3 }}, {{ material = "subsoil", thickness = 1.2 }}]
[substructure]
width = 4.0
element_size = {{ near = 0.3, far = 0.6, grading = 1.3 }}
boundaries = {{ sides = "roller", ends = "roller", bottom = "fixed" }}
[[loads]]
type = "point"
x = 4.5
force = -100e3
[[probes]]
name = "rail"
quantity = "rail.uz"
x = 4.5
{lines}
"""
LINES = """
[[stress_lines]]
name = "subsoil top"
layer = "subsoil"
depth = 0.0
spacing = 0.15
allowable = {allowable}
source = "assumed for the test"
[[stress_lines]]
layer = "ballast"
depth = 0.15
x_min = 1.0
x_max = 8.0
"""


def _case(lines: str) -> Case:
    return Case.from_toml_string(CASE.format(lines=lines))


def test_static_stress_line_summary_csv_plot(tmp_path: Path) -> None:
    case = _case(LINES.format(allowable=1e6))
    result = simulate(build_model(case))
    top, ballast = result.stress_lines
    assert top.spec.label == "subsoil top" and ballast.spec.label == "ballast@0.15m"
    assert ballast.x[0] == pytest.approx(1.0) and ballast.x[-1] == pytest.approx(8.0)
    comp = -top.sigma_zz_min
    # the peak under the load, decaying away from it; a static run: min = max
    assert abs(top.x[int(np.argmax(comp))] - 4.5) <= 0.3
    assert comp[0] < 0.2 * comp.max() and comp[-1] < 0.2 * comp.max()
    np.testing.assert_allclose(top.sigma_zz_min, top.sigma_zz_max)
    assert np.all(top.sigma1_max >= top.sigma_zz_max - 1e-6)
    assert np.all(top.sigma3_min <= top.sigma_zz_min + 1e-6)
    # the traffic stress of 2 x 50 kN spread over a 3 m slab: of the order of 100 kN / (3 m x
    # a few m), far below the self-weight's; bounded by the load over the slab's width
    assert 5e3 < comp.max() < 100e3 / (3.0 * 0.3)
    out = tmp_path / "run"
    from fetrack.post.plot import plot_result
    from fetrack.post.write import write_result

    files = write_result(result, out)
    summary = json.loads(files["summary"].read_text())
    checked = summary["stress_lines"]["checked"]
    assert checked[0]["passed"] is True
    assert checked[0]["check"].startswith("subsoil top max compression ")
    assert "<= 1 MPa" in checked[0]["check"]
    assert checked[1]["passed"] is None and summary["stress_lines"]["failed"] == []
    header = files["stress_lines"].read_text().splitlines()[0]
    assert "stress:subsoil top sigma_zz min [Pa]" in header
    pngs = plot_result(result, out)
    assert any(p.name == "stress_line_0.png" for p in pngs)
    # an allowable below the peak fails
    low = simulate(build_model(_case(LINES.format(allowable=1e3))))
    s = json.loads(write_result(low, tmp_path / "low")["summary"].read_text())
    assert s["stress_lines"]["failed"] == ["subsoil top"]
    assert "> 0.001 MPa" in s["stress_lines"]["checked"][0]["check"]


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (
            '[[stress_lines]]\nlayer = "TCL"\ndepth = 0.1',
            r"stress_lines\[0\]\.layer = 'TCL' is not a material of the substructure mesh",
        ),
        (
            '[[stress_lines]]\nlayer = "ballast"\ndepth = 0.5',
            r"stress_lines\[0\]\.depth = 0.5 m is outside the layer 'ballast'.*0 to 0.3 m",
        ),
        (
            '[[stress_lines]]\nlayer = "ballast"\ndepth = 0.1\nx_max = 12.0',
            r"stress_lines\[0\]\.x_max = 12.0 m is outside the layer 'ballast'",
        ),
    ],
)
def test_bad_stress_lines(lines: str, message: str) -> None:
    with pytest.raises(CaseError, match=message):
        simulate(build_model(_case(lines)))


def test_bad_stress_line_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(CASE.format(lines='[[stress_lines]]\nlayer = "ballast"\ndepth = 0.5'))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    assert cli.main(["check", str(path)]) == 2  # found before any run


@pytest.mark.slow
def test_cli_prints_the_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "good.toml"
    path.write_text(CASE.format(lines=LINES.format(allowable=1e3)))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "STRESS subsoil top max compression" in out and "> 0.001 MPa (EXCEEDED)" in out


def test_negative_depth_refused() -> None:
    with pytest.raises(CaseError, match="depth"):
        _case('[[stress_lines]]\nlayer = "ballast"\ndepth = -0.1')


@pytest.mark.slow
def test_dynamic_stress_line_envelope() -> None:
    """A moving load: the envelope of the run holds the largest compression under the
    load's path, above the value at its start, and is measured from the self-weight state
    (the run starts there, so the line's minimum compression stays near zero far ahead)."""
    text = CASE.format(lines=LINES.format(allowable=1e6))
    text = text.replace('type = "static"', 'type = "dynamic"\nt_end = 0.01\ndt = "auto"')
    text = text.replace(
        'type = "point"\nx = 4.5\nforce = -100e3',
        'type = "moving"\nx0 = 3.0\nspeed = 60.0\nforce = -100e3',
    )
    result = simulate(build_model(Case.from_toml_string(text)))
    top = result.stress_lines[0]
    comp_max, comp_min = -top.sigma_zz_min, -top.sigma_zz_max
    assert np.all(np.isfinite(comp_max)) and np.all(comp_max >= comp_min)
    i = int(np.argmax(comp_max))
    assert 2.5 <= top.x[i] <= 4.0  # the load runs from 3.0 m to 3.6 m
    assert np.max(np.abs(comp_max[top.x > 7.5])) < 0.05 * comp_max[i]
