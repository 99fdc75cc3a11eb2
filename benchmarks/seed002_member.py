"""Seed 002, one member: eight lateral cars at 350 km/h over 520 m of seed 002's curve
(examples/seed002_train.toml), through ``fetrack run``: CPU and wall time, steps, CPU per
step, peak RSS of the run's process and the load average. ``--per-step`` also measures, in
this process, the CPU per step of one car on the example's 60 m track with the one-car numpy
coupling (:class:`fetrack.run.lateral_track.LateralCarTrack`, the code before) and with
:class:`fetrack.run.lateral_consist_track.LateralConsistTrack` (compiled, and its numpy
reference), in the same session.

Usage::

    .venv/bin/python benchmarks/seed002_member.py --per-step \
        --json benchmarks/results/seed002_member.json
    .venv/bin/python benchmarks/seed002_member.py --step-check --json /tmp/step.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "seed002_train.toml"
ONE_CAR = ROOT / "examples" / "seed002_lateral_car.toml"


def run_member(case: Path, out: Path) -> dict[str, Any]:
    """One ``fetrack run`` of ``case``: wall, CPU (s), the child's peak RSS (MB), load."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()
    start = time.perf_counter()
    cmd = [sys.executable, "-m", "fetrack.cli", "run", str(case), "--quiet", "--no-plots"]
    done = subprocess.run([*cmd, "--out", str(out)], check=False, cwd=ROOT)
    if done.returncode not in (0, 6):
        raise RuntimeError(f"fetrack run failed with exit status {done.returncode}")
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    steps = int(summary.get("steps_done", 0))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    info = summary.get("info", {}).get("lateral_car", summary.get("lateral_car", {}))
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "peak_rss_mb": round(after.ru_maxrss / 1024.0, 1),
        "steps": steps,
        "cpu_ms_per_step_incl_build": round(1e3 * cpu / max(steps, 1), 3),
        "n_dofs": summary.get("n_dofs"),
        "load_average_at_start": [round(v, 2) for v in load],
        "load_average_at_end": [round(v, 2) for v in os.getloadavg()],
        "status": summary.get("status"),
        "criteria": {
            k: v.get("max") for k, v in info.items() if isinstance(v, dict) and "max" in v
        },
    }


def per_step(n_steps: int = 40) -> dict[str, Any]:
    """CPU per step of one car on the 60 m example track, the three couplings."""
    from fetrack.case import Case
    from fetrack.model import build_model
    from fetrack.run.lateral_consist_track import LateralConsistTrack
    from fetrack.run.lateral_system import build_lateral_track_system
    from fetrack.run.lateral_track import LateralCarTrack
    from fetrack.run.static import solve_track_static

    with open(ONE_CAR, "rb") as fh:
        data = tomllib.load(fh)
    model = build_model(Case.from_dict(data))
    system = build_lateral_track_system(model)
    itg = system.integrator
    run = itg.runs[0]
    old = LateralCarTrack(model, run, itg.track, itg.track_force, itg.x0)
    ref = LateralConsistTrack(
        model, itg.consist, [run], itg.track, itg.track_force, itg.x0, compiled=False,
        window_tol=None,
    )  # fmt: skip
    out: dict[str, Any] = {"load_average": [round(v, 2) for v in os.getloadavg()]}
    for name, coupling in (("one-car numpy (before)", old), ("consist numpy", ref),
                           ("consist compiled (after)", itg)):  # fmt: skip
        state: Any = coupling.static_start(lambda rhs: solve_track_static(model, rhs))
        for _ in range(3):
            state = coupling.step(state)
        t = time.process_time()
        for _ in range(n_steps):
            state = coupling.step(state)
        out[name] = round(1e3 * (time.process_time() - t) / n_steps, 3)
    return out


def step_check(steps: tuple[float, ...] = (1e-4, 2.5e-4, 5e-4, 1e-3)) -> dict[str, Any]:
    """The criteria of three cars passing the five failed fasteners (0.1 s, the leading
    bogie over them) at each step size: the step is converged where they stop changing."""
    from fetrack.case import Case
    from fetrack.model import build_model
    from fetrack.run.analysis import simulate

    with open(ONE_CAR, "rb") as fh:
        data = tomllib.load(fh)
    data["segments"][0]["x1"] = 160.0
    data["segments"][0]["failed_fasteners"][0]["first_x"] = 120.3
    data["vehicle"] = dict(data["vehicle"], x0=118.0, lateral_cars=3)
    data["probes"] = []
    data["analysis"]["t_end"] = 0.1
    out: dict[str, Any] = {}
    for dt in steps:
        data["analysis"]["dt"] = dt
        t = time.process_time()
        info = simulate(build_model(Case.from_dict(data))).info["lateral_car"]
        row = {k: v["max"] for k, v in info.items() if isinstance(v, dict) and "max" in v}
        row["rail_lateral_displacement_max"] = info["rail_lateral_displacement_max"]
        row["rail_twist_max"] = info["rail_twist_max"]
        row["cpu_s"] = round(time.process_time() - t, 2)
        out[f"{dt:g}"] = row
        print(json.dumps({f"{dt:g}": row}))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--per-step", action="store_true", help="also the one-car step costs")
    parser.add_argument("--t-end", type=float, help="shorter run (s)")
    parser.add_argument("--step-check", action="store_true", help="the step-size check only")
    parser.add_argument("--quick", action="store_true", help="smoke test: the first 0.02 s")
    args = parser.parse_args()
    if args.quick:
        args.t_end, args.per_step = 0.02, False
    report: dict[str, Any] = {
        "benchmark": "seed002_member",
        "case": str(CASE.relative_to(ROOT)),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cores",
        "python": platform.python_version(),
    }
    if args.step_check:
        report["step_check"] = step_check()
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        return 0
    if args.per_step:
        report["one_car_cpu_ms_per_step"] = per_step()
        print(json.dumps(report["one_car_cpu_ms_per_step"]))
    with tempfile.TemporaryDirectory() as tmp:
        case = CASE
        if args.t_end is not None:
            case = Path(tmp) / "member.toml"
            text = CASE.read_text(encoding="utf-8")
            text = text.replace('t_end = "auto"', f"t_end = {args.t_end}")
            case.write_text(text, encoding="utf-8")
        report["member"] = run_member(case, Path(tmp) / "out")
    print(json.dumps(report["member"]))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
