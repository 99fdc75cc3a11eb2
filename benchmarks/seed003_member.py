"""Seed 003, one study member: an 8-car CRH3 train over eight 32 m girders (nine supports, the
middle one settled by 10 mm) plus approaches at 350 km/h (examples/seed003/train_32m.toml);
wall and CPU time, steps, time per step, peak memory of the ``fetrack run`` process and the
member's result peaks. The baseline, run in the same session, is the example as it was
before the member was made faster (benchmarks/seed003_member_baseline.toml: Δt = 0.2 ms by the
automatic rule, PARDISO, 215 m approaches) with the fetrack sources of ``--baseline-tree`` (a
worktree of commit 15ef0f1 for the code as it was); it is too slow to run whole on the shared
machine, so two truncated runs are timed and the full member extrapolated in its steps.

Usage::

    git worktree add --detach /tmp/fetrack-15ef0f1 15ef0f1
    .venv/bin/python benchmarks/seed003_member.py --baseline-tree /tmp/fetrack-15ef0f1
    .venv/bin/python benchmarks/seed003_member.py --quick    # 0.3 s: a smoke test
    # the numpy step and the compiled one (analysis.mixed_step) one after the other:
    .venv/bin/python benchmarks/seed003_member.py --no-baseline --mixed-step numpy \
        --mixed-step compiled
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CURRENT = ROOT / "examples" / "seed003" / "train_32m.toml"
BASELINE = ROOT / "benchmarks" / "seed003_member_baseline.toml"
RESULTS = ROOT / "benchmarks" / "results"


def _case_file(
    source: Path, folder: Path, t_end: float | None, tag: str = "", mixed_step: str | None = None
) -> Path:
    text = source.read_text(encoding="utf-8")
    if mixed_step is not None:
        text, n = re.subn(r"(?m)^\[analysis\]$", f'[analysis]\nmixed_step = "{mixed_step}"', text)
        assert n == 1, source
    if t_end is not None:
        text, n = re.subn(r"(?m)^t_end = [^\n#]*", f"t_end = {t_end:g} ", text)
        assert n == 1, source
    path = folder / f"{tag}{source.name}"
    path.write_text(text, encoding="utf-8")
    return path


def _peak(summary: dict[str, Any], name: str, key: str) -> float | None:
    value = summary.get("peaks", {}).get(name, {}).get(key)
    return None if value is None else float(value)


def run_member(case: Path, out: Path, tree: Path = ROOT) -> dict[str, Any]:
    """One ``fetrack run`` of ``case`` with the sources of ``tree``: wall, CPU (s), the child's
    peak RSS (MB) and the numbers of its ``summary.json``."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()
    start = time.perf_counter()
    cmd = [sys.executable, "-m", "fetrack.cli", "run", str(case), "--quiet", "--no-plots"]
    done = subprocess.run([*cmd, "--out", str(out)], env=env, check=False, cwd=tree)
    if done.returncode not in (0, 6):  # 6: "suspect", the run is complete all the same
        raise RuntimeError(f"fetrack run failed with exit status {done.returncode}")
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    steps = int(summary.get("steps_done", 0))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    amplification = summary.get("deck_amplification", {}).get("deck_mid_span_4", {})
    return {
        "tree": str(tree),
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        # ru_maxrss of the children: the largest of any child so far (KB on Linux)
        "peak_rss_mb": round(after.ru_maxrss / 1024.0, 1),
        "load_average_at_start": [round(x, 2) for x in load],
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "status": summary.get("status"),
        "steps": steps,
        "dt_s": summary.get("dt_s"),
        "n_dofs": summary.get("n_dofs"),
        "cpu_ms_per_step": round(1e3 * cpu / max(steps, 1), 3),
        "wheel_force_max_kN": _kn(_peak(summary, "wheel_1", "max")),
        "wheel_force_min_kN": _kn(_peak(summary, "wheel_1", "min")),
        "unloading_max": _peak(summary, "unloading_1", "max"),
        "carbody_1_az_max_abs": _peak(summary, "carbody_1", "max_abs"),
        "carbody_8_az_max_abs": _peak(summary, "carbody_8", "max_abs"),
        "deck_az_max_abs": _peak(summary, "deck_acc_mid_span_4", "max_abs"),
        "deck_amplification": amplification.get("amplification"),
    }


