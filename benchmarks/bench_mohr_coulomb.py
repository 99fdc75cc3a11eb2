"""Mohr–Coulomb explicit soil step vs the linear one, under a track, on the same mesh.

A ballasted track on a two-layer substructure (a Mohr–Coulomb trackbed, 0.6 m, on an elastic
subsoil, 1.8 m; 4.0 m wide, 0.3 m cells near the track), a 150 kN moving load. Three runs of
the same track–soil system (:func:`fetrack.run.track_soil.build_track_soil_system`): the
linear soil, the Mohr–Coulomb trackbed with ``c = 1e30`` Pa (never yields: the cost of the
stress update's elastic screen) and with ``c = 3`` kPa (yields under the load and at the
static start: the cost of the returns). Each run takes ``--steps`` steps after a warm-up (numba
compiled), and reports the CPU time per step of the substructure (the soil's predictor and
correction, :attr:`TrackSoilIntegrator.timing`) and of the whole step, with their ratio to the
linear run's. CPU time (``time.process_time``) because the machine is shared.

Usage: ``python benchmarks/bench_mohr_coulomb.py [--quick] [--length 24] [--steps 200]
[--threads N] [--json benchmarks/results/bench_mohr_coulomb.json]`` (``--threads``: numba's
thread count; one thread compares CPU times best on a loaded machine, where the threads of a
parallel region wait for each other).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from fetrack.case import Case
from fetrack.model.model import build_model
from fetrack.run.track_soil import build_track_soil_system

CASE = """
name = "bench-mc"
[analysis]
type = "dynamic"
t_end = 1.0
gravity = true
[rail]
element_length = 0.3
[railpads]
k = 110e6
[[materials]]
name = "trackbed"
E = 80e6
nu = 0.2
rho = 1800
{model}
cohesion = {cohesion}
friction_angle = 32.0
[[segments]]
name = "ballasted"
x0 = 0.0
x1 = {length}
type = "ballasted"
sleeper = {{ length = 2.6 }}
layers = [{{ material = "trackbed", thickness = 0.6 }}, {{ material = "subsoil", thickness = 1.8 }}]
[substructure]
width = 4.0
element_size = {{ near = 0.3, far = 0.6, grading = 1.3 }}
[[loads]]
type = "moving"
x0 = {x0}
speed = 40.0
force = -150e3
"""

VARIANTS = (
    ("linear", "", 1e30),
    ("mohr_coulomb_elastic", 'model = "mohr_coulomb"', 1e30),
    ("mohr_coulomb_yielding", 'model = "mohr_coulomb"', 3e3),
)


def measure(length: float, steps: int, warmup: int) -> dict[str, dict[str, float]]:
    """CPU time per step (ms) of each variant's substructure part and whole step."""
    out: dict[str, dict[str, float]] = {}
    for name, model, cohesion in VARIANTS:
        text = CASE.format(model=model, cohesion=cohesion, length=length, x0=length / 3)
        system = build_track_soil_system(build_model(Case.from_toml_string(text)))
        integ = system.integrator
        state = system.initial_state()
        for _ in range(warmup):
            state = integ.step(state)
        sub0 = integ.timing["substructure"]
        clock = time.process_time()
        wall = time.perf_counter()
        forces = None if system.plastic is None else system.plastic.plastic.operator.plastic
        updated = 0
        for _ in range(steps):
            state = integ.step(state)
            updated += getattr(forces, "last_updated_cells", 0)
        cpu = time.process_time() - clock
        row = {
            "step_cpu_ms": 1e3 * cpu / steps,
            "step_wall_ms": 1e3 * (time.perf_counter() - wall) / steps,
            "substructure_wall_ms": 1e3 * (integ.timing["substructure"] - sub0) / steps,
            "n_solid_dofs": float(integ.n_soil),
            "rail_uz_min_mm": 1e3 * float(np.min(state.track.displacement)),
        }
        if forces is not None:
            row.update({k: float(v) for k, v in system.plastic.info().items()})
            row["updated_cells_per_step"] = updated / steps
            row["plastic_cells"] = float(forces.n_cells)
        system.close()
        out[name] = row
    base = out["linear"]
    for row in out.values():
        row["step_ratio"] = row["step_cpu_ms"] / base["step_cpu_ms"]
        row["substructure_ratio"] = row["substructure_wall_ms"] / base["substructure_wall_ms"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 6 m model, 20 steps (smoke test)")
    ap.add_argument("--length", type=float, default=24.0, help="track length, m")
    ap.add_argument("--steps", type=int, default=200, help="timed steps per variant")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args()
    if args.threads is not None:
        import numba

        numba.set_num_threads(args.threads)
    length, steps, warmup = (6.0, 20, 5) if args.quick else (args.length, args.steps, 20)
    results = measure(length, steps, warmup)
    for name, row in results.items():
        print(
            f"{name:24s} step {row['step_cpu_ms']:8.2f} ms CPU (x{row['step_ratio']:.2f}), "
            f"substructure {row['substructure_wall_ms']:8.2f} ms wall "
            f"(x{row['substructure_ratio']:.2f}), rail uz min {row['rail_uz_min_mm']:.3f} mm"
        )
    el, yi = results["mohr_coulomb_elastic"], results["mohr_coulomb_yielding"]
    assert el.get("plastic_work_J", 0.0) == 0.0, "c = 1e30 must not yield"
    assert yi["plastic_work_J"] > 0.0, "c = 3 kPa must yield"
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "host": platform.node(),
            "cpus": os.cpu_count(),
            "load": os.getloadavg()[0],
            "numba_threads": args.threads,
            "length_m": length,
            "steps": steps,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "results": results,
        }
        args.json.write_text(json.dumps(payload, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
