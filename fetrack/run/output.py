"""What a dynamic run writes while it runs: VTK frames, the peak state, checkpoints.

**ParaView time series.** Every ``output.vtk.every`` seconds of simulated time (the step nearest
each multiple, and t = 0) a frame is written in two pieces, ``frames/solid_NNNNN.vtu`` (the 3D
substructure: hexahedra, cell data ``material`` and one ``material:<name>`` flag per material, and
``mc_utilisation`` when a material gives ``cohesion`` and ``friction_angle``: the Mohr–Coulomb
utilisation of the linear stress at each cell's centroid, ``NaN`` in cells without a strength; with
``model = "mohr_coulomb"`` cells also ``equivalent_plastic_strain``, the largest accumulated ``ε̄p``
of each cell's Gauss points, and ``yielded``, 1 where it is > 0) and ``frames/beams_NNNNN.vtu``
(rails, auxiliary rails, sleepers and slab grids as VTK lines, cell data ``group`` and one
``group:<name>`` flag per beam group), with the point data ``displacement`` (m), ``velocity`` (m/s)
and/or ``acceleration`` (m/s²), three components each. ``model.pvd`` lists them as parts 0 (solid)
and 1 (beams) of each time step — ParaView and :func:`pyvista.read` open it as a time series of
two-block multiblock data (one block in a run without substructure). Two pieces rather than one grid
of mixed cells because the solid and the beams have different nodes (the sleeper above the soil node
is a separate node) and different cell data; as parts of one collection they stay one series. The
``.vtu`` files go through meshio (:func:`fetrack.mesh.io.write_cells_vtu`, compressed binary); the
collection is a few lines of XML written here. Each file is written atomically and ``model.pvd`` is
rewritten after each frame, so an interrupted run leaves a valid, shorter series.

**Peak state.** :class:`PeakTracker` follows the minimum of the vertical displacement over all
rail nodes (main and auxiliary rails), measured like the envelopes from the self-weight state
(traffic-induced, :mod:`fetrack.run.traffic`), and keeps a copy of the displacements (track and
soil, as solved) of the step where it occurred; at the end
:func:`fetrack.run.picture.render_deformed` draws them into ``deformed.png`` (in a child process,
so that a broken OpenGL stack cannot take the run down).

**Checkpoints.** :class:`RunRecorder` writes ``checkpoint.npz`` (:mod:`fetrack.run.checkpoint`)
every ``output.checkpoint_every`` seconds of wall time and when the run is interrupted (Ctrl-C);
it holds the integrator state of the last completed step, the records of the loop (times,
probes, envelopes, contact events) and the frame and peak bookkeeping. ``fetrack run --resume``
continues from it; the result equals the uninterrupted run. A completed run removes it; a
failed run keeps the last periodic one.

The dynamic driver (:func:`fetrack.run.dynamic.run_system`) calls :meth:`RunRecorder.start`,
:meth:`RunRecorder.step` and :meth:`RunRecorder.finish`, and reads the fields of a state through
the system's :data:`Snapshot` function.
"""

from __future__ import annotations

import time as _time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import NDArray

from fetrack.case.loads import VtkField, VtkOutput
from fetrack.elements.dofs import Dof
from fetrack.fileio import atomic_write_text
from fetrack.model.model import Model
from fetrack.run.checkpoint import (
    CHECKPOINT_NAME,
    capture,
    case_hash,
    context_differences,
    load_checkpoint,
    restore,
    save_checkpoint,
)
from fetrack.run.result import RunStatus
from fetrack.run.timeloop import LoopOutcome

__all__ = [
    "FrameWriter",
    "ModelGeometry",
    "PeakTracker",
    "RunOutputs",
    "RunRecorder",
    "Snapshot",
    "StateFields",
    "newmark_fields",
    "track_fields",
    "track_soil_fields",
]

FloatArray = NDArray[np.float64]

SERIES_NAME = "model.pvd"
FRAMES_DIR = "frames"
PICTURE_NAME = "deformed.png"

_POINT_NAMES = {VtkField.U: "displacement", VtkField.V: "velocity", VtkField.A: "acceleration"}