def _kn(value: float | None) -> float | None:
    return None if value is None else round(1e-3 * value, 3)


def _baseline(tree: Path, folder: Path, t_ends: tuple[float, float]) -> dict[str, Any]:
    """The baseline member, too slow to run whole on the shared machine: two truncated runs
    (``t_ends``, s) and the CPU and wall time of the full member extrapolated linearly in the
    number of steps (set-up = the intercept); its step count is the full case's."""
    runs = []
    for k, t_end in enumerate(t_ends):
        case = _case_file(BASELINE, folder, t_end, tag=f"b{k}-")
        runs.append(
            {"role": f"baseline, t_end = {t_end:g} s", **run_member(case, folder / f"b{k}", tree)}
        )
        print(json.dumps(runs[-1]), flush=True)
    full = _case_file(BASELINE, folder, None, tag="full-")
    from fetrack.case import Case
    from fetrack.model import build_model
    from fetrack.run.time_grid import time_grid

    n_full = time_grid(build_model(Case.from_toml(full))).n_steps
    (s0, s1) = (runs[0]["steps"], runs[1]["steps"])
    out: dict[str, Any] = {"role": "baseline, full member extrapolated", "steps": n_full}
    for key in ("cpu_s", "wall_s"):
        per_step = (runs[1][key] - runs[0][key]) / (s1 - s0)
        out[key] = round(runs[0][key] + per_step * (n_full - s0), 1)
        out[key.replace("_s", "_ms_per_step")] = round(1e3 * per_step, 3)
        out[key.replace("_s", "_setup_s")] = round(runs[0][key] - per_step * s0, 1)
    out["peak_rss_mb"] = max(r["peak_rss_mb"] for r in runs)
    return {"measured": runs, "extrapolated": out}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="0.3 s of the current member")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--baseline-tree", type=Path, help="fetrack sources of the baseline")
    parser.add_argument(
        "--baseline-t-end",
        type=float,
        nargs=2,
        default=(0.2, 1.0),
        metavar=("T1", "T2"),
        help="the baseline's two truncated runs, s",
    )
    parser.add_argument("--no-baseline", action="store_true", help="the current member only")
    parser.add_argument(
        "--mixed-step",
        choices=("auto", "compiled", "numpy"),
        action="append",
        help="run the current member with this analysis.mixed_step (repeatable: one run each; "
        "default: the example's own, 'auto')",
    )
    parser.add_argument("--json", type=Path, help="default: results/seed003_member[_quick].json")
    args = parser.parse_args()
    runs: list[dict[str, Any]] = []
    baseline: dict[str, Any] | None = None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for kind in args.mixed_step or [None]:
            case = _case_file(
                CURRENT, folder, 0.3 if args.quick else None, f"{kind or 'default'}-", kind
            )
            for k in range(args.repeats):
                out = folder / f"run-{kind or 'default'}-{k}"
                result = {"role": "current", "mixed_step": kind or "auto", **run_member(case, out)}
                print(json.dumps(result), flush=True)
                runs.append(result)
        if not args.no_baseline:
            tree = args.baseline_tree or ROOT
            t_ends = (0.05, 0.3) if args.quick else tuple(args.baseline_t_end)
            baseline = _baseline(tree, folder, t_ends)  # type: ignore[arg-type]
    report = {
        "benchmark": "seed003_member",
        "case": str(CURRENT.relative_to(ROOT)),
        "baseline": str(BASELINE.relative_to(ROOT)),
        "quick": args.quick,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cores",
        "python": platform.python_version(),
        "runs": runs,
        "baseline_runs": baseline,
    }
    name = "seed003_member_quick.json" if args.quick else "seed003_member.json"
    path = args.json or RESULTS / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
