"""``fetrack check`` before a long run and ``fetrack sweep --dry-run``: fast, and right.

What a user relies on: that check answers in seconds (it must not run the slow stability
iteration unless asked), that its number of steps is the run's (``--exact-step``) or a safe
upper bound within a few per cent of it, and that its memory figure is the whole run's peak
resident memory, not the track's matrices alone (measured here against a real run's peak RSS).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from test_element_bound import BLOCK, COUPLED

from fetrack import cli
from fetrack.case import Case
from fetrack.integrators import stability
from fetrack.model.model import build_model
from fetrack.run.analysis import time_grid
from fetrack.run.coupled import coupled_time_step
from fetrack.run.estimate import estimate_memory, plan_steps
from fetrack.run.soil import soil_time_grid

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "examples" / "combined_transition.toml"


def _steps_and_dt(out: str) -> tuple[float, int, bool]:
    m = re.search(r"time step\s+(\S+) s \(.*\); (at most )?([\d,]+) steps", out)
    assert m is not None, out
    return float(m[1]), int(m[3].replace(",", "")), m[2] is None


def _refuse(*args: object, **kwargs: object) -> None:
    """Stands in for the power iteration (seconds to minutes on a large model)."""
    raise AssertionError("fetrack check ran the power iteration")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _power_run(text: str) -> str:
    """The case with ``analysis.stable_step = "power"``: the run's power iteration."""
    return text.replace('type = "dynamic"\n', 'type = "dynamic"\nstable_step = "power"\n', 1)


@pytest.mark.parametrize("young", [80e6, 400e6])
def test_check_of_a_coupled_case_gives_a_safe_step_count_without_the_slow_iteration(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    young: float,
):
    """``stable_step = "power"``: soft ground: the track's own step (200 Hz resolution) is
    below the soil's bound, so check's grid is the run's exactly. Stiff ground: the soil's
    bound sets the step; check's guaranteed bound gives at least the run's number of steps and
    at most 3 % more.

    The reference critical step is ARPACK's (accurate to 1e-8): the run's power iteration
    needs 5,000 iterations on this small regular mesh, and its estimate is from above, so the
    run takes at most the steps of ``0.8 × critical step``."""
    text = _power_run(COUPLED.replace("E = 80e6", f"E = {young!r}"))
    path = _write(tmp_path, "c.toml", text)
    model = build_model(Case.from_toml(path))
    a = model.case.analysis
    critical = model.coupled.soil_stable_time_step(method="lanczos").dt_max
    track = time_grid(model)
    soil_limited = track.dt > a.dt_safety * critical
    assert soil_limited == (young > 1e8)
    most_steps = math.ceil(track.t_end / (a.dt_safety * critical) - 1e-9)  # >= the run's
    monkeypatch.setattr(stability, "_power", _refuse)
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    dt, n_steps, exact = _steps_and_dt(out)
    if soil_limited:
        assert not exact and "guaranteed soil bound" in out
        assert n_steps >= most_steps  # never fewer steps than the run: a safe plan
        assert n_steps <= 1.03 * most_steps
        assert dt <= a.dt_safety * critical
    else:
        assert exact and n_steps == track.n_steps
        assert dt == pytest.approx(track.dt, rel=1e-3)


@pytest.mark.parametrize("young", [80e6, 400e6], ids=["soft", "stiff"])
def test_the_run_takes_its_step_from_the_element_bound_by_default(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    young: float,
):
    """Default ``stable_step = "element"``: neither check nor the run's grid runs the power
    iteration; check's grid is the run's exactly, and the step is below ``dt_safety ×`` the
    critical step (ARPACK, independent of both bounds) and, soil-limited, within 3 % of it."""
    path = _write(tmp_path, "c.toml", COUPLED.replace("E = 80e6", f"E = {young!r}"))
    model = build_model(Case.from_toml(path))
    a = model.case.analysis
    critical = model.coupled.soil_stable_time_step(method="lanczos").dt_max
    monkeypatch.setattr(stability, "_power", _refuse)
    run_grid, bound = coupled_time_step(model, time_grid(model))
    assert bound.method == "element"
    assert cli.main(["check", str(path)]) == 0
    dt, n_steps, exact = _steps_and_dt(capsys.readouterr().out)
    assert exact and n_steps == run_grid.n_steps
    assert dt == pytest.approx(run_grid.dt, rel=1e-3)
    assert run_grid.dt <= a.dt_safety * critical
    if young > 1e8:  # the soil's bound sets the step
        assert run_grid.dt >= 0.97 * a.dt_safety * critical


