"""What ``fetrack run`` prints and ``fetrack --help`` shows, as a user reads them.

The expectations of the issue: every stage with its time and the whole wall time (the demo's
printed time left out set-up and plotting), peaks in mm and kN with four significant figures
(they were metres to six), every file written (only the CSV/JSON were listed), a steady
remaining-time estimate (it swung 1:45 → 1:05 → 1:26), plain help text (it showed RST markup).
"""

from __future__ import annotations

import io
import itertools
import json
import re
import sys
from pathlib import Path

import pytest
import tqdm.std

from fetrack import cli
from fetrack.case import Case
from fetrack.cli.console import display_value, format_peak
from fetrack.run.timeloop import time_loop

ROOT = Path(__file__).resolve().parents[1]
MOVING = ROOT / "examples" / "moving_load_rigid_base.toml"


def _short_moving_case(tmp_path: Path) -> Path:
    """The moving-load example over 0.1 s with VTK frames (a sub-folder of files)."""
    case = Case.from_toml(MOVING).with_values(
        {"analysis.t_end": 0.1, "output.vtk": {"every": 0.02, "fields": ["u"]}}
    )
    path = tmp_path / "moving.toml"
    case.to_toml(path)
    return path


def test_run_prints_stages_total_every_file_and_peaks_in_mm_and_kn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    out = tmp_path / "run"
    assert cli.main(["run", str(_short_moving_case(tmp_path)), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    # format_seconds prints 0.1 s below 10 s, whole seconds above (a loaded machine gets there)
    pattern = r"^(build|analysis|outputs|plots|total)\s+(?:(\d+) min )?([\d.]+) s"
    times, halves = {}, {}
    for m in re.finditer(pattern, text, re.M):
        times[m[1]] = 60 * float(m[2] or 0) + float(m[3])
        halves[m[1]] = 0.05 if "." in m[3] else 0.5
    assert set(times) == {"build", "analysis", "outputs", "plots", "total"}, text
    stages = sum(v for k, v in times.items() if k != "total")
    assert times["total"] >= stages - sum(halves.values()) - 1e-9, text
    assert re.search(r"^analysis\s+[\d.]+ s\s+\([\d,]+ steps, [\d.]+ ms per step\)", text, re.M)
    # every file in the folder was written by this run, and every one is reported
    on_disk = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    m = re.search(r"^wrote (\d+) files to (.*)/: (.*)$", text, re.M)
    assert m is not None and int(m[1]) == len(on_disk) and Path(m[2]) == out
    listed = m[3].split(", ")
    top = [f for f in on_disk if "/" not in f]
    assert sorted(f for f in listed if "/" not in f) == sorted(top)
    frames = [f for f in on_disk if f.startswith("frames/")]
    assert f"frames/ {len(frames)} .vtu" in listed and len(frames) >= 2
    assert {"probes.csv", "summary.json", "envelopes.csv", "model.pvd"} <= set(top)
    assert any(f.endswith(".png") for f in top)
    # peaks: the summary's SI values, in mm and kN, to four significant figures
    peaks = json.loads((out / "summary.json").read_text())["peaks"]
    rail = re.search(r"^  rail-mid\s+min\s+(\S+) mm\s+max\s+(\S+) mm$", text, re.M)
    pad = re.search(r"^  pad-mid\s+min\s+(\S+) kN\s+max\s+(\S+) kN$", text, re.M)
    assert rail is not None and pad is not None, text
    assert float(rail[1]) == pytest.approx(1e3 * peaks["rail-mid"]["min"], rel=5e-4)
    assert float(pad[2]) == pytest.approx(1e-3 * peaks["pad-mid"]["max"], rel=5e-4)
    assert len(rail[1].lstrip("-").replace(".", "").lstrip("0")) <= 4


def test_peak_units_and_figures():
    value, unit = display_value(-0.00102887, "m")
    assert value == pytest.approx(-1.02887) and unit == "mm"
    assert display_value(69067.2, "N") == (pytest.approx(69.0672), "kN")
    assert display_value(1.5, "m/s2") == (1.5, "m/s²")
    assert display_value(-2.5e4, "Pa") == (pytest.approx(-25.0), "kPa")
    line = format_peak("LVDT-slab", {"unit": "m", "min": -0.00102887, "max": -0.000395461})
    assert "min    -1.029 mm" in line and "max   -0.3955 mm" in line
    line = format_peak("wheel-1-left", {"unit": "N", "min": 59728.2, "max": 69067.2})
    assert "59.73 kN" in line and "69.07 kN" in line
    ratio = format_peak("ratio", {"unit": "-", "min": -0.0, "max": 0.25})
    assert re.search(r"min\s+0\s+max\s+0\.25$", ratio), ratio  # no "-0", no unit


def test_remaining_time_is_steady_when_the_machine_is_busy_for_a_while(
    monkeypatch: pytest.MonkeyPatch,
):
    """1,000 steps of 0.1 s with a burst of 100 steps at 0.4 s (another job on the cores):
    the remaining time shown never rises much above its first value, nor jumps."""
    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    durations = [0.1] * 300 + [0.4] * 100 + [0.1] * 600

    def step(i: int) -> None:
        clock[0] += durations[i - 1]

    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    time_loop(len(durations), 1e-3, step, "busy")
    shown = re.findall(r"\d+/1000 \[\d\d:\d\d<(\d\d):(\d\d)", err.getvalue())
    remaining = [60 * int(a) + int(b) for a, b in shown]
    assert len(remaining) > 100
    assert max(remaining) <= 1.25 * remaining[0]  # an exponential average: 2.8x
    jumps = [b / a for a, b in itertools.pairwise(remaining) if a > 10]
    assert max(jumps) <= 1.1  # an exponential average: 1.9x from one display to the next


def test_help_is_plain_text():
    parser = cli.build_parser()
    texts = [parser.format_help()]
    sub = next(a for a in parser._actions if a.dest == "command")
    texts += [p.format_help() for p in sub.choices.values()]  # type: ignore[union-attr]
    for text in texts:
        assert "``" not in text and ":func:" not in text and ":mod:" not in text
    assert "exit status:" in texts[0] and "  2  input error" in texts[0]
    assert "fetrack run examples/combined_transition.toml --quick" in texts[0]
    check = sub.choices["check"].format_help()  # type: ignore[union-attr]
    assert "wall time" in check and "at most the steps printed" in check
