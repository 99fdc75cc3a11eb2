"""How the reference case scales with resolution: DOFs vs time per step and peak memory.

Builds ``examples/combined_transition.toml`` (seed 004) at one resolution — its ``[quick]``
variant, the full case, or the full case with ``substructure.f_max`` raised (a finer soil:
ten elements per shear wavelength at that frequency; the track is unchanged) — sets up the
dynamic system the way ``fetrack run`` does (stable step, static initial state with the
vehicle standing, implicit factorisation), then runs ``--steps`` steps of its time loop
(vehicle, track solve, explicit soil, probes; no frames, envelopes or checkpoints) and writes
one JSON record:

* DOFs (track, solid, implicit solid), Δt;
* wall and CPU time of the build, the system set-up and the steps; CPU and wall time per step,
  and the integrator's own per-step split (track solve, substructure, vehicle);
* peak resident memory after the set-up and after the steps (``ru_maxrss``);
* the load average before and after.

The track–soil system always starts from the static state (the joint factorisation of track
and soil: the memory peak), whatever the case's ``analysis.initial_state`` says.

A watchdog thread stops the process (exit status 3) when its resident memory passes
``--max-rss-gb`` or the machine's available memory falls below ``--min-free-gb``: the machine
is shared, and the finest resolution must not push it into swapping or the OOM killer.

Usage::

    MKL_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scale.py --resolution quick --steps 300
    MKL_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scale.py --resolution full --steps 300
    # f_max = 70 Hz: 1,122,805 DOFs
    MKL_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scale.py --resolution 70 --steps 200
    # smoke test (tests/test_benchmarks_quick.py)
    .venv/bin/python benchmarks/bench_scale.py --resolution quick --steps 3 --json /tmp/s.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import threading
import time
from pathlib import Path
from typing import Any

from fetrack import kernels
from fetrack.blas import single_threaded_openblas
from fetrack.case import Case
from fetrack.model.model import build_model
from fetrack.run.partition import analyses
from fetrack.study.variants import quick_case

HERE = Path(__file__).resolve().parent
CASE = HERE.parent / "examples" / "combined_transition.toml"


def _peak_rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def _current_rss_gb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return float(line.split()[1]) / 2**20
    return 0.0


def _available_gb() -> float:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemAvailable:"):
            return float(line.split()[1]) / 2**20
    return float("inf")


def _watchdog(max_rss_gb: float, min_free_gb: float, stop: threading.Event) -> None:
    """Exit the process before it endangers the shared machine's memory."""
    while not stop.wait(0.2):
        rss, free = _current_rss_gb(), _available_gb()
        if rss > max_rss_gb or free < min_free_gb:
            print(
                f"watchdog: resident {rss:.2f} GB (limit {max_rss_gb}), available {free:.2f} GB "
                f"(floor {min_free_gb}): stopping",
                file=sys.stderr,
                flush=True,
            )
            os._exit(3)


def _case(resolution: str) -> Case:
    case = Case.from_toml(CASE)
    if resolution == "quick":
        case = quick_case(case)
    elif resolution != "full":
        data = case.to_dict()
        data["substructure"]["f_max"] = float(resolution)
        data["name"] = f"{case.name}-fmax{resolution}"
        case = Case.from_dict(data)
    return case


def _clocks() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--resolution",
        default="quick",
        help="'quick', 'full', or substructure.f_max in Hz for a finer soil (full case: 40)",
    )
    parser.add_argument("--steps", type=int, default=300, help="time steps to time")
    parser.add_argument(
        "--warmup", type=int, default=5, help="steps run before the timed ones (JIT, caches)"
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="numba threads (default 1: on a loaded machine the CPU time of a second, spinning "
        "OpenMP thread is waiting, not work; set MKL_NUM_THREADS=1 as well)",
    )
    parser.add_argument("--build-only", action="store_true", help="report the DOFs and stop")
    parser.add_argument("--max-rss-gb", type=float, default=15.5)
    parser.add_argument("--min-free-gb", type=float, default=2.0)
    parser.add_argument("--json", type=Path, help="output (default benchmarks/results/)")
    args = parser.parse_args(argv)
    stop = threading.Event()
    threading.Thread(
        target=_watchdog, args=(args.max_rss_gb, args.min_free_gb, stop), daemon=True
    ).start()
    kernels.set_num_threads(min(args.threads, kernels.max_threads()))
    record: dict[str, Any] = {
        "benchmark": "bench_scale",
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "resolution": args.resolution,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numba_threads": kernels.get_num_threads(),
            "env": {k: os.environ.get(k) for k in ("MKL_NUM_THREADS", "OMP_NUM_THREADS")},
            "load_average_start": os.getloadavg(),
            "available_memory_GB_start": _available_gb(),
        },
    }
    case = _case(args.resolution)
    w0, c0 = _clocks()
    model = build_model(case)
    w1, c1 = _clocks()
    cm = model.coupled
    record["dofs"] = {
        "total": model.n_dofs,
        "track": cm.track.n_dofs,
        "solid": cm.n_soil,
        "hexahedra": cm.soil_mesh.mesh.n_cells,
    }
    print(f"built {model.n_dofs} DOFs in {w1 - w0:.1f} s", flush=True)
    if args.build_only:
        stop.set()
        print(json.dumps(record["dofs"]))
        return record
    system = analyses(model).dynamic(model)
    state = system.initial_state()
    w2, c2 = _clocks()
    record["peak_rss_GB_after_setup"] = _peak_rss_gb()
    print(f"set-up {w2 - w1:.1f} s, peak {record['peak_rss_GB_after_setup']:.2f} GB", flush=True)
    dt = system.grid.dt
    first = min(args.warmup, system.grid.n_steps - 1)
    n = min(args.steps, system.grid.n_steps - first)
    try:
        with single_threaded_openblas():
            system.observe(state, 0, 0.0)
            for i in range(1, first + 1):
                state = system.step(state, i, i * dt)
                system.observe(state, i, i * dt)
            timing0 = getattr(getattr(system, "integrator", None), "timing", None)
            if isinstance(timing0, dict):  # the per-step split of the timed steps only
                for key in timing0:
                    timing0[key] = 0
            w3, c3 = _clocks()
            for i in range(first + 1, first + n + 1):
                state = system.step(state, i, i * dt)
                system.observe(state, i, i * dt)
            w4, c4 = _clocks()
        info = system.run_info(first + n)
    finally:
        system.close()
        stop.set()
    timing = info.get("timing", {})
    record.update(
        {
            "dt_s": dt,
            "steps": n,
            "warmup_steps": first,
            "n_implicit_solid_dofs": info.get("n_implicit_solid_dofs"),
            "wall_s": {"build": w1 - w0, "setup": w2 - w1, "steps": w4 - w3},
            "cpu_s": {"build": c1 - c0, "setup": c2 - c1, "steps": c4 - c3},
            "setup_split_wall_s": {k: v for k, v in timing.items() if k.endswith("_s")},
            "per_step_ms": {
                "wall": 1e3 * (w4 - w3) / n,
                "cpu": 1e3 * (c4 - c3) / n,
                **{k: v for k, v in timing.items() if k.startswith("step_")},
            },
            "peak_rss_GB": _peak_rss_gb(),
        }
    )
    record["machine"]["load_average_end"] = os.getloadavg()
    name = f"bench_scale_{args.resolution}.json"
    path = args.json or HERE / "results" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    print(json.dumps(record, indent=1, default=str))
    return record


if __name__ == "__main__":
    main()
