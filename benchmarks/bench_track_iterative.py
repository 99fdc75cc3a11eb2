"""The reference case's track solve by iteration: options (a)-(c) of issue #15 item 1, measured.

``bench_track_solve.py`` times the direct back-ends on one random right-hand side. This script
takes the right-hand sides the real time loop solves: it builds the reference case as
``fetrack run`` does (static start, vehicle standing), runs ``--steps`` steps of the
:class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator` and records every right-hand side
handed to the factorised effective matrix ``A = K + K_x + γ/(βΔt) C + M/(βΔt²)`` (track + lean
concrete) and its direct solution. On that sequence it measures:

* the spectrum of ``A`` scaled by its diagonal (Jacobi): the largest and smallest eigenvalues
  (Lanczos; the smallest through the direct factor), hence the condition number CG sees;
* preconditioned CG to a solution within ``--target`` (relative, 2-norm) of the direct one,
  with three preconditioners — Jacobi; block Jacobi with the two diagonal blocks' own factors
  (track with its interface springs, lean concrete); and the full factor in single precision
  is not re-measured here (``bench_track_solve.py``: 28.8 ms, residual 3.3e-4) — and three
  starts: zero, the previous step's solution, and the quadratic extrapolation of the last
  three: iterations and CPU time per solve;
* how far those starts are from the solution (what an iteration has to remove);
* the direct back-substitution's CPU time on the same right-hand sides.

Usage::

    .venv/bin/python benchmarks/bench_track_iterative.py [--quick] [--steps 40]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fetrack import kernels
from fetrack.case import Case
from fetrack.linsolve import factorize
from fetrack.model.model import build_model
from fetrack.run.track_soil import build_track_soil_system
from fetrack.study.variants import quick_case

HERE = Path(__file__).resolve().parent
CASE = HERE.parent / "examples" / "combined_transition.toml"
FloatArray = np.ndarray


def overlap_rows(integ: Any, state: Any, rhs: FloatArray, repeat: int = 15) -> dict[str, Any]:
    """Option (d): the back-substitution and the soil's restoring force ``K u + C v`` (the bulk
    of the explicit step, independent of the track solve but for the few implicit columns)
    one after the other and at the same time on two threads: median wall and CPU, ms."""
    soil = integ.soil
    u, v = np.array(state.soil.u), np.array(state.soil.v)

    def restoring() -> None:
        r, _ = soil._restoring(u, v)
        soil._release(r)

    def solve() -> None:
        integ._rows.solve(rhs)

    def both_serial() -> None:
        solve()
        restoring()

    pool = ThreadPoolExecutor(max_workers=1)

    def both_parallel() -> None:
        job = pool.submit(restoring)
        solve()
        job.result()

    out: dict[str, Any] = {}
    for name, fn in (
        ("solve", solve),
        ("soil_restoring", restoring),
        ("serial", both_serial),
        ("overlapped", both_parallel),
    ):
        fn()
        wall, cpu = [], []
        for _ in range(repeat):
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
        out[name] = {
            "wall_ms": 1e3 * statistics.median(wall),
            "wall_min_ms": 1e3 * min(wall),
            "cpu_ms": 1e3 * statistics.median(cpu),
        }
    pool.shutdown()
    out["load_average"] = os.getloadavg()
    return out


def overlap_loop(quick: bool, steps: int) -> dict[str, Any]:
    """Option (d) in the loop: ``steps`` steps from the static start without and then with
    ``overlap`` on the same integrator; per-step wall and CPU time, and the difference of the
    final states (relative to their largest entry)."""
    case = Case.from_toml(CASE)
    if quick:
        case = quick_case(case)
    model = build_model(case)
    system = build_track_soil_system(model)
    integ = system.integrator
    s0 = system.initial_state()
    out: dict[str, Any] = {}
    finals = []
    for mode in ("sequential", "overlap"):
        if mode == "overlap":
            integ._start_overlap()
        before = dict(integ.timing)
        c0, w0 = time.process_time(), time.perf_counter()
        state = s0
        for _ in range(steps):
            state = integ.step(state)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        split = {k: 1e3 * (integ.timing[k] - before[k]) / steps for k in before if k != "steps"}
        out[mode] = {
            "cpu_ms_per_step": 1e3 * cpu / steps,
            "wall_ms_per_step": 1e3 * wall / steps,
            "split_wall_ms": split,
            "load_average": os.getloadavg(),
        }
        print(json.dumps({mode: out[mode]}), flush=True)
        finals.append(state)
    a, b = finals
    out["rel_diff"] = {
        "track_u": float(
            np.max(np.abs(a.track.displacement - b.track.displacement))
            / np.max(np.abs(a.track.displacement))
        ),
        "soil_u": float(np.max(np.abs(a.soil.u - b.soil.u)) / np.max(np.abs(a.soil.u))),
        "soil_a": float(np.max(np.abs(a.soil.a - b.soil.a)) / np.max(np.abs(a.soil.a))),
    }
    out["fused_soil"] = bool(integ.soil.fused)
    integ.close()
    return out


def record_sequence(quick: bool, steps: int, overlap_too: bool = False) -> dict[str, Any]:
    """The effective matrix, the right-hand sides and direct solutions of ``steps`` steps."""
    case = Case.from_toml(CASE)
    if quick:
        case = quick_case(case)
    t0 = time.perf_counter()
    model = build_model(case)
    system = build_track_soil_system(model)
    setup_s = time.perf_counter() - t0
    integ = system.integrator
    rows = integ._rows  # the base solve the step calls once per active-set change
    seen: list[tuple[FloatArray, FloatArray]] = []
    direct_cpu: list[float] = []
    plain = rows.solve

    def recording(rhs: FloatArray) -> FloatArray:
        c0 = time.process_time()
        x = plain(rhs)
        direct_cpu.append(time.process_time() - c0)
        if rhs.ndim == 1:
            seen.append((rhs.copy(), np.array(x)))
        return x

    rows.solve = recording  # type: ignore[method-assign]
    state = system.initial_state()
    for _ in range(steps):
        state = integ.step(state)
    overlap = overlap_rows(integ, state, seen[-1][0]) if overlap_too else {}
    a = sp.csr_matrix(integ.track.effective_matrix)
    out = {
        "a": a,
        "n_track": integ.n_track,
        "rhs": [s[0] for s in seen],
        "x": [s[1] for s in seen],
        "direct_cpu_ms": 1e3 * statistics.median(direct_cpu),
        "setup_s": setup_s,
        "dt": integ.dt,
        "n_dofs_model": model.n_dofs,
        "overlap": overlap,
        "step_timing_ms": {
            k: 1e3 * v / max(integ.timing["steps"], 1)
            for k, v in integ.timing.items()
            if k != "steps"
        },
    }
    integ.close()
    return out


def spectrum(a: sp.csr_matrix, solve: Callable[[FloatArray], FloatArray]) -> dict[str, float]:
    """Extreme eigenvalues of ``D^-1/2 A D^-1/2`` (D = diag A) and of ``A`` itself."""
    d = a.diagonal()
    s = 1.0 / np.sqrt(d)
    scaled = sp.diags(s) @ a @ sp.diags(s)
    n = a.shape[0]
    lmax_j = float(spla.eigsh(scaled, k=1, which="LA", tol=1e-3, return_eigenvectors=False)[0])
    # smallest of the scaled matrix: largest of its inverse, D^1/2 A^-1 D^1/2
    inv = spla.LinearOperator((n, n), matvec=lambda v: np.sqrt(d) * solve(np.sqrt(d) * v))
    lmin_j = 1.0 / float(spla.eigsh(inv, k=1, which="LA", tol=1e-3, return_eigenvectors=False)[0])
    lmax = float(spla.eigsh(a, k=1, which="LA", tol=1e-3, return_eigenvectors=False)[0])
    inv_a = spla.LinearOperator((n, n), matvec=solve)
    lmin = 1.0 / float(spla.eigsh(inv_a, k=1, which="LA", tol=1e-3, return_eigenvectors=False)[0])
    return {
        "lambda_max": lmax,
        "lambda_min": lmin,
        "cond": lmax / lmin,
        "jacobi_lambda_max": lmax_j,
        "jacobi_lambda_min": lmin_j,
        "jacobi_cond": lmax_j / lmin_j,
    }


def pcg(
    a: sp.csr_matrix,
    b: FloatArray,
    x0: FloatArray,
    precondition: Callable[[FloatArray], FloatArray],
    x_ref: FloatArray,
    target: float,
    max_iter: int,
) -> tuple[int, FloatArray]:
    """Preconditioned CG from ``x0`` until ``‖x − x_ref‖ ≤ target ‖x_ref‖``: iterations used
    (``max_iter + 1`` if not reached) and the final iterate. The error against the direct
    solution is the stopping test here on purpose: it measures the iterations a run would need
    for that accuracy, whatever residual test it would use."""
    ref = float(np.linalg.norm(x_ref))
    x = x0.copy()
    r = b - a @ x
    if np.linalg.norm(x - x_ref) <= target * ref:
        return 0, x
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for it in range(1, max_iter + 1):
        q = a @ p
        alpha = rz / float(p @ q)
        x += alpha * p
        r -= alpha * q
        if np.linalg.norm(x - x_ref) <= target * ref:
            return it, x
        z = precondition(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return max_iter + 1, x


def starts(xs: list[FloatArray], k: int) -> dict[str, FloatArray]:
    """Start vectors for solve ``k``: zero, previous solution, quadratic extrapolation."""
    out = {"zero": np.zeros_like(xs[k])}
    if k >= 1:
        out["previous"] = xs[k - 1]
    if k >= 3:
        out["extrapolated"] = 3.0 * xs[k - 1] - 3.0 * xs[k - 2] + xs[k - 3]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--target", type=float, default=1e-8)
    parser.add_argument("--max-iter", type=int, default=400)
    parser.add_argument("--picks", type=int, default=6, help="solves the PCG runs are timed on")
    parser.add_argument(
        "--overlap-only", action="store_true", help="only option (d): solve and soil overlapped"
    )
    parser.add_argument(
        "--overlap-loop", type=int, default=0, help="option (d) in the loop: this many steps"
    )
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    kernels.set_num_threads(min(2, kernels.max_threads()))
    rec: dict[str, Any] = {
        "benchmark": "bench_track_iterative",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "variant": "quick" if args.quick else "full",
        "load_average_start": os.getloadavg(),
        "target": args.target,
    }
    if args.overlap_loop:
        rec["overlap_loop"] = overlap_loop(args.quick, args.overlap_loop)
        rec["load_average_end"] = os.getloadavg()
        print(json.dumps(rec["overlap_loop"]["rel_diff"]), flush=True)
        name = f"bench_track_overlap_loop{'_quick' if args.quick else ''}.json"
        (args.json or HERE / "results" / name).write_text(json.dumps(rec, indent=2) + "\n")
        return
    seq = record_sequence(args.quick, args.steps, overlap_too=args.overlap_only)
    if args.overlap_only:
        rec["overlap"] = seq["overlap"]
        rec["step_timing_ms"] = seq["step_timing_ms"]
        print(json.dumps(rec), flush=True)
        name = f"bench_track_overlap{'_quick' if args.quick else ''}.json"
        (args.json or HERE / "results" / name).write_text(json.dumps(rec, indent=2) + "\n")
        return
    a, nt = seq["a"], seq["n_track"]
    rhs, xs = seq["rhs"], seq["x"]
    rec.update(
        {
            "n": int(a.shape[0]),
            "n_track": int(nt),
            "nnz": int(a.nnz),
            "dt_s": seq["dt"],
            "n_solves": len(rhs),
            "setup_s": seq["setup_s"],
            "direct_cpu_ms_in_loop": seq["direct_cpu_ms"],
        }
    )
    print(json.dumps({k: v for k, v in rec.items()}), flush=True)
    fact = factorize(a, "auto", symmetric=True)
    rec["spectrum"] = spectrum(a, fact.solve)
    print(json.dumps(rec["spectrum"]), flush=True)

    # how far each start is from the solution
    gaps: dict[str, list[float]] = {}
    for k in range(len(xs)):
        for name, x0 in starts(xs, k).items():
            gaps.setdefault(name, []).append(
                float(np.linalg.norm(x0 - xs[k]) / np.linalg.norm(xs[k]))
            )
    rec["start_error"] = {
        k: {"median": statistics.median(v), "max": max(v)} for k, v in gaps.items()
    }
    print(json.dumps(rec["start_error"]), flush=True)

    d_inv = 1.0 / a.diagonal()
    blocks = (
        factorize(a[:nt, :nt], "auto", symmetric=True),
        factorize(a[nt:, nt:], "auto", symmetric=True),
    )

    def jacobi(r: FloatArray) -> FloatArray:
        return d_inv * r

    def block(r: FloatArray) -> FloatArray:
        return np.concatenate([blocks[0].solve(r[:nt]), blocks[1].solve(r[nt:])])

    c0 = time.process_time()
    for _ in range(5):
        block(rhs[-1])
    block_ms = 1e3 * (time.process_time() - c0) / 5
    c0 = time.process_time()
    for _ in range(20):
        a @ rhs[-1]
    matvec_ms = 1e3 * (time.process_time() - c0) / 20
    c0 = time.process_time()
    for _ in range(10):
        fact.solve(rhs[-1])
    direct_ms = 1e3 * (time.process_time() - c0) / 10
    rec.update({"block_precond_ms": block_ms, "matvec_ms": matvec_ms, "direct_ms": direct_ms})
    print(json.dumps({"block": block_ms, "matvec": matvec_ms, "direct": direct_ms}), flush=True)
    results = []
    picks = sorted(set(range(3, len(xs), max(1, (len(xs) - 3) // args.picks))))
    for pname, prec in (("jacobi", jacobi), ("block", block)):
        for k in picks:
            for sname, x0 in starts(xs, k).items():
                c0 = time.process_time()
                its, x = pcg(a, rhs[k], x0, prec, xs[k], args.target, args.max_iter)
                cpu = time.process_time() - c0
                row = {
                    "preconditioner": pname,
                    "start": sname,
                    "solve": k,
                    "iterations": its,
                    "cpu_ms": 1e3 * cpu,
                    "error": float(np.linalg.norm(x - xs[k]) / np.linalg.norm(xs[k])),
                }
                results.append(row)
                print(json.dumps(row), flush=True)
    rec["pcg"] = results
    rec["load_average_end"] = os.getloadavg()
    rec["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    name = f"bench_track_iterative{'_quick' if args.quick else ''}.json"
    path = args.json or HERE / "results" / name
    path.write_text(json.dumps(rec, indent=2) + "\n")


if __name__ == "__main__":
    main()
