"""The command line: check, run, outputs, input errors without tracebacks, partial results."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fetrack import cli
from fetrack.case import Case
from fetrack.model.model import build_model
from fetrack.run import track_load
from fetrack.run.result import RunStatus

ROOT = Path(__file__).resolve().parents[1]
RIGID = ROOT / "examples" / "rail_on_rigid_base.toml"
MOVING = ROOT / "examples" / "moving_load_rigid_base.toml"


def _fetrack(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fetrack.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )


def test_check_reports_dofs_elements_memory_and_time_step(capsys: pytest.CaptureFixture[str]):
    assert cli.main(["check", str(MOVING)]) == 0
    out = capsys.readouterr().out
    model = build_model(Case.from_toml(MOVING))
    assert f"free DOFs       {model.n_dofs}  (track" in out
    assert "railpads      50" in out  # 30 m at 0.6 m
    assert re.search(r"^memory\s+[\d.]+ (MB|GB) peak \(", out, re.M)  # the whole run's
    assert re.search(r"^wall time\s+≈ ", out, re.M)
    assert "time step" in out and "steps" in out


def test_run_writes_probes_summary_and_plots(tmp_path: Path):
    assert cli.main(["run", str(MOVING), "--out", str(tmp_path), "--quiet"]) == 0
    with (tmp_path / "probes.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time [s]", "rail-mid [m]", "pad-mid [N]"]
    data = np.array(rows[1:], dtype=float)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["case"] == "moving-load-rigid-base"
    assert summary["status"] == "completed"
    assert summary["n_dofs"] == build_model(Case.from_toml(MOVING)).n_dofs
    assert summary["peaks"]["rail-mid"]["min"] == pytest.approx(data[:, 1].min())
    assert data[-1, 0] == pytest.approx(summary["t_end_s"])
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "deformed.png",  # the deformed track at peak rail displacement (fetrack.run.output)
        "envelope_rail_uz_left.png",
        "probes_N.png",
        "probes_m.png",
    ]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("k = 110e6", "k = -110e6"), "railpads.k = -110000000.0: Input should be greater than 0"),
        (('section = "UIC60"', 'section = "UIC66"'), "rail.section = 'UIC66' is not a known"),
        (("x = 15.3   ", "x = 35.0   "), "loads[0].x = 35.0 is outside the model"),
        (("gravity = false", "gravity = false\ngravty = true"), "analysis.gravty"),
        (("element_length = 0.1", "element_length = [0.1]"), "rail.element_length"),
    ],
)
@pytest.mark.parametrize("command", ["check", "run"])
def test_bad_input_exits_nonzero_with_one_message(tmp_path: Path, edit, message, command):
    bad = tmp_path / "bad.toml"
    bad.write_text(RIGID.read_text().replace(*edit))
    proc = _fetrack(
        command, str(bad), *(["--out", str(tmp_path / "o")] if command == "run" else [])
    )
    assert proc.returncode == cli.EXIT_INPUT
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1


def test_missing_file_is_an_input_error():
    proc = _fetrack("check", "no-such-case.toml")
    assert proc.returncode == cli.EXIT_INPUT
    assert "cannot read case file" in proc.stderr and "Traceback" not in proc.stderr


def test_unbuilt_capability_says_so(tmp_path: Path):
    """Modal analysis of a track on the 3D substructure is not built: exit 3, one message."""
    text = (
        RIGID.read_text()
        .replace('type = "static"', 'type = "modal"', 1)
        .replace(
            'type = "rigid"',
            'type = "ballasted"\nsleeper = { length = 2.6 }\n'
            'layers = [{ material = "ballast", thickness = 0.3 }]',
        )
        + "\n[substructure]\nwidth = 4.0\nelement_size = { near = 0.3, far = 0.6 }\n"
    )
    bad = tmp_path / "modal-on-soil.toml"
    bad.write_text(text)
    proc = _fetrack("run", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == cli.EXIT_NOT_IMPLEMENTED, proc.stderr
    assert "not implemented yet" in proc.stderr and "Traceback" not in proc.stderr


def test_refusal_found_by_the_analysis_leaves_no_folder(tmp_path: Path, monkeypatch, capsys):
    """A combination the analysis itself refuses (NotImplementedError after the build): exit 3
    and the output folder the run would have made is not left behind, empty."""
    from fetrack.run import analysis

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise NotImplementedError("this combination is not built")

    monkeypatch.setattr(analysis, "simulate", refuse)
    out = tmp_path / "never"
    assert cli.main(["run", str(MOVING), "--out", str(out), "--quiet"]) == cli.EXIT_NOT_IMPLEMENTED
    assert "not implemented yet: this combination" in capsys.readouterr().err
    assert not out.exists()


def test_interrupted_run_keeps_what_it_computed(tmp_path: Path, monkeypatch):
    """Ctrl-C in the time loop: the probes up to the last finished step are written and the
    summary says where the run stopped."""
    calls = {"n": 0}
    real = track_load.external_force

    def interrupt_after_100(model, loads, t):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] > 101:
            raise KeyboardInterrupt
        return real(model, loads, t)

    monkeypatch.setattr(track_load, "external_force", interrupt_after_100)
    status = cli.main(["run", str(MOVING), "--out", str(tmp_path), "--quiet", "--no-plots"])
    assert status == cli.EXIT_INCOMPLETE
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == RunStatus.INTERRUPTED.value
    assert summary["steps_done"] == 100
    assert "step 100" in summary["message"]
    with (tmp_path / "probes.csv").open() as fh:
        assert sum(1 for _ in fh) == 1 + 101  # header, t = 0 and 100 steps


def test_cli_lets_idle_openmp_threads_sleep(monkeypatch: pytest.MonkeyPatch):
    """The CLI asks OpenMP threads to sleep when idle, and a user's own setting wins."""
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    assert cli.main(["check", "no-such-case.toml"]) == 2
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    assert cli.main(["check", "no-such-case.toml"]) == 2
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE"
