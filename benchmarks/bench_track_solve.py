"""One back-substitution of the reference case's implicit system, by solver back-end and ordering.

The time loop of ``examples/combined_transition.toml`` (seed 004) solves, once per step, the
Newmark effective matrix ``K + γ/(βΔt) C + 1/(βΔt²) M + K_x`` of its implicit set (track +
lean concrete, the interface springs on the diagonal): 76k DOFs at full resolution. This
script builds the model as ``fetrack run`` does, takes that matrix from a
:class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator` constructed with the run's time
step, and times, on one right-hand side:

* PARDISO Cholesky (mtype 2) through fetrack's wrapper with METIS (``iparm[1] = 2``, MKL's
  default and fetrack's) and with AMD (``iparm[1] = 0``), each on 1 and 2 MKL threads; and,
  through raw calls, the solve phase's three parallel modes (``iparm[24]``) and
  single-precision factors (``iparm[27] = 1``);
* SuperLU: COLAMD (general LU), MMD_AT_PLUS_A in symmetric mode (fetrack's SPD path), and
  NATURAL in symmetric mode after a reverse Cuthill-McKee permutation;
* scikit-sparse CHOLMOD (supernodal and simplicial) when ``sksparse`` imports;
* the LAPACK band Cholesky (``dpbtrf``/``dpbtrs``) after RCM when the half-bandwidth is small.

Each row: factor wall time, factor non-zeros, memory of the factors, and the solve's CPU time
(``time.process_time``: all threads of the process, the figure that survives a loaded machine)
and wall time, as medians (and the minimum) of ``--repeat`` calls after one warm-up; and the
solution's relative difference from PARDISO METIS's.

Usage::

    .venv/bin/python benchmarks/bench_track_solve.py [--quick] [--repeat 30] [--json out.json]
    .venv/bin/python benchmarks/bench_track_solve.py --quick --repeat 3   # smoke test
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import json
import os
import platform
import resource
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from fetrack import kernels
from fetrack.case import Case
from fetrack.integrators.mixed_soil import TrackSoilIntegrator
from fetrack.linsolve import _canonical_csr, _load_pardiso, _PardisoFactorization
from fetrack.model.model import build_model
from fetrack.run.coupled import coupled_time_step
from fetrack.run.time_grid import time_grid
from fetrack.study.variants import quick_case

HERE = Path(__file__).resolve().parent
CASE = HERE.parent / "examples" / "combined_transition.toml"
FloatArray = np.ndarray


def implicit_matrix(quick: bool) -> tuple[sp.csr_array, dict[str, Any]]:
    """The time loop's effective matrix of the reference case (quick or full resolution)."""
    case = Case.from_toml(CASE)
    if quick:
        case = quick_case(case)
    model = build_model(case)
    cm = model.coupled
    grid, _ = coupled_time_step(model, time_grid(model))
    k = cm.soil_stiffness_operator()
    integ = TrackSoilIntegrator(
        cm.track.mass,
        cm.track.damping,
        cm.track.stiffness,
        cm.soil_mass,
        k,
        cm.soil_damping_operator(k),
        cm.interface,
        grid.dt,
        soil_constrained=cm.fixed_dynamic,
        implicit_soil=cm.implicit_soil(),
        solver="auto",
    )
    a = sp.csr_array(integ.track.effective_matrix)
    info = {
        "n_dofs_model": model.n_dofs,
        "n_track": cm.track.n_dofs,
        "dt_s": grid.dt,
        # the back-end a run's solver = "auto" takes for this matrix (fetrack.linsolve)
        "auto_kind": integ.track.factorization.kind.value,
    }
    integ.close()
    return a, info


def timed(fn: Callable[[], Any], repeat: int) -> dict[str, float]:
    """Median and minimum CPU and wall time of ``repeat`` calls after one warm-up, ms."""
    fn()
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return {
        "solve_cpu_ms": 1e3 * statistics.median(cpu),
        "solve_cpu_min_ms": 1e3 * min(cpu),
        "solve_wall_ms": 1e3 * statistics.median(wall),
        "solve_wall_min_ms": 1e3 * min(wall),
    }