@dataclass(frozen=True)
class StateFields:
    """The nodal vectors of one state (references, not copies).

    ``track_*`` ``(n_t,)`` on the reduced track DOFs (m, m/s, m/s²); ``soil_*`` ``(n_s,)`` on
    the solid DOFs ``3·node + c``, or ``None`` without a substructure.
    """

    time: float
    track_u: FloatArray
    track_v: FloatArray
    track_a: FloatArray
    soil_u: FloatArray | None = None
    soil_v: FloatArray | None = None
    soil_a: FloatArray | None = None
    #: extra solid cell data of the state (name -> ``(m,)``), e.g. the plastic state of
    #: Mohr–Coulomb cells, computed only when a frame is written; it overrides a computed
    #: entry of the same name
    cells: Callable[[], Mapping[str, NDArray[Any]]] | None = None

    def track(self, field: VtkField) -> FloatArray:
        """The track vector of ``field``."""
        return {VtkField.U: self.track_u, VtkField.V: self.track_v, VtkField.A: self.track_a}[field]

    def soil(self, field: VtkField) -> FloatArray | None:
        """The soil vector of ``field`` (``None`` without a substructure)."""
        return {VtkField.U: self.soil_u, VtkField.V: self.soil_v, VtkField.A: self.soil_a}[field]


Snapshot = Callable[[Any], StateFields]
"""Reads the :class:`StateFields` of an integrator state."""


def newmark_fields(state: Any) -> StateFields:
    """Fields of a :class:`~fetrack.integrators.newmark.NewmarkState` (track-only run)."""
    return StateFields(state.time, state.displacement, state.velocity, state.acceleration)


def track_fields(state: Any) -> StateFields:
    """Fields of a state with a ``track`` Newmark part (vehicle–track run)."""
    tr = state.track
    return StateFields(state.time, tr.displacement, tr.velocity, tr.acceleration)


def track_soil_fields(state: Any) -> StateFields:
    """Fields of a :class:`~fetrack.integrators.mixed_soil.TrackSoilState` (track + soil)."""
    tr, so = state.track, state.soil
    return StateFields(state.time, tr.displacement, tr.velocity, tr.acceleration, so.u, so.v, so.a)


@dataclass(frozen=True)
class RunOutputs:
    """What a run writes besides its result, and where (built by ``fetrack run``).

    Parameters
    ----------
    directory
        The run folder.
    vtk
        Frame interval and fields, or ``None`` for no VTK series.
    picture
        Render ``deformed.png`` at the end.
    checkpoint_every
        Wall-clock seconds between checkpoints (a checkpoint is also written on Ctrl-C).
    resume
        Continue from ``directory/checkpoint.npz``.
    """

    directory: Path
    vtk: VtkOutput | None = None
    picture: bool = True
    checkpoint_every: float = 300.0
    resume: bool = False

    @classmethod
    def from_case(
        cls, case: Any, directory: str | Path, *, resume: bool = False, pictures: bool = True
    ) -> RunOutputs:
        """The outputs ``case.output`` asks for in ``directory`` (``pictures=False``: no PNG)."""
        out = case.output
        return cls(
            Path(directory),
            vtk=out.vtk,
            picture=bool(out.picture and pictures),
            checkpoint_every=float(out.checkpoint_every),
            resume=resume,
        )

    @property
    def checkpoint_path(self) -> Path:
        """``directory/checkpoint.npz``."""
        return self.directory / CHECKPOINT_NAME