@pytest.mark.parametrize("method", ["element", "power"])
def test_check_exact_step_is_the_runs_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], method: str
):
    """``--exact-step`` runs the run's own estimate: the same grid, bit for bit."""
    path = _write(tmp_path, "block.toml", BLOCK if method == "element" else _power_run(BLOCK))
    model = build_model(Case.from_toml(path))
    run_grid = soil_time_grid(model.soil)
    assert cli.main(["check", str(path), "--exact-step"]) == 0
    dt, n_steps, exact = _steps_and_dt(capsys.readouterr().out)
    assert exact and n_steps == run_grid.n_steps
    assert dt == pytest.approx(run_grid.dt, rel=1e-3)
    plan = plan_steps(model, exact=True)
    assert plan is not None and plan.exact
    assert (plan.dt, plan.n_steps) == (run_grid.dt, run_grid.n_steps)
    assert plan.bound is not None and plan.bound.dt_max == run_grid.bound.dt_max
    assert plan.bound.method == method


@pytest.mark.slow
def test_check_exact_step_is_the_runs_grid_on_the_substructure(tmp_path: Path):
    path = _write(tmp_path, "c.toml", _power_run(COUPLED.replace("E = 80e6", "E = 400e6")))
    model = build_model(Case.from_toml(path))
    run_grid, bound = coupled_time_step(model, time_grid(model))
    plan = plan_steps(model, exact=True)
    assert plan is not None and plan.exact
    assert (plan.dt, plan.n_steps) == (run_grid.dt, run_grid.n_steps)
    assert plan.bound is not None and plan.bound.dt_max == bound.dt_max


def test_check_of_a_soil_block_is_fast_and_safe(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
):
    """Issue 10: a ~200-hexahedron soil block took 27 s in check (1,739 power iterations)."""
    path = _write(tmp_path, "block.toml", _power_run(BLOCK))
    model = build_model(Case.from_toml(path))
    run_grid = soil_time_grid(model.soil)
    monkeypatch.setattr(stability, "_power", _refuse)
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Zhai explicit: bound" in out
    _, n_steps, _ = _steps_and_dt(out)
    assert run_grid.n_steps <= n_steps <= 1.3 * run_grid.n_steps


def test_check_of_a_track_case_gives_the_runs_steps(capsys: pytest.CaptureFixture[str]):
    """A track-only case's step does not depend on a stability estimate: exact."""
    case_path = ROOT / "examples" / "moving_load_rigid_base.toml"
    grid = time_grid(build_model(Case.from_toml(case_path)))
    assert cli.main(["check", str(case_path)]) == 0
    _, n_steps, exact = _steps_and_dt(capsys.readouterr().out)
    assert exact and n_steps == grid.n_steps


#: File-backed resident pages at the end of the soil block's run in a warm environment
#: (129 MB measured 2026-12-18), bytes.
WARM_FILE_PAGES = 130e6


