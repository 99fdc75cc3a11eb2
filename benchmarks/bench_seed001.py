"""Seed 001's 120 m case at 300 km/h (issue 17 performance): linear and Mohr–Coulomb trackbed.

The case is ``examples/seed001/ktx_transition.toml`` (two KTX cars, the seed-001 mesh, 168k
DOFs; ``--quick``: its ``[quick]`` variant, 66k DOFs) at 300 km/h, with the linear trackbed and
with the upper and lower trackbed Mohr–Coulomb. A whole run (≈ 38k steps at the full case) does
not fit the shared machine's time, so each variant is run twice as a ``fetrack run`` child
process, to ``--steps`` and to ``3 × --steps`` steps, and measured with ``os.wait4`` (CPU time
of the child, its peak resident memory, wall time; the load average before and after). The CPU
time per step is the difference of the two runs over the difference of their steps; the fixed
part (build, stable step, static state, outputs) is the short run's CPU minus its steps' share;
the whole run's CPU time is extrapolated as ``fixed + steps × per step``. CPU time rather than
wall time because the machine is shared (8 engineers on 2 cores): the wall time of a run is
its CPU time times the machine's contention, reported as measured.

Usage: ``python benchmarks/bench_seed001.py [--quick] [--steps 150]
[--variants linear,mohr_coulomb] [--json benchmarks/results/bench_seed001.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from fetrack.case import Case
from fetrack.case.placement import end_time
from fetrack.model.model import build_model
from fetrack.run.estimate import plan_steps
from fetrack.study.variants import quick_case

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "seed001" / "ktx_transition.toml"
SPEED_KMH = 300.0
MOHR_COULOMB = {
    "materials[upper_trackbed].model": "mohr_coulomb",
    "materials[lower_trackbed].model": "mohr_coulomb",
}
VARIANTS: dict[str, dict[str, Any]] = {"linear": {}, "mohr_coulomb": MOHR_COULOMB}
#: The issue's targets: the full case ≤ 20 min and ≤ 12 GB, a quick variant ≤ 3 min.
TARGET_FULL_S, TARGET_FULL_GB, TARGET_QUICK_S = 1200.0, 12.0, 180.0


def _child(case: Case, out: Path) -> dict[str, float]:
    """Run ``case`` in a ``fetrack run`` child; its CPU (s), peak RSS (GB), wall (s), load."""
    path = out.with_suffix(".toml")
    case.to_toml(path)
    load0 = os.getloadavg()[0]
    wall = time.perf_counter()
    exe = str(Path(sys.executable).with_name("fetrack"))
    cmd = [exe, "run", str(path), "--out", str(out), "--no-plots"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - wall
    err = proc.stderr.read().decode() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"fetrack run {path} failed: {err}")
    summary = json.loads((out / "summary.json").read_text())
    row = {
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "peak_rss_gb": usage.ru_maxrss / 1024**2,  # ru_maxrss is in KiB on Linux
        "wall_s": wall,
        "load_before": load0,
        "load_after": os.getloadavg()[0],
        "n_steps": float(summary["n_steps"]),
        "dt_s": float(summary["dt_s"]),
        "n_dofs": float(summary["n_dofs"]),
        "n_solid_dofs": float(summary["n_solid_dofs"]),
    }
    for key, value in summary.get("timing", {}).items():
        row[f"timing_{key}"] = float(value)
    if "mohr_coulomb" in summary:
        row["yielded_cells"] = float(summary["mohr_coulomb"].get("yielded_cells", 0))
    return row


def measure(
    quick: bool, steps: int, work: Path, variants: tuple[str, ...] = tuple(VARIANTS)
) -> dict[str, dict[str, Any]]:
    """Per variant: the two short runs (at the whole run's step) and the extrapolated whole run."""
    base = Case.from_toml(CASE)
    if quick:
        base = quick_case(base)
    base = base.with_values({"vehicle.speed_kmh": SPEED_KMH, "output.plots": False})
    results: dict[str, dict[str, Any]] = {}
    # the run's own step (auto: dt_safety x the soil's stability bound); the stable step is the
    # elastic mesh's also with Mohr-Coulomb (a perfectly plastic tangent is never stiffer)
    plan = plan_steps(build_model(base))
    assert plan is not None
    short = plan.dt
    for name in variants:
        values = VARIANTS[name]
        case = base.with_values(values) if values else base
        t_full = end_time(case)
        assert t_full is not None
        runs = []
        for n in (steps, 3 * steps):
            timed = case.with_values({"analysis.t_end": n * short, "analysis.dt": short})
            runs.append(_child(timed, work / f"{name}_{n}"))
        per_step = (runs[1]["cpu_s"] - runs[0]["cpu_s"]) / (runs[1]["n_steps"] - runs[0]["n_steps"])
        fixed = runs[0]["cpu_s"] - runs[0]["n_steps"] * per_step
        n_full = round(t_full / short)
        cpu_full = fixed + n_full * per_step
        results[name] = {
            "runs": runs,
            "step_cpu_ms": 1e3 * per_step,
            "fixed_cpu_s": fixed,
            "full_steps": n_full,
            "full_t_end_s": t_full,
            "full_cpu_s_extrapolated": cpu_full,
            "peak_rss_gb": max(r["peak_rss_gb"] for r in runs),
            "n_dofs": runs[0]["n_dofs"],
        }
    if {"linear", "mohr_coulomb"} <= set(results):
        results["mohr_coulomb"]["step_ratio"] = (
            results["mohr_coulomb"]["step_cpu_ms"] / results["linear"]["step_cpu_ms"]
        )
    return results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the case's [quick] variant")
    ap.add_argument("--steps", type=int, default=150, help="steps of the shorter timed run")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    ap.add_argument(
        "--variants", default="linear,mohr_coulomb", help="comma-separated: linear,mohr_coulomb"
    )
    args = ap.parse_args()
    variants = tuple(v for v in args.variants.split(",") if v)
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        ap.error(f"--variants: unknown {sorted(unknown)}; choose from {sorted(VARIANTS)}")
    with tempfile.TemporaryDirectory(prefix="bench_seed001_") as tmp:
        results = measure(args.quick, args.steps, Path(tmp), variants)
    target = TARGET_QUICK_S if args.quick else TARGET_FULL_S
    for name, row in results.items():
        print(
            f"{name:13s} {row['n_dofs']:9.0f} DOFs  step {row['step_cpu_ms']:7.2f} ms CPU  "
            f"fixed {row['fixed_cpu_s']:6.1f} s  {row['full_steps']:6d} steps -> "
            f"{row['full_cpu_s_extrapolated'] / 60:6.1f} min CPU (target {target / 60:.0f} min)"
            f"  peak {row['peak_rss_gb']:.2f} GB"
        )
    if "step_ratio" in results.get("mohr_coulomb", {}):
        print(f"Mohr-Coulomb step / linear step: {results['mohr_coulomb']['step_ratio']:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "machine": platform.platform(),
            "cpu_count": os.cpu_count(),
            "quick": args.quick,
            "speed_kmh": SPEED_KMH,
            "targets": {
                "full_s": TARGET_FULL_S,
                "full_gb": TARGET_FULL_GB,
                "quick_s": TARGET_QUICK_S,
            },
        }
        args.json.write_text(json.dumps({"meta": meta, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