class ModelGeometry:
    """The undeformed model as VTK cells and the maps from state vectors to nodal vectors.

    Attributes
    ----------
    beam_points
        ``(n_b, 3)`` track node coordinates, m.
    beam_lines
        ``(m_b, 2)`` beam elements (node indices).
    beam_group
        ``(m_b,)`` index of each element's group in ``group_names``.
    group_names
        Beam group names (``rail:left``, ``sleepers:<segment>``, ``slab:…``).
    solid
        The solid mesh (:class:`~fetrack.mesh.solid.SolidMesh`) or ``None``.
    """

    def __init__(self, model: Model) -> None:
        mesh = model.mesh
        assert mesh is not None
        self.beam_points = np.asarray(mesh.nodes, dtype=np.float64)
        lines = [np.asarray(g.connectivity, dtype=np.int64) for g in mesh.beams]
        self.beam_lines = np.concatenate(lines) if lines else np.zeros((0, 2), np.int64)
        self.beam_group = np.concatenate(
            [np.full(c.shape[0], i, np.int32) for i, c in enumerate(lines)]
            or [np.zeros(0, np.int32)]
        ).astype(np.int32)
        self.group_names = tuple(g.name for g in mesh.beams)
        nodes = np.arange(mesh.n_nodes)
        # (n_b, 3) reduced DOF of ux, uy, uz at each node; −1 where removed (held: zero)
        self._dofs = np.column_stack([model.node_dof(nodes, c) for c in (Dof.UX, Dof.UY, Dof.UZ)])
        self.solid = model.coupled.soil_mesh.mesh if model.coupled is not None else None
        self.solid_materials: dict[str, Any] = {}
        self.strength: tuple[FloatArray, FloatArray] | None = None
        if self.solid is not None:
            from fetrack.model.substructure import cell_strength

            self.solid_materials = {n: model.case.material(n) for n in self.solid.materials}
            self.strength = cell_strength(self.solid, self.solid_materials)

    def beam_vectors(self, vec: FloatArray) -> FloatArray:
        """``(n_b, 3)`` nodal translations from a reduced track vector ``(n_t,)``."""
        d = self._dofs
        return np.where(d >= 0, np.asarray(vec)[np.maximum(d, 0)], 0.0)

    def solid_vectors(self, vec: FloatArray) -> FloatArray:
        """``(n_s_nodes, 3)`` from a solid DOF vector ``(3 n_s_nodes,)``."""
        return np.asarray(vec, dtype=np.float64).reshape(-1, 3)

    @property
    def size(self) -> float:
        """Largest extent of the model's bounding box, m."""
        pts = (
            self.beam_points
            if self.solid is None
            else np.vstack([self.beam_points, self.solid.nodes])
        )
        return float(np.max(np.ptp(pts, axis=0))) if pts.size else 1.0