def _diff(x: FloatArray, ref: FloatArray | None) -> float | None:
    if ref is None:
        return None
    return float(np.linalg.norm(x - ref) / np.linalg.norm(ref))


def pardiso_rows(a: sp.csr_array, b: FloatArray, repeat: int) -> list[dict[str, Any]]:
    """PARDISO Cholesky with METIS and AMD orderings, on 1 and 2 MKL threads."""
    library = _load_pardiso()
    if library is None:
        return []
    rows = []
    csr = _canonical_csr(a)
    for ordering, code in (("METIS", 2), ("AMD", 0)):
        for threads in (1, 2):

            def init(pt: Any, mtype: Any, iparm: Any, code: int = code, t: int = threads) -> None:
                library.init(pt, mtype, iparm)
                ip = ctypes.cast(iparm, ctypes.POINTER(ctypes.c_int32))
                ip[1] = code  # fill-in reducing ordering
                ip[33] = t  # CNR on this many threads

            lib = dataclasses.replace(library, init=init, max_threads=threads)
            with threadpool_limits(limits=threads, user_api="blas"):
                t0 = time.perf_counter()
                fact = _PardisoFactorization(csr, True, lib)
                factor_s = time.perf_counter() - t0
                row = {
                    "solver": f"PARDISO Cholesky, {ordering}",
                    "threads": threads,
                    "factor_s": factor_s,
                    "factor_nnz": fact.factor_nnz,
                    "memory_MiB": (fact.memory_bytes or 0) / 2**20,
                    **timed(lambda f=fact: f.solve(b), repeat),
                }
                row["x"] = fact.solve(b)
                fact.close()
            rows.append(row)
    return rows


def _raw_pardiso_row(
    library: Any,
    up: sp.csr_array,
    b: FloatArray,
    label: str,
    over: dict[int, int],
    single: bool,
    threads: int,
    repeat: int,
) -> dict[str, Any]:
    """One PARDISO Cholesky (mtype 2) set up by hand, timed as :func:`timed` does."""
    n = up.shape[0]
    ia = np.ascontiguousarray(up.indptr + 1, dtype=np.int32)
    ja = np.ascontiguousarray(up.indices + 1, dtype=np.int32)
    int_p, dbl_p = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)

    def byref(v: int) -> Any:
        return ctypes.byref(ctypes.c_int32(v))

    dtype = np.float32 if single else np.float64
    values = np.ascontiguousarray(up.data, dtype=dtype)
    pt = np.zeros(64, dtype=library.pt_dtype)
    iparm = np.zeros(64, dtype=np.int32)
    pt_p = pt.ctypes.data_as(ctypes.POINTER(library.pt_ctype))
    library.init(pt_p, byref(2), iparm.ctypes.data_as(int_p))
    iparm[11], iparm[34], iparm[17], iparm[33] = 0, 0, -1, threads
    iparm[27] = 1 if single else 0
    for k, v in over.items():
        iparm[k] = v
    perm = np.zeros(0, dtype=np.int32)
    rhs = np.ascontiguousarray(b, dtype=dtype)
    x = np.zeros(n, dtype=dtype)

    def call(phase: int) -> None:
        error = ctypes.c_int32(0)
        library.function(
            pt_p, byref(1), byref(1), byref(2), byref(phase), byref(n),
            values.ctypes.data_as(dbl_p), ia.ctypes.data_as(int_p), ja.ctypes.data_as(int_p),
            perm.ctypes.data_as(int_p), byref(1), iparm.ctypes.data_as(int_p), byref(0),
            rhs.ctypes.data_as(dbl_p), x.ctypes.data_as(dbl_p), ctypes.byref(error),
        )  # fmt: skip
        if error.value != 0:
            raise RuntimeError(f"PARDISO phase {phase}: error {error.value}")

    with threadpool_limits(limits=threads, user_api="blas"):
        t0 = time.perf_counter()
        call(12)
        factor_s = time.perf_counter() - t0
        iparm[7] = 0  # no iterative refinement (as fetrack)
        row = {
            "solver": f"PARDISO Cholesky, METIS, {label}",
            "threads": threads,
            "factor_s": factor_s,
            "factor_nnz": int(iparm[17]),
            "memory_MiB": (int(iparm[15]) + int(iparm[16])) / 1024,
            **timed(lambda: call(33), repeat),
            "x": x.astype(np.float64),
        }
        call(-1)
    return row


