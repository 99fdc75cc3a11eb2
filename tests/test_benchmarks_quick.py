"""Every benchmark script runs: each in ``--quick`` mode, its output into a temporary folder.

The scripts of ``benchmarks/`` are not part of the library, and nothing else runs them: one of
them (``bench_coupled.py``) stopped on an assertion for days before anyone noticed (issue #15).
Each smoke run here must exit 0, write what it writes into ``tmp_path`` (never into the
repository), and its own self-checks must hold where it has them (``bench_coupled.py``
compares the kernel soil against the assembled matrix to 1e-12; ``bench_substructure.py``
the kernel K·u against fetrack's CSR; ``compare_commits.py`` two runs of the same tree to
1e-9; ``bench_stable_step.py`` the element bound below the power iteration by < 2 %).
Measured 2026-12-17 on the saturated 2-core machine (load 7–15), each script run directly:
8–107 s per script, about 9 min in all; through pytest at load 7, 300 s for the 14 tests
(bench_substructure 122 s). On the idle machine not measured (estimated 1.5–3 min:
benchmarks/RESULTS.md, issue #15).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"

# script -> extra arguments (``{tmp}`` is the test's temporary folder)
SCRIPTS: dict[str, list[str]] = {
    "bench_coupled.py": ["--quick", "--out", "{tmp}/coupled.json"],
    "bench_mohr_coulomb.py": ["--quick", "--json", "{tmp}/mohr_coulomb.json"],
    "bench_moving_load.py": ["--quick", "--json", "{tmp}/moving_load.json"],
    "bench_reference.py": [
        "--quick",
        "--t-end",
        "0.003",
        "--baseline-steps",
        "3",
        "--out",
        "{tmp}/run",
        "--json",
        "{tmp}/reference.json",
    ],
    "bench_scale.py": [
        "--resolution",
        "quick",
        "--steps",
        "3",
        "--warmup",
        "1",
        "--json",
        "{tmp}/scale.json",
    ],
    "bench_soil_mesh.py": ["--quick", "--out", "{tmp}/soil_mesh.json"],
    "bench_substructure.py": [
        "--quick",
        "--rounds",
        "1",
        "--no-skfem",
        "--no-subprocess",
        "--output",
        "{tmp}/sub.json",
    ],
    "bench_stable_step.py": ["--quick", "--json", "{tmp}/stable_step.json"],
    "bench_track.py": ["--quick", "--out", "{tmp}/track.json"],
    "bench_track_solve.py": ["--quick", "--repeat", "2", "--json", "{tmp}/track_solve.json"],
    "bench_track_iterative.py": [
        "--quick",
        "--overlap-loop",
        "5",
        "--json",
        "{tmp}/track_iterative.json",
    ],
    "compare_commits.py": ["{root}", "{root}", "--quick", "--json", "{tmp}/compare.json"],
    "linsolve_solve_phase.py": ["--quick", "--json", "{tmp}/linsolve.json"],
    "plot_reference_studies.py": ["--quick", "{tmp}/figures"],
    "seed000_member.py": ["--quick", "--json", "{tmp}/member.json"],
    "bench_seed001.py": [
        "--quick",
        "--steps",
        "3",
        "--variants",
        "linear",
        "--json",
        "{tmp}/s1.json",
    ],
    "seed002_member.py": ["--quick", "--json", "{tmp}/seed002_member.json"],
    "seed003_member.py": ["--quick", "--no-baseline", "--json", "{tmp}/seed003_member.json"],
    "seed004_gap.py": ["table", "--quick", "{tmp}/figures"],
    "subcycle_bound.py": ["--quick", "--json", "{tmp}/subcycle.json"],
}
# modules the scripts import, not scripts themselves
NOT_SCRIPTS = {"seed004_soil.py"}


def test_every_benchmark_script_has_a_quick_run():
    """A new script in benchmarks/ must be added to :data:`SCRIPTS`."""
    found = {p.name for p in BENCH.glob("*.py")} - NOT_SCRIPTS
    assert found == set(SCRIPTS)
    assert {p.name for p in BENCH.glob("*.sh")} == {"seed000_study.sh"}


def _run(cmd: list[str], tmp_path: Path, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {**os.environ, "MPLBACKEND": "Agg", **env}
    done = subprocess.run(
        cmd, cwd=ROOT, env=environ, capture_output=True, text=True, timeout=900, check=False
    )
    assert done.returncode == 0, f"{cmd} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_benchmark_script_runs_quick(script: str, tmp_path: Path):
    args = [a.format(tmp=tmp_path, root=ROOT) for a in SCRIPTS[script]]
    before = {p: p.stat().st_mtime for p in (BENCH / "results").rglob("*") if p.is_file()}
    _run([sys.executable, str(BENCH / script), *args], tmp_path)
    after = {p: p.stat().st_mtime for p in (BENCH / "results").rglob("*") if p.is_file()}
    assert after == before, "a quick run wrote into benchmarks/results/"
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written, f"{script} --quick wrote nothing into {tmp_path}"
    if script == "bench_coupled.py":
        record = json.loads((tmp_path / "coupled.json").read_text())
        assert record["self_check"]["ok"]
        assert {r["run_operator"] for r in record["runs"]} == {"HexStiffnessOperator"}
    if script == "compare_commits.py":
        assert json.loads((tmp_path / "compare.json").read_text())["differences"] == []
    if script == "bench_stable_step.py":  # the bound is below the power iteration, by < 2 %
        row = json.loads((tmp_path / "stable_step.json").read_text())["rows"][0]
        assert 0.0 <= row["element_below_power_pct"] < 2.0
    if script == "bench_track_solve.py":  # every double-precision back-end solves the system
        rows = json.loads((tmp_path / "track_solve.json").read_text())["rows"]
        double = [r for r in rows if "single" not in r["solver"]]
        assert len(double) >= 3  # SuperLU's three orderings at least
        assert all(r["rel_residual"] < 1e-10 for r in double)
        assert all(r["rel_diff_vs_first"] < 1e-10 for r in double)
    if script == "bench_scale.py":  # the quick reference model of benchmarks/RESULTS.md
        rec = json.loads((tmp_path / "scale.json").read_text())
        assert rec["dofs"] == {"total": 66136, "track": 8842, "solid": 57294, "hexahedra": 15626}
        assert rec["steps"] == 3 and 0.0 < rec["peak_rss_GB"] < 4.0
    if script == "bench_substructure.py":  # the floor counts 52 B per cell + 15 vectors a step
        rec = json.loads((tmp_path / "sub.json").read_text())
        m, n = rec["model"]["cells"], rec["model"]["dofs"]
        floor = rec["memory_floor"]
        assert floor["zhai_step"]["bytes"] == 52 * m + 15 * 8 * n
        assert floor["Ku"]["bytes"] == 44 * m + 4 * 8 * n
        assert all(r > 0.0 for r in floor["zhai_step"]["kernel_over_floor"].values())
    if script == "bench_track_iterative.py":  # the overlapped step is the sequential one
        diff = json.loads((tmp_path / "track_iterative.json").read_text())["overlap_loop"]
        assert diff["rel_diff"]["track_u"] < 1e-10 and diff["rel_diff"]["soil_u"] < 1e-10
    if script == "subcycle_bound.py":  # the run's scheme (m = 1) is stable, m = 2 is not
        radius = json.loads((tmp_path / "subcycle.json").read_text())["two_node_macro_radius"]
        assert all(r < 1.0 + 1e-9 for r in radius["m=1"].values())
        assert all(r > 1.0 for r in radius["m=2"].values())
    if script == "bench_moving_load.py":
        run = json.loads((tmp_path / "moving_load.json").read_text())["runs"][0]
        assert run["timing"]["stable_step_s"] > 0 and run["soil_stable_dt_s"] > run["dt_s"]


@pytest.mark.slow
def test_seed000_study_script_runs_quick(tmp_path: Path):
    fetrack = Path(sys.executable).with_name("fetrack")
    _run(
        ["bash", str(BENCH / "seed000_study.sh"), "--quick"],
        tmp_path,
        OUT=str(tmp_path / "study"),
        FETRACK=str(fetrack),
    )
    table = tmp_path / "study" / "initial_deformation" / "results.csv"
    assert table.is_file() and len(table.read_text().splitlines()) == 7  # header + 6 members