def _peak_rss_of_a_run(case: Path, out: Path) -> float:
    """Peak resident memory (bytes) of ``fetrack run`` in a fresh process.

    Read from ``VmHWM`` in ``/proc/self/status``: the high-water mark of the process's own
    memory (``ru_maxrss`` would also carry the forking parent's, the test process's)."""
    code = (
        "import sys\n"
        "from fetrack import cli\n"
        f"rc = cli.main(['run', {str(case)!r}, '--out', {str(out)!r}, '--quiet'])\n"
        "status = open('/proc/self/status').read()\n"
        "peak = status.split('VmHWM:')[1].split()\n"
        "files = status.split('RssFile:')[1].split()\n"
        "print(peak[0], peak[1], files[0], files[1])\n"
        "sys.exit(rc)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    peak, unit, files, files_unit = proc.stdout.split()[-4:]
    assert unit == files_unit == "kB"
    # VmHWM counts the shared libraries' file-backed pages, and how many of them a process maps
    # depends on the page cache, not on the run: the same soil-block run in two environments
    # with identical packages measured RssFile 129 and 213 MB at its end, RssAnon 102 MB in
    # both (2026-12-18). File pages beyond a warm environment's count are not the run's.
    extra_file_pages = max(0.0, 1024.0 * float(files) - WARM_FILE_PAGES)
    return 1024.0 * float(peak) - extra_file_pages


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/status")
@pytest.mark.parametrize(
    "text", [BLOCK, pytest.param(COUPLED, marks=pytest.mark.slow)], ids=["soil", "coupled"]
)
def test_memory_estimate_is_the_runs_peak_resident_memory(tmp_path: Path, text: str):
    """The issue: check printed 8.8 MB (the track's matrices) for a run that used 750 MB.
    Here small runs (a soil block; a track on a layered soil, whose power iteration takes
    thousands of iterations): the estimate within 25 % of the measured peak."""
    data = Case.from_toml_string(text).to_dict()
    data["output"] = {"plots": False}
    case = tmp_path / "c.toml"
    case.write_text(tomli_w.dumps(data))
    estimate = sum(i.value for i in estimate_memory(build_model(Case.from_toml(case))))
    measured = _peak_rss_of_a_run(case, tmp_path / "run")
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "completed"
    # the file pages left over (see _peak_rss_of_a_run) still vary: two identical fresh virtual
    # environments measured `import numba` at 54 MB and 115 MB (2026-12-17). Hence 25 % or
    # 100 MB, whichever is larger.
    assert abs(estimate - measured) <= max(0.25 * measured, 100e6)


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/status")
def test_memory_estimate_of_the_quick_reference_run(tmp_path: Path):
    """The quick reference case: 0.74 GB estimated against 0.77 GB measured (2026-12-17)."""
    from fetrack.study.variants import quick_case

    estimate = sum(
        i.value for i in estimate_memory(build_model(quick_case(Case.from_toml(REFERENCE))))
    )
    data = quick_case(Case.from_toml(REFERENCE)).to_dict()
    data["output"]["vtk"] = None
    data["output"]["picture"] = False
    case = tmp_path / "quick.toml"
    case.write_text(tomli_w.dumps(_without_none(data)))
    measured = _peak_rss_of_a_run(case, tmp_path / "run")
    assert 0.85 * measured <= estimate <= 1.15 * measured


def _without_none(value):  # type: ignore[no-untyped-def]
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


def test_sweep_dry_run_estimates_every_member_and_the_total(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
):
    base = _write(tmp_path, "base.toml", COUPLED)
    study = tmp_path / "study.toml"
    study.write_text(
        tomli_w.dumps(
            {
                "name": "pads",
                "base": str(base),
                "vary": {"railpads.k": [60e6, 110e6], "loads[0].speed": [40.0, 80.0]},
                "run": {"workers": 2},
            }
        )
    )
    monkeypatch.setattr(stability, "_power", _refuse)
    assert cli.main(["sweep", str(study), "--dry-run", "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^run   (\S+) .*?([\d,]+) steps, ([\d.]+) MB, ≈ ([\d.]+) s$", out, re.M)
    assert len(rows) == 4, out
    # t_end is given (0.01 s): the same number of steps for every member
    steps = [int(r[1].replace(",", "")) for r in rows]
    assert len(set(steps)) == 1
    total = re.search(r"estimate: ([\d,]+) steps in total, ≈ (\S+) s .* peak memory (\S+) MB", out)
    assert total is not None, out
    assert int(total[1].replace(",", "")) == sum(steps)
    assert float(total[2]) == pytest.approx(
        sum(float(r[3]) for r in rows), abs=1.0
    )  # printed rounded
    assert float(total[3]) == pytest.approx(2 * max(float(r[2]) for r in rows), rel=0.01)
    assert not (tmp_path / "s").exists()  # nothing ran, nothing written


def test_a_given_step_between_the_bounds_is_flagged_and_exact_step_decides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    """A given ``dt`` above the guaranteed bound but below the run's: check accepts it with a
    note (the steps are exact: the step is given); ``--exact-step`` answers as the run will,
    also for a ``dt`` above the run's bound (refused, exit 2, the bound in the message)."""
    from fetrack.run.soil import soil_stable_step
    from fetrack.run.step_bound import soil_model_bound

    block = _power_run(BLOCK)
    soil = build_model(Case.from_toml_string(block)).soil
    guaranteed, run_bound = soil_model_bound(soil).dt_max, soil_stable_step(soil).dt_max
    assert guaranteed < run_bound
    between = 0.5 * (guaranteed + run_bound)
    path = _write(
        tmp_path, "b.toml", block.replace("t_end = 0.1", f"t_end = 0.1\ndt = {between!r}")
    )
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    _, n_steps, exact = _steps_and_dt(out)
    assert exact and n_steps == math.ceil(0.1 / between - 1e-9)
    assert "above the guaranteed bound" in out and "--exact-step" in out
    assert cli.main(["check", str(path), "--exact-step"]) == 0
    too_long = _write(
        tmp_path, "c.toml", block.replace("t_end = 0.1", f"t_end = 0.1\ndt = {1.01 * run_bound!r}")
    )
    assert cli.main(["check", str(too_long), "--exact-step"]) == 2
    assert "exceeds the stability bound" in capsys.readouterr().err