def pardiso_raw_rows(a: sp.csr_array, b: FloatArray, repeat: int) -> list[dict[str, Any]]:
    """PARDISO settings fetrack's wrapper does not expose: the solve phase's parallel mode
    (``iparm[24]`` = 0, 1, 2) and single-precision factors (``iparm[27] = 1``: matrix,
    right-hand side and solution in float32), METIS ordering, 1 and 2 threads."""
    library = _load_pardiso()
    if library is None:
        return []
    up = sp.csr_array(sp.triu(_canonical_csr(a), format="csr"))
    up.sort_indices()
    variants = [(f"iparm[24] = {m}", {24: m}, False) for m in (0, 1, 2)]
    variants.append(("single-precision factors", {}, True))
    return [
        _raw_pardiso_row(library, up, b, label, over, single, threads, repeat)
        for threads in (1, 2)
        for label, over, single in variants
    ]


def superlu_rows(a: sp.csr_array, b: FloatArray, repeat: int) -> list[dict[str, Any]]:
    """SuperLU with three orderings (single-threaded)."""
    rows = []
    spd = {"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
    perm = csgraph.reverse_cuthill_mckee(sp.csr_matrix(a), symmetric_mode=True)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    a_rcm = sp.csc_matrix(a[perm][:, perm])
    variants: list[tuple[str, sp.csc_matrix, dict[str, Any], bool]] = [
        ("SuperLU LU, COLAMD", sp.csc_matrix(a), {}, False),
        ("SuperLU symmetric mode, MMD_AT_PLUS_A", sp.csc_matrix(a), {**spd}, False),
        ("SuperLU symmetric mode, NATURAL after RCM", a_rcm, {**spd}, True),
    ]
    for name, mat, opts, permuted in variants:
        spec = "COLAMD" if "COLAMD" in name else "MMD_AT_PLUS_A"
        spec = "NATURAL" if permuted else spec
        with threadpool_limits(limits=1, user_api="blas"):
            t0 = time.perf_counter()
            lu = spla.splu(mat, permc_spec=spec, **opts)
            factor_s = time.perf_counter() - t0
            nnz = int(lu.L.nnz + lu.U.nnz)

            def solve(lu: Any = lu, permuted: bool = permuted) -> FloatArray:
                if permuted:
                    return np.asarray(lu.solve(b[perm])[inv])
                return np.asarray(lu.solve(b))

            rows.append(
                {
                    "solver": name,
                    "threads": 1,
                    "factor_s": factor_s,
                    "factor_nnz": nnz,
                    "memory_MiB": 12 * nnz / 2**20,
                    **timed(solve, repeat),
                    "x": solve(),
                }
            )
    return rows


def cholmod_rows(a: sp.csr_array, b: FloatArray, repeat: int) -> list[dict[str, Any]]:
    """scikit-sparse CHOLMOD, supernodal and simplicial, when it is installed."""
    try:
        from sksparse.cholmod import cholesky  # optional: measured only where installed
    except ImportError:
        return []
    rows = []
    for mode in ("supernodal", "simplicial"):
        for threads in (1, 2):
            with threadpool_limits(limits=threads, user_api="blas"):
                t0 = time.perf_counter()
                fac = cholesky(sp.csc_matrix(a), mode=mode)
                factor_s = time.perf_counter() - t0
                nnz = int(fac.L().nnz)
                rows.append(
                    {
                        "solver": f"CHOLMOD {mode}",
                        "threads": threads,
                        "factor_s": factor_s,
                        "factor_nnz": nnz,
                        "memory_MiB": 12 * nnz / 2**20,
                        **timed(lambda f=fac: f(b), repeat),
                        "x": np.asarray(fac(b)),
                    }
                )
    return rows


def banded_rows(
    a: sp.csr_array, b: FloatArray, repeat: int, max_half_bandwidth: int
) -> tuple[list[dict[str, Any]], int]:
    """LAPACK band Cholesky after RCM, if the half-bandwidth is at most the limit."""
    perm = csgraph.reverse_cuthill_mckee(sp.csr_matrix(a), symmetric_mode=True)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    p = sp.coo_matrix(a[perm][:, perm])
    hb = int(np.max(np.abs(p.row - p.col)))
    if hb > max_half_bandwidth:
        return [], hb
    n = a.shape[0]
    upper = p.row <= p.col
    band = np.zeros((hb + 1, n))
    band[hb + p.row[upper] - p.col[upper], p.col[upper]] = p.data[upper]
    rows = []
    for threads in (1, 2):
        with threadpool_limits(limits=threads, user_api="blas"):
            t0 = time.perf_counter()
            cb = sla.cholesky_banded(band, lower=False)
            factor_s = time.perf_counter() - t0

            def solve(cb: FloatArray = cb) -> FloatArray:
                return np.asarray(sla.cho_solve_banded((cb, False), b[perm])[inv])

            rows.append(
                {
                    "solver": f"LAPACK band Cholesky after RCM (half-bandwidth {hb})",
                    "threads": threads,
                    "factor_s": factor_s,
                    "factor_nnz": int(band.size),
                    "memory_MiB": 8 * band.size / 2**20,
                    **timed(solve, repeat),
                    "x": solve(),
                }
            )
    return rows, hb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the case's [quick] variant")
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--max-band", type=int, default=400, help="largest half-bandwidth tried")
    parser.add_argument("--json", type=Path, help="output JSON (default benchmarks/results/)")
    parser.add_argument(
        "--only",
        nargs="+",
        choices=("pardiso", "superlu", "cholmod", "band"),
        default=("pardiso", "superlu", "cholmod", "band"),
        help="back-ends to measure (default: all)",
    )
    args = parser.parse_args()
    kernels.set_num_threads(min(2, kernels.max_threads()))
    record: dict[str, Any] = {
        "benchmark": "bench_track_solve",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "variant": "quick" if args.quick else "full",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_average_start": os.getloadavg(),
    }
    a, info = implicit_matrix(args.quick)
    record.update(info)
    record["n"], record["nnz"] = int(a.shape[0]), int(a.nnz)
    print(f"implicit matrix: n = {a.shape[0]}, nnz = {a.nnz}", flush=True)
    b = np.random.default_rng(7).standard_normal(a.shape[0])
    rows = pardiso_rows(a, b, args.repeat) if "pardiso" in args.only else []
    rows += pardiso_raw_rows(a, b, args.repeat) if "pardiso" in args.only else []
    rows += superlu_rows(a, b, args.repeat) if "superlu" in args.only else []
    rows += cholmod_rows(a, b, args.repeat) if "cholmod" in args.only else []
    if "band" in args.only:
        band, hb = banded_rows(a, b, args.repeat, args.max_band)
        rows += band
        record["rcm_half_bandwidth"] = hb
    ref = rows[0]["x"] if rows else None
    for row in rows:
        x = row.pop("x")
        row["rel_diff_vs_first"] = _diff(x, ref)
        row["rel_residual"] = float(np.linalg.norm(a @ x - b) / np.linalg.norm(b))
        print(json.dumps(row), flush=True)
    record["rows"] = rows
    record["load_average_end"] = os.getloadavg()
    record["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    name = f"bench_track_solve{'_quick' if args.quick else ''}.json"
    path = args.json or HERE / "results" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