class FrameWriter:
    """Writes the VTK frames and the ``model.pvd`` collection (see the module docstring).

    Parameters
    ----------
    geometry
        The model's cells.
    directory
        Run folder; frames go to ``directory/frames``.
    vtk
        Interval (s) and fields.
    dt
        Time step of the run, s (frame ``k`` is written at step ``round(k · every / dt)``).
    """

    def __init__(self, geometry: ModelGeometry, directory: Path, vtk: VtkOutput, dt: float) -> None:
        self.geometry = geometry
        self.directory = Path(directory)
        self.fields = tuple(vtk.fields)
        self.every = float(vtk.every)
        self.dt = float(dt)
        self.next_frame = 0
        self.frames: list[tuple[float, list[str]]] = []  # (time, files relative to directory)
        g = geometry
        self._beam_cells = {
            "group": [g.beam_group],
            **{
                f"group:{name}": [(g.beam_group == i).astype(np.uint8)]
                for i, name in enumerate(g.group_names)
            },
        }
        if g.solid is not None:
            s = g.solid
            self._solid_cells = {
                "material": [s.cell_material.astype(np.int32)],
                **{
                    f"material:{name}": [(s.cell_material == i).astype(np.uint8)]
                    for i, name in enumerate(s.materials)
                },
            }

    def _step_of(self, k: int) -> int:
        return round(k * self.every / self.dt)

    def due(self, step: int) -> bool:
        """Whether step ``step`` gets a frame."""
        return step >= self._step_of(self.next_frame)

    def write(self, step: int, fields: StateFields) -> None:
        """Write the frame of ``step`` and rewrite ``model.pvd``."""
        from fetrack.mesh.io import write_cells_vtu

        k = self.next_frame
        g = self.geometry
        files: list[str] = []
        if g.solid is not None and fields.soil_u is not None:
            name = f"{FRAMES_DIR}/solid_{k:05d}.vtu"
            cell_data = self._solid_cells
            if g.strength is not None:
                from fetrack.model.substructure import cell_utilisation

                util = cell_utilisation(g.solid, g.solid_materials, fields.soil_u, g.strength)
                cell_data = {**cell_data, "mc_utilisation": [util]}
            if fields.cells is not None:
                cell_data = {**cell_data, **{k: [v] for k, v in fields.cells().items()}}
            write_cells_vtu(
                self.directory / name,
                g.solid.nodes,
                [("hexahedron", g.solid.cells)],
                {_POINT_NAMES[f]: g.solid_vectors(fields.soil(f)) for f in self.fields},  # type: ignore[arg-type]
                cell_data,
            )
            files.append(name)
        name = f"{FRAMES_DIR}/beams_{k:05d}.vtu"
        write_cells_vtu(
            self.directory / name,
            g.beam_points,
            [("line", g.beam_lines)],
            {_POINT_NAMES[f]: g.beam_vectors(fields.track(f)) for f in self.fields},
            self._beam_cells,
        )
        files.append(name)
        self.frames.append((float(fields.time), files))
        while self._step_of(self.next_frame) <= step:
            self.next_frame += 1
        self.write_collection()

    def write_collection(self) -> Path:
        """(Re)write ``model.pvd`` listing the frames written so far, atomically."""
        parts: tuple[str, ...] = ()
        if self.frames:
            parts = ("solid", "beams") if len(self.frames[0][1]) == 2 else ("beams",)
        rows = []
        for t, files in self.frames:
            for part, (label, name) in enumerate(zip(parts, files, strict=True)):
                rows.append(
                    f'    <DataSet timestep="{t!r}" group="" part="{part}" '
                    f"name={quoteattr(label)} file={quoteattr(name)}/>"
                )
        text = (
            '<?xml version="1.0"?>\n'
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n" + "".join(r + "\n" for r in rows) + "  </Collection>\n</VTKFile>\n"
        )
        path = self.directory / SERIES_NAME
        atomic_write_text(path, text)
        return path

    def state(self) -> dict[str, Any]:
        """Bookkeeping saved in a checkpoint."""
        return {"next_frame": self.next_frame, "frames": [(t, list(f)) for t, f in self.frames]}

    def load_state(self, state: Mapping[str, Any]) -> None:
        """Continue after the frames of a checkpoint (frames written later are overwritten)."""
        self.next_frame = int(state["next_frame"])
        self.frames = [(float(t), list(f)) for t, f in state["frames"]]
        if self.frames:
            self.write_collection()


