"""Cost of the explicit substructure step on a seed-004-sized layered soil mesh.

Default (``--mesh layered``): the seed-004 layered soil of ``benchmarks/bench_soil_mesh.py``
(52.2 m × 9.1 m; slab 0–17.1 m on lean concrete 0.15 / FPL 0.15 / prepared subgrade 0.15 /
formation 0.30 / subsoil 1.20 m; transition-1, transition-2 and ballasted on ballast 0.30 /
sub-ballast 0.15 / prepared subgrade 0.15 / formation 0.30 / subsoil 1.20 m; materials of
``fetrack.materials.MATERIALS``; the approach-slab interface split; ten elements per shear
wavelength at ``--f-max`` = 50 Hz, l_max = 0.25 m: about 155k cells and 524k DOFs), built with
:func:`fetrack.mesh.soil.layered_mesh`, with a lumped mass, Rayleigh damping (5 % at 5 and
50 Hz) and Lysmer–Kuhlemeyer dashpots on the sides, the ends and the bottom
(:func:`fetrack.model.substructure.absorbing_boundary_matrix`). ``--mesh box`` keeps the former
three-layer box (348 × 26 × 15 cells, 452 304 DOFs). Measured in one run:

* mesh generation, distinct element matrices (``unique_element_matrices``), CSR assembly
  (``fetrack.kernels.assemble_hex_csr``; and the generic scipy COO → CSR path), kernel
  operator set-up (``make_stiffness_operator``);
* (i) scikit-fem's *global* assembly of the same stiffness (``linear_elasticity`` with the
  per-cell Lamé parameters on a ``MeshHex1`` of the whole mesh) and its scipy CSR ``K u`` and
  Zhai step (numpy vector updates);
* (ii) fetrack's own CSR path (``ParallelCsrOperator``, fused updates), 1 and 2 threads;
* the matrix-free kernel: ``K u``, ``K (u + β v)`` and the full Zhai step, 1 and 2 threads;
* the stable time step (Gershgorin, power iteration; undamped, Rayleigh only, dashpots only
  and both, to show what limits it);
* memory: the peak RSS of the fetrack path alone, measured in a separate subprocess (this
  script with ``--fetrack-only``), and the peak of the full run.

Variants are timed in interleaved rounds (the machine is shared); the load average at start
and end and the CPU used by other processes during the timing are recorded. Writes
``benchmarks/results/bench_substructure.json`` and prints a table. Run with
``.venv/bin/python benchmarks/bench_substructure.py [--mesh layered|box] [--quick]``;
``--quick`` uses a much smaller mesh (a smoke test of the script).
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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import scipy.sparse as sp

from fetrack import kernels
from fetrack.elements.hex8 import VTK_TO_SKFEM, lame_parameters, unique_element_matrices
from fetrack.integrators.stability import stable_time_step
from fetrack.integrators.zhai import CsrOperator, RayleighDamping, Zhai
from fetrack.materials import MATERIALS, rayleigh_coefficients
from fetrack.mesh.soil import (
    InterfaceSplit,
    default_sizing,
    interface_elevation,
    layered_mesh,
)
from fetrack.mesh.solid import SolidMesh, box_mesh
from fetrack.model.substructure import absorbing_boundary_matrix, cell_constants

RESULTS = Path(__file__).resolve().parent / "results" / "bench_substructure.json"

#: Box mode: (name, bottom of the layer below the surface m, E Pa, ν, ρ kg/m³)
LAYERS = [
    ("frost_protection", 0.5, 120e6, 0.30, 2000.0),
    ("formation", 1.0, 80e6, 0.30, 1950.0),
    ("subsoil", 2.5, 60e6, 0.35, 1900.0),
]
XI, F1, F2 = 0.05, 5.0, 50.0  # Rayleigh: 5 % at 5 Hz and 50 Hz

# Layered mode: seed 004 Table 1
from seed004_soil import SEGMENTS, X_LINES, Y_LINES  # noqa: E402

WIDTH = 9.1
ABSORBING = ["x_min", "x_max", "y_min", "y_max", "bottom"]

TARGETS = {"assembly_s": 10.0, "zhai_step_ms": 15.0, "peak_memory_GB": 4.0}

#: Elements of each array of the triad that measures main memory, not cache (3 × 256 MB: larger
#: than the 480 MiB last-level cache this VM reports)
DRAM_TRIAD_N = 2**25


@numba.njit(parallel=True, cache=True, fastmath=False, boundscheck=False)
def _triad_numba(a: np.ndarray, b: np.ndarray, c: np.ndarray, s: float) -> None:  # pragma: no cover
    """STREAM triad ``a = b + s c``: 24 bytes per element (two reads, one write)."""
    for i in numba.prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def _triad_numpy(a: np.ndarray, b: np.ndarray, c: np.ndarray, s: float) -> None:
    """The same triad in numpy: two passes (``a = s c``, ``a += b``), so 40 bytes moved per
    element, counted as STREAM counts it (24)."""
    np.multiply(c, s, out=a)
    np.add(a, b, out=a)


def step_bytes(n_cells: int, n_dofs: int) -> dict[str, Any]:
    """Bytes the kernel K·u and the fused Zhai step read and write, each array counted once per
    pass that touches it (a lower bound of the traffic: gathered ``u``, ``v`` and the
    scattered ``r`` are counted once although each node belongs to up to 8 cells).

    ``m`` cells, ``n`` DOFs. Per cell: 8 int32 node indices, 1 int32 matrix index, 2 float64
    weights (``s_e``, ``β s_e``); the ``t`` distinct element matrices (4.6 kB each) stay in cache.

    * ``K u`` (``apply``, the benchmark's K·u): zero ``r`` (write n), then read the cells
      (32 + 4 + 8 bytes per cell: one weight), read ``u``, read and write ``r``: ``44 m + 32 n``.
    * Zhai step (fused, Rayleigh in the same product): ``apply_combined`` accumulating into the
      zeroed work buffer: cells (52 bytes per cell), read ``u`` and ``v``, read and write ``r``
      (``52 m + 32 n``); then the fused correction with the next predictor: reads force, ``r``,
      the diagonal damping, ``v``, ``1/m``, ``u``, ``a_old`` and writes ``r`` (zeroed), ``a``,
      ``u_next``, ``v_next`` (``88 n``): ``52 m + 120 n`` in all.
    """
    m, n = int(n_cells), int(n_dofs)
    ku = 44 * m + 32 * n
    step = 52 * m + 120 * n
    return {
        "Ku": ku,
        "zhai_step": step,
        "zhai_step_parts": {
            "kernel_cells": 52 * m,
            "kernel_vectors": 32 * n,
            "correction_vectors": 88 * n,
        },
        "formula": {"Ku": "44 m + 32 n", "zhai_step": "52 m + 120 n"},
    }


def _triads(nbytes: int) -> tuple[tuple[np.ndarray, ...], float]:
    """Three arrays of a triad that moves ``nbytes`` (STREAM count: 24 bytes per element)."""
    k = max(1, nbytes // 24)
    rng = np.random.default_rng(1)
    return (np.empty(k), rng.random(k), rng.random(k)), 0.5


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _timeit(f: Callable[[], Any], repeat: int, warmup: int = 2) -> dict[str, float]:
    for _ in range(warmup):
        f()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    a = np.array(ts) * 1e3
    return {
        "median_ms": float(np.median(a)),
        "min_ms": float(a.min()),
        "p90_ms": float(np.percentile(a, 90)),
        "repeat": repeat,
    }


def _interleaved(
    variants: dict[str, tuple[int, Callable[[], Any]]], rounds: int, per_round: int
) -> dict[str, dict[str, float]]:
    """Time ``variants`` (name -> (numba threads, call)) in alternating rounds."""
    samples: dict[str, list[float]] = {k: [] for k in variants}
    cpu: dict[str, list[float]] = {k: [] for k in variants}
    for th, f in variants.values():  # warm-up (compilation, caches, first-touch)
        kernels.set_num_threads(th)
        f()
        f()
    for _ in range(rounds):
        for k, (th, f) in variants.items():
            kernels.set_num_threads(th)
            for _ in range(per_round):
                c0, t0 = time.process_time(), time.perf_counter()
                f()
                samples[k].append(time.perf_counter() - t0)
                cpu[k].append(time.process_time() - c0)
    out = {}
    for k, ts in samples.items():
        a = np.array(ts) * 1e3
        out[k] = {
            "median_ms": float(np.median(a)),
            "min_ms": float(a.min()),
            "p90_ms": float(np.percentile(a, 90)),
            # CPU time of the process (all its threads; a waiting OpenMP thread spins, so with
            # 2 threads on a loaded machine this counts waiting too)
            "cpu_median_ms": float(np.median(cpu[k])) * 1e3,
            "samples": int(a.size),
        }
    return out


class _OtherLoad:
    """CPU (in cores) used by *other* processes while the block runs (/proc/stat − self)."""

    def __enter__(self) -> _OtherLoad:
        self._t0, self._busy0, self._self0 = time.perf_counter(), _busy_s(), _self_cpu_s()
        self.result: float | None = None
        return self

    def __exit__(self, *exc: object) -> None:
        wall = time.perf_counter() - self._t0
        busy, own = _busy_s() - self._busy0, _self_cpu_s() - self._self0
        self.result = None if wall <= 0 or busy < 0 else max(0.0, (busy - own) / wall)


def _busy_s() -> float:
    try:
        fields = [float(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return -1.0
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _self_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _dashpots(
    mesh: Any, cell_E: np.ndarray, cell_nu: np.ndarray, cell_rho: np.ndarray
) -> np.ndarray:
    """Lumped Lysmer–Kuhlemeyer dashpots ρV_pA (normal), ρV_sA (tangential), N·s/m."""
    n = mesh.n_nodes
    lam = cell_E * cell_nu / ((1 + cell_nu) * (1 - 2 * cell_nu))
    mu = cell_E / (2 * (1 + cell_nu))
    vp_cell, vs_cell = np.sqrt((lam + 2 * mu) / cell_rho), np.sqrt(mu / cell_rho)
    # a boundary node takes the properties of the deepest/adjacent cell it belongs to (max)
    node_zrho_vp = np.zeros(n)
    node_zrho_vs = np.zeros(n)
    np.maximum.at(node_zrho_vp, mesh.cells.ravel(), np.repeat(cell_rho * vp_cell, 8))
    np.maximum.at(node_zrho_vs, mesh.cells.ravel(), np.repeat(cell_rho * vs_cell, 8))
    c = np.zeros(3 * n)
    for name, axis in (("x_min", 0), ("x_max", 0), ("y_min", 1), ("y_max", 1), ("bottom", 2)):
        faces = mesh.face_sets[name]
        P = mesh.nodes[faces]
        area = np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 3] - P[:, 0]), axis=1)
        trib = np.bincount(faces.ravel(), weights=np.repeat(area / 4, 4), minlength=n)
        for comp in range(3):
            imp = node_zrho_vp if comp == axis else node_zrho_vs
            c[comp::3] += imp * trib
    return c


@dataclass
class Model:
    """A mesh with its per-cell constants and the absorbing dashpots."""

    mesh: SolidMesh
    young: np.ndarray
    poisson: np.ndarray
    density: np.ndarray
    dashpots: sp.csr_matrix
    info: dict[str, Any]


def _build_model(args: argparse.Namespace) -> tuple[Model, dict[str, float]]:
    """The benchmark mesh and the time of its generation (and of the dashpots)."""
    times: dict[str, float] = {}
    if args.mesh == "box":
        nx, ny, nz = (88, 13, 8) if args.quick else (348, 26, 15)
        t0 = time.perf_counter()
        mesh = box_mesh(
            np.linspace(0.0, 52.2, nx + 1),
            np.linspace(0.0, 9.1, ny + 1),
            np.linspace(-2.5, 0.0, nz + 1),
        )
        times["mesh_s"] = time.perf_counter() - t0
        depth = -mesh.nodes[mesh.cells][:, :, 2].mean(axis=1)
        layer = np.searchsorted(np.array([b for _, b, *_ in LAYERS]), depth)
        props = np.array([[E, nu, rho] for _, _, E, nu, rho in LAYERS])
        E, nu, rho = props[layer].T
        t0 = time.perf_counter()
        dash = sp.diags(_dashpots(mesh, E, nu, rho)).tocsr()
        times["dashpots_s"] = time.perf_counter() - t0
        info = {"mesh": "box", "cell_size_m": [52.2 / nx, 9.1 / ny, 2.5 / nz]}
        return Model(mesh, E, nu, rho, dash, info), times
    f_max = 15.0 if args.quick else args.f_max
    used = {la.material for s in SEGMENTS for la in s.layers}
    materials = {name: MATERIALS[name] for name in sorted(used)}
    t0 = time.perf_counter()
    sizing = default_sizing(materials.values(), f_max, near=0.15, growth=1.3)
    split = InterfaceSplit(
        "approach_slab", 17.1, 26.1, -1.5, 1.5, interface_elevation(SEGMENTS[1], "ballast")
    )
    x_lines = X_LINES[::4] if args.quick else X_LINES
    soil = layered_mesh(SEGMENTS, WIDTH, sizing, x_lines=x_lines, y_lines=Y_LINES, splits=[split])
    times["mesh_s"] = time.perf_counter() - t0
    mesh = soil.mesh
    c = cell_constants(mesh, materials)
    t0 = time.perf_counter()
    dash = absorbing_boundary_matrix(mesh, materials, ABSORBING)
    times["dashpots_s"] = time.perf_counter() - t0
    info = {
        "mesh": "layered (seed 004)",
        "f_max_hz": f_max,
        "l_max_m": sizing.far,
        "grid_lines": [int(soil.x.size), int(soil.y.size), int(soil.z.size)],
        "materials": sorted(used),
        "split": "approach_slab interface 17.1-26.1 m",
    }
    return Model(mesh, c.young, c.poisson, c.density, dash, info), times


def _damping_parts(
    model: Model, mass: np.ndarray
) -> tuple[float, float, np.ndarray, CsrOperator | None, dict[str, Any]]:
    """Rayleigh ``α, β``, the diagonal (α M + lumped dashpots) and any non-diagonal rest."""
    alpha, beta = rayleigh_coefficients(XI, F1, F2)
    C = model.dashpots
    d = C.diagonal()
    off = C - sp.diags(d)
    off.eliminate_zeros()
    off_max = float(abs(off).max()) if off.nnz else 0.0
    diagonal_only = off_max <= 1e-12 * float(np.abs(d).max())
    extra = None if diagonal_only else CsrOperator(off.tocsr())
    info = {
        "alpha_1_per_s": alpha,
        "beta_s": beta,
        "xi": XI,
        "f1_hz": F1,
        "f2_hz": F2,
        "dashpot_dofs": int(np.count_nonzero(d)),
        "dashpot_nnz": int(C.nnz),
        "dashpot_offdiag_max_rel": off_max / float(np.abs(d).max()),
        "dashpots_as": "diagonal" if diagonal_only else "diagonal + CSR extra",
        "absorbing_faces": ABSORBING,
    }
    return alpha, beta, alpha * mass + d, extra, info


def _skfem_global(model: Model) -> tuple[sp.csr_matrix, dict[str, float]]:
    """scikit-fem's global assembly of the stiffness, in fetrack's node-major DOF order."""
    from skfem import Basis, ElementHex1, ElementVector, MeshHex1
    from skfem.models.elasticity import linear_elasticity

    mesh = model.mesh
    times = {}
    t0 = time.perf_counter()
    m = MeshHex1(
        np.ascontiguousarray(mesh.nodes.T), np.ascontiguousarray(mesh.cells[:, VTK_TO_SKFEM].T)
    )
    basis = Basis(m, ElementVector(ElementHex1()), intorder=3)
    times["skfem_mesh_basis_s"] = time.perf_counter() - t0
    lam, mu = lame_parameters(model.young, model.poisson)
    t0 = time.perf_counter()
    K = linear_elasticity(lam[:, None], mu[:, None]).assemble(basis)
    times["skfem_assemble_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # fetrack DOF 3 n + c is skfem DOF nodal_dofs[c, n]
    order = np.ascontiguousarray(basis.nodal_dofs.T).ravel()
    del basis
    if not np.array_equal(order, np.arange(order.size)):
        K = K[order][:, order]
    K = K.tocsr()
    times["skfem_reorder_s"] = time.perf_counter() - t0
    times["skfem_total_s"] = (
        times["skfem_mesh_basis_s"] + times["skfem_assemble_s"] + times["skfem_reorder_s"]
    )
    return K, times


def _elements(model: Model) -> tuple[Any, np.ndarray]:
    """Distinct element matrices and the lumped DOF mass."""
    mesh = model.mesh
    ue = unique_element_matrices(mesh.nodes[mesh.cells], model.young, model.poisson, model.density)
    node_mass = np.bincount(
        mesh.cells.ravel(), weights=ue.lumped_mass[ue.index].ravel(), minlength=mesh.n_nodes
    )
    return ue, np.repeat(node_mass, 3)


def _surface_force(mesh: SolidMesh) -> np.ndarray:
    force = np.zeros(3 * mesh.n_nodes)
    force[2::3][mesh.node_sets["top"]] = -1e3
    return force


def _fetrack_only(args: argparse.Namespace) -> dict[str, Any]:
    """The fetrack path alone (run in its own process for its peak memory)."""
    rss: dict[str, float] = {"start": _rss_mb()}
    model, times = _build_model(args)
    rss["after_mesh_and_dashpots"] = _rss_mb()
    ue, mass = _elements(model)
    rss["after_element_matrices"] = _rss_mb()
    mesh = model.mesh
    op = kernels.make_stiffness_operator(
        mesh.cells, mesh.n_nodes, ue.stiffness, ue.index, prefer="kernel"
    )
    rss["after_kernel_operator"] = _rss_mb()
    _, beta, diag, extra, _ = _damping_parts(model, mass)
    damping = RayleighDamping(op, beta, diagonal=diag, extra=extra)
    dt = stable_time_step(mass, op, damping, method="gershgorin").dt_max
    force = _surface_force(mesh)
    kernels.set_num_threads(min(2, kernels.max_threads()))
    z = Zhai(mass, op, damping, dt, fused=True)
    st = z.init()
    for _ in range(args.steps):
        st = z.step(st, force)
    rss["after_zhai_steps_kernel"] = _rss_mb()
    kernel_peak = rss["after_zhai_steps_kernel"]
    del z, st
    K = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes, ue.stiffness, ue.index)
    par = kernels.ParallelCsrOperator(K)
    z = Zhai(mass, par, RayleighDamping(par, beta, diagonal=diag, extra=extra), dt, fused=True)
    st = z.init()
    for _ in range(args.steps):
        st = z.step(st, force)
    rss["after_csr_path"] = _rss_mb()
    return {
        "dofs": 3 * mesh.n_nodes,
        "rss_MB": rss,
        "kernel_path_peak_MB": kernel_peak,
        "with_csr_path_peak_MB": rss["after_csr_path"],
        "times": times,
    }


def _run_fetrack_subprocess(args: argparse.Namespace) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fetrack_only.json"
        cmd = [
            sys.executable,
            str(Path(__file__).resolve()),
            "--fetrack-only",
            "--mesh",
            args.mesh,
            "--f-max",
            str(args.f_max),
            "--output",
            str(path),
        ]
        if args.quick:
            cmd.append("--quick")
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        res = json.loads(path.read_text())
    res["ru_maxrss_children_MB"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    res["wall_s"] = wall
    return res


def _blas_info() -> dict[str, Any]:
    """The BLAS kernels the kernel's gemm runs on, and the CPU LLVM compiles numba for.

    OpenBLAS picks its kernels from the CPU it detects (``architecture``); in a VM whose CPU
    model it does not know it may fall back to a generic SSE kernel (``Prescott``/``Katmai``),
    which makes the kernel K·u ~2.2× slower (benchmarks/RESULTS.md, issue #15 item 5). Set
    ``OPENBLAS_CORETYPE`` (e.g. ``SkylakeX`` or ``Haswell``) to override it.
    """
    from threadpoolctl import threadpool_info

    try:
        import llvmlite.binding as llvm

        cpu = str(llvm.get_host_cpu_name())
    except Exception:  # diagnostic only
        cpu = "unknown"
    return {
        "llvm_host_cpu": cpu,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "libraries": [
            {k: d.get(k) for k in ("internal_api", "version", "architecture", "filepath")}
            for d in threadpool_info()
        ],
    }


def _memory_floor(
    args: argparse.Namespace,
    timings: dict[str, Any],
    traffic: dict[str, Any],
    thread_counts: list[int],
) -> dict[str, Any]:
    """The triads' bandwidth and the kernel's and the step's time over the floor.

    The floor of a pass is the fastest triad (numba, any thread count) over the same bytes,
    timed in the same rounds as the pass (so the load of a shared machine affects both).
    A triad over :data:`DRAM_TRIAD_N` elements per array (beyond the last-level cache) is timed
    after the rounds, for the main-memory bandwidth.
    """
    med = {
        k: t["median_ms"] for k, t in timings.items() if isinstance(t, dict) and "median_ms" in t
    }
    out: dict[str, Any] = {}
    for label, key, nbytes in (
        ("Ku", "Ku_bytes", traffic["Ku"]),
        ("zhai_step", "step_bytes", traffic["zhai_step"]),
    ):
        bw = {}
        for variant in ["numpy"] + [f"numba_{th}t" for th in thread_counts]:
            t = med[f"triad_{key}_{variant}"]
            bw[variant] = {"ms": t, "GB_per_s": nbytes / (t * 1e-3) / 1e9}
        floor = min(med[f"triad_{key}_numba_{th}t"] for th in thread_counts)
        prefix = "Ku_kernel" if label == "Ku" else "zhai_step_kernel"
        cpu1 = timings[f"triad_{key}_numba_1t"]["cpu_median_ms"]
        out[label] = {
            "bytes": nbytes,
            "triads": bw,
            "floor_ms": floor,
            "kernel_over_floor": {f"{th}t": med[f"{prefix}_{th}t"] / floor for th in thread_counts},
            # one thread, CPU time: what a loaded machine distorts least
            "floor_cpu_1t_ms": cpu1,
            "triad_cpu_1t_GB_per_s": nbytes / (cpu1 * 1e-3) / 1e9,
            "kernel_over_floor_cpu_1t": timings[f"{prefix}_1t"]["cpu_median_ms"] / cpu1,
        }
    k = 2**16 if args.quick else DRAM_TRIAD_N
    a, b, c = np.empty(k), np.ones(k), np.ones(k)
    dram = {}
    for th in thread_counts:
        kernels.set_num_threads(th)
        c0 = time.process_time()
        r = _timeit(lambda: _triad_numba(a, b, c, 0.5), repeat=5, warmup=1)
        cpu_ms = (time.process_time() - c0) / 6 * 1e3
        dram[f"numba_{th}t"] = {
            "ms": r["median_ms"],
            "GB_per_s": 24 * k / (r["median_ms"] * 1e-3) / 1e9,
            "cpu_mean_ms": cpu_ms,  # all threads' CPU (a waiting thread spins)
            "GB_per_s_cpu": 24 * k / (cpu_ms * 1e-3) / 1e9,
        }
    out["dram_triad"] = {"elements_per_array": k, "bytes": 24 * k, **dram}
    return out


def _bound(b: Any, t: float | None = None) -> dict[str, Any]:
    out = {
        "dt_max_s": b.dt_max,
        "omega_max_rad_s": b.omega_max,
        "xi": b.xi_at_omega_max,
        "iterations": b.iterations,
        "converged": b.converged,
    }
    if t is not None:
        out["time_s"] = t
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--mesh",
        choices=("layered", "box"),
        default="layered",
        help="seed-004 layered soil (default) or the former 3-layer box",
    )
    parser.add_argument(
        "--f-max",
        type=float,
        default=50.0,
        help="layered mesh: ten elements per shear wavelength at this Hz",
    )
    parser.add_argument("--quick", action="store_true", help="small mesh (smoke test)")
    parser.add_argument(
        "--steps", type=int, default=5, help="timed Zhai steps per variant and round"
    )
    parser.add_argument("--rounds", type=int, default=6, help="interleaved timing rounds")
    parser.add_argument("--no-coo", action="store_true", help="skip the scipy COO assembly")
    parser.add_argument(
        "--no-skfem", action="store_true", help="skip scikit-fem's global assembly (reference (i))"
    )
    parser.add_argument(
        "--no-subprocess",
        action="store_true",
        help="skip the separate fetrack-only memory measurement",
    )
    parser.add_argument(
        "--no-power",
        action="store_true",
        help="skip the power iterations (Δt from the Gershgorin bound; for a loaded machine)",
    )
    parser.add_argument(
        "--fetrack-only",
        action="store_true",
        help="run the fetrack path only and write its memory (internal)",
    )
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    if args.fetrack_only:
        res = _fetrack_only(args)
        args.output.write_text(json.dumps(res, indent=2))
        print(json.dumps(res["rss_MB"]))
        return res

    out: dict[str, Any] = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numpy": np.__version__,
            "numba_threads_max": kernels.max_threads(),
            "load_average_start": os.getloadavg(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
    }
    timings: dict[str, Any] = {}

    # --- peak memory of the fetrack path alone, in its own process -----------------------
    if not args.no_subprocess:
        out["fetrack_only_subprocess"] = _run_fetrack_subprocess(args)

    # --- mesh, element matrices, assembly ------------------------------------------------
    model, mesh_times = _build_model(args)
    timings.update(mesh_times)
    mesh = model.mesh
    n = 3 * mesh.n_nodes
    out["model"] = {"cells": mesh.n_cells, "nodes": mesh.n_nodes, "dofs": n, **model.info}
    t0 = time.perf_counter()
    ue, mass = _elements(model)
    timings["element_matrices_unique_s"] = time.perf_counter() - t0
    Ke, index = ue.stiffness, ue.index
    out["model"]["unique_element_matrices"] = int(Ke.shape[0])
    out["model"]["element_implementation"] = "fetrack.elements.hex8 (scikit-fem, unique path)"

    t0 = time.perf_counter()
    K_csr = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes, Ke, index)
    timings["csr_assembly_numba_first_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    K_csr = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes, Ke, index)
    timings["csr_assembly_numba_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    op = kernels.make_stiffness_operator(mesh.cells, mesh.n_nodes, Ke, index, prefer="kernel")
    timings["kernel_operator_setup_s"] = time.perf_counter() - t0
    timings["fetrack_assembly_total_s"] = (
        timings["element_matrices_unique_s"]
        + timings["csr_assembly_numba_s"]
        + timings["kernel_operator_setup_s"]
    )
    out["memory"] = {
        "csr_nnz": int(K_csr.nnz),
        "csr_MB": CsrOperator(K_csr).nbytes / 2**20,
        "kernel_operator_MB": op.nbytes / 2**20,
        "vector_MB": n * 8 / 2**20,
        "peak_rss_MB_after_fetrack_assembly": _rss_mb(),
    }
    out["kernel"] = {
        "colours": op.colouring.n_colours,
        "blocks": op.colouring.n_blocks,
        "block_size": op.colouring.block_size,
        "gemm_rows": kernels.GEMM_ROWS,
    }
    if not args.no_coo:
        t0 = time.perf_counter()
        dofs = (3 * mesh.cells[:, :, None] + np.arange(3)).reshape(-1, 24)
        rows = np.broadcast_to(dofs[:, :, None], (mesh.n_cells, 24, 24)).ravel()
        cols = np.broadcast_to(dofs[:, None, :], (mesh.n_cells, 24, 24)).ravel()
        K_coo = sp.coo_matrix((Ke[index].ravel(), (rows, cols)), shape=(n, n)).tocsr()
        timings["csr_assembly_scipy_coo_s"] = time.perf_counter() - t0
        out["check_csr_numba_vs_coo_max_rel"] = float(abs(K_coo - K_csr).max() / abs(K_csr).max())
        del K_coo, rows, cols, dofs

    # --- (i) scikit-fem global assembly ----------------------------------------------------
    K_ref = K_csr
    if not args.no_skfem:
        K_sk, sk_times = _skfem_global(model)
        timings.update(sk_times)
        out["check_skfem_vs_fetrack_csr_max_rel"] = float(
            abs(K_sk - K_csr).max() / abs(K_csr).max()
        )
        out["memory"]["skfem_csr_nnz"] = int(K_sk.nnz)
        out["memory"]["peak_rss_MB_after_skfem"] = _rss_mb()
        K_ref = K_sk
    ref_name = "skfem" if not args.no_skfem else "fetrack"

    # --- damping and the stable time step --------------------------------------------------
    alpha, beta, diag, extra, dinfo = _damping_parts(model, mass)
    out["damping"] = dinfo
    thread_counts = sorted({1, min(2, kernels.max_threads())})
    threads_before = kernels.get_num_threads()
    kernels.set_num_threads(thread_counts[-1])
    damping_k = RayleighDamping(op, beta, diagonal=diag, extra=extra)
    bounds = {}
    t0 = time.perf_counter()
    b = stable_time_step(mass, op, damping_k, method="gershgorin")
    bounds["gershgorin"] = _bound(b, time.perf_counter() - t0)
    power = {"method": "power", "rtol": 1e-6, "max_iter": 2000}
    variants = {
        "power": damping_k,
        "power_undamped": None,
        "power_rayleigh_only": RayleighDamping(op, beta, diagonal=alpha * mass),
        "power_dashpots_only": RayleighDamping(op, 0.0, diagonal=diag - alpha * mass, extra=extra),
    }
    if args.no_power:  # Gershgorin only: dt is smaller (conservative), the timings are not
        variants = {}
    for key, damp in variants.items():
        t0 = time.perf_counter()
        b = stable_time_step(mass, op, damp, **power)  # type: ignore[arg-type]
        bounds[key] = _bound(b, time.perf_counter() - t0)
    out["stable_time_step"] = bounds
    if args.no_power:
        for key in ("power", "power_undamped", "power_rayleigh_only", "power_dashpots_only"):
            bounds[key] = bounds["gershgorin"]
    dt_full, dt_und = bounds["power"]["dt_max_s"], bounds["power_undamped"]["dt_max_s"]
    dt_ray, dt_dash = (
        bounds["power_rayleigh_only"]["dt_max_s"],
        bounds["power_dashpots_only"]["dt_max_s"],
    )
    out["stable_time_step_limited_by"] = {
        "reduction_by_rayleigh": dt_ray / dt_und,
        "reduction_by_dashpots": dt_dash / dt_und,
        "reduction_by_both": dt_full / dt_und,
        "limiting": "Rayleigh (beta K)" if dt_ray < dt_dash else "dashpots",
    }
    dt = 0.9 * dt_full
    out["dt_used_s"] = dt

    # --- K u alone and full Zhai steps, interleaved --------------------------------------
    rng = np.random.default_rng(0)
    u, v = 1e-4 * rng.standard_normal((2, n))
    ref = K_ref @ u
    buf = np.empty(n)
    par = kernels.ParallelCsrOperator(K_csr)
    errors = {}
    for th in thread_counts:
        kernels.set_num_threads(th)
        errors[f"kernel_{th}t"] = float(np.linalg.norm(op.apply(u) - ref) / np.linalg.norm(ref))
        errors[f"numba_csr_{th}t"] = float(np.linalg.norm(par.apply(u) - ref) / np.linalg.norm(ref))
    out[f"check_Ku_vs_{ref_name}_csr_rel"] = errors

    ku_variants: dict[str, tuple[int, Callable[[], Any]]] = {
        f"Ku_{ref_name}_csr_scipy": (1, lambda: K_ref @ u)
    }
    for th in thread_counts:
        ku_variants[f"Ku_parallel_csr_{th}t"] = (th, lambda: par.apply(u, buf))
        ku_variants[f"Ku_kernel_{th}t"] = (th, lambda: op.apply(u, buf))
        ku_variants[f"Ku_plus_betaKv_kernel_{th}t"] = (
            th,
            lambda: op.apply_combined(u, v, beta, buf),
        )
    traffic = step_bytes(mesh.n_cells, n)
    out["bytes_per_pass"] = traffic
    (ta, tb, tc), ts = _triads(traffic["Ku"])
    (sa, sb, sc), ss = _triads(traffic["zhai_step"])
    ku_variants["triad_Ku_bytes_numpy"] = (1, lambda: _triad_numpy(ta, tb, tc, ts))
    for th in thread_counts:
        ku_variants[f"triad_Ku_bytes_numba_{th}t"] = (th, lambda: _triad_numba(ta, tb, tc, ts))
    with _OtherLoad() as load:
        timings.update(_interleaved(ku_variants, rounds=args.rounds, per_round=4))
    out["other_processes_cpu_during_Ku_timing"] = load.result

    force = _surface_force(mesh)
    ref_op = CsrOperator(K_ref)
    integrators: dict[str, tuple[int, Zhai]] = {
        f"zhai_step_{ref_name}_csr_numpy": (
            1,
            Zhai(
                mass,
                ref_op,
                RayleighDamping(ref_op, beta, diagonal=diag, extra=extra),
                dt,
                fused=False,
            ),
        )
    }
    for th in thread_counts:
        integrators[f"zhai_step_parallel_csr_fused_{th}t"] = (
            th,
            Zhai(mass, par, RayleighDamping(par, beta, diagonal=diag, extra=extra), dt, fused=True),
        )
    for th in thread_counts:
        integrators[f"zhai_step_kernel_{th}t"] = (th, Zhai(mass, op, damping_k, dt, fused=True))
    states = {k: z.init() for k, (_, z) in integrators.items()}

    def stepper(key: str, z: Zhai) -> Callable[[], None]:
        def f() -> None:
            states[key] = z.step(states[key], force)

        return f

    step_variants = {k: (th, stepper(k, z)) for k, (th, z) in integrators.items()}
    step_variants["triad_step_bytes_numpy"] = (1, lambda: _triad_numpy(sa, sb, sc, ss))
    for th in thread_counts:
        step_variants[f"triad_step_bytes_numba_{th}t"] = (
            th,
            lambda: _triad_numba(sa, sb, sc, ss),
        )
    with _OtherLoad() as load:
        timings.update(_interleaved(step_variants, rounds=args.rounds, per_round=args.steps))
    out["other_processes_cpu_during_step_timing"] = load.result
    for k, st in states.items():
        timings[k]["steps_total"] = st.step
        timings[k]["final_max_abs_u_m"] = float(np.abs(st.u).max())
    ref_u = states[f"zhai_step_{ref_name}_csr_numpy"].u
    out[f"check_final_u_kernel_vs_{ref_name}_csr_max_rel"] = float(
        np.abs(states[f"zhai_step_kernel_{thread_counts[-1]}t"].u - ref_u).max()
        / np.abs(ref_u).max()
    )
    out["memory_floor"] = _memory_floor(args, timings, traffic, thread_counts)
    kernels.set_num_threads(threads_before)

    # --- ratios and targets ----------------------------------------------------------------
    top = thread_counts[-1]
    med = {k: t["median_ms"] for k, t in timings.items() if isinstance(t, dict)}
    step_k = med[f"zhai_step_kernel_{top}t"]
    ratios = {
        "Ku_scipy_csr_over_kernel": med[f"Ku_{ref_name}_csr_scipy"] / med[f"Ku_kernel_{top}t"],
        "Ku_parallel_csr_over_kernel": med[f"Ku_parallel_csr_{top}t"] / med[f"Ku_kernel_{top}t"],
        "step_scipy_csr_numpy_over_kernel": med[f"zhai_step_{ref_name}_csr_numpy"] / step_k,
        "step_parallel_csr_over_kernel": med[f"zhai_step_parallel_csr_fused_{top}t"] / step_k,
        "step_kernel_1t_over_2t": med["zhai_step_kernel_1t"] / step_k,
    }
    if "skfem_total_s" in timings:
        ratios["assembly_skfem_over_fetrack_total"] = (
            timings["skfem_total_s"] / timings["fetrack_assembly_total_s"]
        )
    out["ratios"] = ratios
    # the step target is judged on the faster thread count of this run (on a loaded 2-core
    # machine 2 threads can lose to 1: a colour barrier waits for a descheduled thread)
    best_th = min(thread_counts, key=lambda th: med[f"zhai_step_kernel_{th}t"])
    step_best = med[f"zhai_step_kernel_{best_th}t"]
    out["memory"]["peak_rss_MB_full_run"] = _rss_mb()
    sub = out.get("fetrack_only_subprocess")
    peak_gb = sub["kernel_path_peak_MB"] / 1024.0 if sub else None
    out["targets"] = {
        "assembly_s": {
            "target": TARGETS["assembly_s"],
            "value": timings["fetrack_assembly_total_s"],
            "met": timings["fetrack_assembly_total_s"] <= TARGETS["assembly_s"],
        },
        "zhai_step_ms": {
            "target": TARGETS["zhai_step_ms"],
            "value": step_best,
            "threads": best_th,
            "met": step_best <= TARGETS["zhai_step_ms"],
        },
        "peak_memory_GB": {
            "target": TARGETS["peak_memory_GB"],
            "value": peak_gb,
            "met": None if peak_gb is None else peak_gb <= TARGETS["peak_memory_GB"],
        },
    }
    out["timings"] = timings
    out["machine"]["load_average_end"] = os.getloadavg()
    out["machine"]["numba_threading_layer"] = kernels.threading_layer()
    out["machine"]["blas"] = _blas_info()
    out["machine"]["env"] = {
        k: os.environ.get(k)
        for k in ("OMP_WAIT_POLICY", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=2))
    _print_table(out)
    return out


def _print_table(out: dict[str, Any]) -> None:
    t = out["timings"]
    m = out["model"]
    print(
        f"\n{m['mesh']}: {m['cells']} cells, {m['nodes']} nodes, {m['dofs']} DOFs, "
        f"{m['unique_element_matrices']} distinct element matrices"
    )
    print(
        f"load average start {out['machine']['load_average_start']}, "
        f"end {out['machine']['load_average_end']}"
    )
    rows = []
    for key, label in (
        ("mesh_s", "mesh generation"),
        ("dashpots_s", "dashpots"),
        ("element_matrices_unique_s", "element matrices (unique path)"),
        ("csr_assembly_numba_first_s", "CSR assembly, numba (first call)"),
        ("csr_assembly_numba_s", "CSR assembly, numba"),
        ("kernel_operator_setup_s", "kernel operator set-up"),
        ("fetrack_assembly_total_s", "fetrack assembly total"),
        ("csr_assembly_scipy_coo_s", "CSR assembly, scipy COO->CSR"),
        ("skfem_mesh_basis_s", "scikit-fem mesh + basis"),
        ("skfem_assemble_s", "scikit-fem global assembly"),
        ("skfem_total_s", "scikit-fem total"),
    ):
        if key in t:
            rows.append((label, f"{t[key]:.3f} s"))
    mem = out["memory"]
    rows += [
        ("CSR matrix", f"{mem['csr_MB']:.0f} MB ({mem['csr_nnz']} nnz)"),
        ("matrix-free operator", f"{mem['kernel_operator_MB']:.1f} MB"),
        ("peak RSS full run", f"{mem['peak_rss_MB_full_run']:.0f} MB"),
    ]
    sub = out.get("fetrack_only_subprocess")
    if sub:
        rows.append(
            (
                "peak RSS fetrack kernel path (subprocess)",
                f"{sub['kernel_path_peak_MB']:.0f} MB (+ CSR path "
                f"{sub['with_csr_path_peak_MB']:.0f} MB, children "
                f"{sub['ru_maxrss_children_MB']:.0f} MB)",
            )
        )
    for key, val in t.items():
        if isinstance(val, dict) and "median_ms" in val:
            rows.append(
                (
                    key,
                    f"{val['median_ms']:.2f} ms (min {val['min_ms']:.2f}, CPU "
                    f"{val['cpu_median_ms']:.2f}, {val['samples']} samples)",
                )
            )
    for meth, b in out["stable_time_step"].items():
        rows.append(
            (
                f"dt_max {meth}",
                f"{b['dt_max_s']:.4g} s (ω={b['omega_max_rad_s']:.4g}, "
                f"ξ={b['xi']:.3f}, {b['iterations']} it)",
            )
        )
    for k, r in out["ratios"].items():
        rows.append((k, f"{r:.2f}x"))
    fl = out["memory_floor"]
    for label in ("Ku", "zhai_step"):
        f = fl[label]
        bws = ", ".join(f"{v}: {b['GB_per_s']:.1f} GB/s" for v, b in f["triads"].items())
        over = ", ".join(f"{th} {r:.2f}x" for th, r in f["kernel_over_floor"].items())
        rows.append((f"{label} bytes / triad", f"{f['bytes'] / 1e6:.1f} MB; {bws}"))
        rows.append((f"{label} kernel / floor ({f['floor_ms']:.2f} ms)", over))
        rows.append(
            (
                f"{label} kernel / floor, 1 thread, CPU time",
                f"{f['kernel_over_floor_cpu_1t']:.2f}x (triad {f['floor_cpu_1t_ms']:.2f} ms CPU, "
                f"{f['triad_cpu_1t_GB_per_s']:.1f} GB/s)",
            )
        )
    dram = fl["dram_triad"]
    rows.append(
        (
            f"triad {dram['bytes'] / 1e6:.0f} MB (main memory)",
            ", ".join(
                f"{k}: {v['GB_per_s']:.1f} GB/s" for k, v in dram.items() if isinstance(v, dict)
            ),
        )
    )
    for k, tg in out["targets"].items():
        rows.append((f"target {k}", f"{tg['value']} vs {tg['target']}: met={tg['met']}"))
    rows.append(
        (
            "other processes' CPU during timing",
            f"K u: {out['other_processes_cpu_during_Ku_timing']:.2f} cores, "
            f"steps: {out['other_processes_cpu_during_step_timing']:.2f} cores",
        )
    )
    w = max(len(r[0]) for r in rows)
    for k, val in rows:
        print(f"  {k:<{w}}  {val}")


if __name__ == "__main__":
    main()