class PeakTracker:
    """The step of the most downward rail displacement and a copy of its displacements.

    The minimum of ``uz`` over the nodes of every rail (main and auxiliary), measured from
    ``reference`` (the track's self-weight state ``(n_t,)``, as the envelopes; ``None``: from
    the geometry), is compared at each step; the displacements of the step holding the lowest
    value so far are copied as solved.
    """

    def __init__(self, model: Model, reference: FloatArray | None = None) -> None:
        assert model.mesh is not None
        nodes, xs, names = [], [], []
        for name, line in model.mesh.rails.items():
            nodes.append(line.nodes)
            xs.append(line.x)
            names += [name] * line.nodes.size
        all_nodes = np.concatenate(nodes)
        dofs = model.node_dof(all_nodes, Dof.UZ)
        keep = dofs >= 0
        self._dofs = dofs[keep]
        self._x = np.concatenate(xs)[keep]
        self._rail = [n for n, k in zip(names, keep, strict=True) if k]
        self._zero = np.zeros(self._dofs.size) if reference is None else reference[self._dofs]
        self.value = np.inf
        self.step = -1
        self.time = 0.0
        self.x = 0.0
        self.rail = ""
        self.track_u: FloatArray | None = None
        self.soil_u: FloatArray | None = None

    def update(self, step: int, fields: StateFields) -> None:
        """Compare the state of ``step``; keep a copy if it is the new minimum."""
        if self._dofs.size == 0:
            return
        uz = fields.track_u[self._dofs] - self._zero
        j = int(np.argmin(uz))
        if uz[j] < self.value:
            self.value, self.step, self.time = float(uz[j]), int(step), float(fields.time)
            self.x, self.rail = float(self._x[j]), self._rail[j]
            self.track_u = np.array(fields.track_u)
            self.soil_u = None if fields.soil_u is None else np.array(fields.soil_u)

    def state(self) -> dict[str, Any]:
        """Bookkeeping saved in a checkpoint."""
        keys = ("value", "step", "time", "x", "rail", "track_u", "soil_u")
        return {k: getattr(self, k) for k in keys}

    def load_state(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state`."""
        for k, v in state.items():
            setattr(self, k, v)

    def summary(self) -> dict[str, Any]:
        """The peak for ``summary.json``."""
        if self.step < 0:
            return {}
        return {
            "uz_m": self.value,
            "time_s": self.time,
            "step": self.step,
            "x_m": self.x,
            "rail": self.rail,
        }


class RunRecorder:
    """Frames, peak state and checkpoints of one dynamic run loop.

    Parameters
    ----------
    model
        The model.
    outputs
        What to write, where.
    n_steps, dt
        The run's time grid (steps, s).
    snapshot
        Reads the fields of a state.
    kind
        Name of the run loop (a checkpoint is only resumed by the same loop).
    reference
        ``(n_t,)`` the track's self-weight state, from which the peak is measured (``None``:
        from the geometry).

    The loop passes its *records* to :meth:`start`, :meth:`step` and :meth:`finish`: a dict of
    row arrays (one row per step, ``(n_steps + 1, …)``: times, probe values) and of mutable
    objects holding running state (envelope trackers, contact monitors, event lists; ``None``
    entries are skipped). Checkpoints save the rows ``0 … step`` and the objects' state.
    """

    def __init__(
        self,
        model: Model,
        outputs: RunOutputs,
        n_steps: int,
        dt: float,
        snapshot: Snapshot,
        kind: str,
        reference: FloatArray | None = None,
    ) -> None:
        self.model = model
        self.outputs = outputs
        self.snapshot = snapshot
        self.n_steps, self.dt, self.kind = int(n_steps), float(dt), kind
        self.geometry = ModelGeometry(model)
        self.frames = (
            FrameWriter(self.geometry, outputs.directory, outputs.vtk, dt)
            if outputs.vtk is not None
            else None
        )
        self.peak = PeakTracker(model, reference)
        self._last_checkpoint = _time.perf_counter()
        self.resumed_from = 0
        self.resume_warning = ""
        self._meta = {
            "case_hash": case_hash(model.case),
            "kind": kind,
            "n_steps": self.n_steps,
            "dt": self.dt,
        }

    def _observe(self, step: int, state: Any) -> None:
        fields = self.snapshot(state)
        self.peak.update(step, fields)
        if self.frames is not None and self.frames.due(step):
            self.frames.write(step, fields)

    def start(self, state: Any, records: dict[str, Any]) -> tuple[Any, int]:
        """Record the initial state, or (resume) restore the checkpoint into ``records``.

        Returns
        -------
        state, first
            The state to continue from and the number of steps already done.
        """
        if not self.outputs.resume:
            self._observe(0, state)
            return state, 0
        ck = load_checkpoint(self.outputs.checkpoint_path, self._meta)
        k = ck.step
        sec = ck.sections
        for name, obj in records.items():
            if obj is None:
                continue
            saved = sec["records"][name]
            if isinstance(obj, np.ndarray):
                obj[: k + 1] = saved
            else:
                restore(obj, saved)
        self.peak.load_state(sec["peak"])
        if self.frames is not None and "frames" in sec:
            self.frames.load_state(sec["frames"])
        self.resumed_from = k
        changed = context_differences(ck.meta.get("context"))
        if changed:
            self.resume_warning = (
                "resumed with other libraries or thread settings than the checkpoint was "
                f"written with ({'; '.join(changed)}): the results can differ from an "
                "uninterrupted run in the last bits"
            )
        return sec["state"], k

    def _save(self, step: int, state: Any, records: dict[str, Any]) -> None:
        saved = {
            name: (obj[: step + 1] if isinstance(obj, np.ndarray) else capture(obj))
            for name, obj in records.items()
            if obj is not None
        }
        sections: dict[str, Any] = {"state": state, "records": saved, "peak": self.peak.state()}
        if self.frames is not None:
            sections["frames"] = self.frames.state()
        save_checkpoint(self.outputs.checkpoint_path, {**self._meta, "step": step}, sections)
        self._last_checkpoint = _time.perf_counter()

    def step(self, step: int, state: Any, records: dict[str, Any]) -> None:
        """After step ``step`` was recorded: frame, peak, periodic checkpoint."""
        self._observe(step, state)
        every = self.outputs.checkpoint_every
        if step < self.n_steps and _time.perf_counter() - self._last_checkpoint >= every:
            self._save(step, state, records)

    def finish(self, outcome: LoopOutcome, state: Any, records: dict[str, Any]) -> dict[str, Any]:
        """End of the loop: checkpoint (interrupted) or remove it (completed), the picture.

        ``state`` is the state of the last completed step. Returns entries for the result's
        ``info`` (``summary.json``).
        """
        info: dict[str, Any] = {}
        ck = self.outputs.checkpoint_path
        if outcome.status is RunStatus.INTERRUPTED:
            self._save(outcome.steps_done, state, records)
            info["checkpoint"] = ck.name
        elif outcome.status is RunStatus.COMPLETED:
            ck.unlink(missing_ok=True)
        elif ck.exists():
            info["checkpoint"] = ck.name
        if self.resumed_from:
            info["resumed_from_step"] = self.resumed_from
        if self.resume_warning:
            info["resume_warning"] = self.resume_warning
        if self.frames is not None:
            info["vtk"] = {
                "series": SERIES_NAME,
                "frames": len(self.frames.frames),
                "every_s": self.frames.every,
                "fields": [f.value for f in self.frames.fields],
            }
        peak = self.peak.summary()
        if peak:
            info["peak_rail_uz"] = peak
        if self.outputs.picture and self.peak.track_u is not None:
            info.update(self.picture())
        return info

    def picture(self) -> dict[str, Any]:
        """Render ``deformed.png``; on failure a ``picture_warning`` instead (never raises)."""
        from fetrack.run.picture import PictureError, render_deformed_isolated

        g, p = self.geometry, self.peak
        assert p.track_u is not None
        solid = None
        if g.solid is not None and p.soil_u is not None:
            solid = (g.solid.nodes, g.solid.cells, g.solid_vectors(p.soil_u))
        try:
            path = render_deformed_isolated(
                self.outputs.directory / PICTURE_NAME,
                beams=(g.beam_points, g.beam_lines, g.beam_vectors(p.track_u)),
                solid=solid,
                title=f"{self.model.case.name}: t = {p.time:.4g} s, min rail uz = "
                f"{1e3 * p.value:.3g} mm (traffic-induced)",
            )
        except PictureError as err:
            warnings.warn(f"deformed.png not written: {err}", stacklevel=2)
            return {"picture_warning": f"deformed.png not written: {err}"}
        return {"picture": path.name}


def start_recorder(
    model: Model,
    outputs: RunOutputs | None,
    grid: Any,
    snapshot: Snapshot,
    kind: str,
    state: Any,
    records: dict[str, Any],
    reference: FloatArray | None = None,
) -> tuple[RunRecorder | None, list[Any], int]:
    """Hook a run loop up to its outputs.

    Parameters
    ----------
    model, outputs, snapshot, kind
        As for :class:`RunRecorder`; ``outputs = None``: nothing is written.
    grid
        The time grid (``n_steps``, ``dt``).
    state
        The initial state.
    records
        The loop's records (see :class:`RunRecorder`).
    reference
        The track's self-weight state (see :class:`RunRecorder`).

    Returns
    -------
    recorder, current, first
        The recorder (``None`` without ``outputs``), a one-element list holding the state to
        continue from (the checkpoint's when resuming; its records are restored in place) and
        the number of steps already done.
    """
    if outputs is None:
        return None, [state], 0
    recorder = RunRecorder(model, outputs, grid.n_steps, grid.dt, snapshot, kind, reference)
    state, first = recorder.start(state, records)
    return recorder, [state], first
