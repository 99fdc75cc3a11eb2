"""Command line: ``fetrack check CASE`` and ``fetrack run CASE --out DIR``.

Input errors print one message naming the field and exit with status 2 (no traceback);
unfinished capabilities exit with status 3; a run that stopped early (Ctrl-C, NaN) exits 4
after writing what it computed; a solver error exits 5; a run that completed but whose results
leave physical bounds (status ``suspect``, :mod:`fetrack.run.plausibility`) exits 6 after writing
them, so that scripts do not take absurd numbers for results.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from fetrack import __version__
from fetrack.errors import CaseError, SolverError

if TYPE_CHECKING:  # the commands import the solver lazily, when they run
    from fetrack.case import Case
    from fetrack.cli.console import Stages
    from fetrack.model.model import Model
    from fetrack.run.output import RunOutputs
    from fetrack.run.result import Result

EXIT_INPUT, EXIT_NOT_IMPLEMENTED, EXIT_INCOMPLETE, EXIT_SOLVER, EXIT_SUSPECT = 2, 3, 4, 5, 6


def _line_buffered() -> None:
    """Print each line as soon as it is known, also into a pipe or a log file."""
    reconfigure = getattr(sys.stdout, "reconfigure", None)
    if reconfigure is not None:
        reconfigure(line_buffering=True)


def _read(path: str, quick: bool = False) -> Case:
    """The case (its quick variant with ``quick``), with the checks of the case itself
    (schema and cross references) and of the files it names."""
    from fetrack.case import Case

    case = Case.from_toml(path)
    if quick:
        from fetrack.study.variants import quick_case

        case = quick_case(case)
    return case


def _build(case: Case) -> Model:
    """The model of a case, with what only the built model can tell (probe and envelope
    readers), before any analysis."""
    from fetrack.model.model import build_model
    from fetrack.run.preflight import check_model

    model = build_model(case)
    check_model(model)
    return model


def _output_folder(args: argparse.Namespace, case: Case) -> tuple[Path, str]:
    """The results folder of ``run`` and the field it comes from (for messages)."""
    given = getattr(args, "out", None)
    if given:
        return Path(given), "--out"
    if case.output.directory:
        return Path(case.output.directory), "output.directory"
    return Path("runs") / case.name, "output.directory (default runs/NAME)"


def _refuse_output_folder(out: Path, field: str, problem: str | None) -> None:
    if problem is not None:
        raise CaseError(
            f"{field} = '{out}': results cannot be written there ({problem}); give a "
            "writable folder"
        )


def cmd_check(args: argparse.Namespace) -> int:
    """Validate a case; report its size, time step, memory and wall time before a run."""
    import time

    from fetrack.fileio import output_folder_problem
    from fetrack.run.estimate import estimate_run, format_estimate, stability_lines

    _line_buffered()
    case = _read(args.case, args.quick)
    out, field = _output_folder(args, case)
    _refuse_output_folder(out, field, output_folder_problem(out))
    print(f"case            {case.name}  ({args.case})")
    print(f"analysis        {case.analysis.type.value}")
    clock = time.perf_counter()
    model = _build(case)
    build_s = time.perf_counter() - clock
    print(f"build           {build_s:.1f} s")
    if model.soil is not None:
        _check_soil(model)
    else:
        _check_track(model)
    if model.coupled is not None:
        _check_coupled(model)
    if case.vehicle is not None:
        from fetrack.case.placement import format_wheel_table

        print(format_wheel_table(case))
    if case.alignment:
        from fetrack.case.alignment import curve_report

        speed = case.vehicle.speed if case.vehicle is not None else None
        for line in curve_report(case.alignment, speed):
            print(line)
    estimate = estimate_run(model, build_s, exact_step=args.exact_step)
    for line in stability_lines(model, estimate.steps) + format_estimate(estimate):
        print(line)
    return 0


def _check_coupled(model: Model) -> None:
    cm, sub = model.coupled, model.case.substructure
    assert cm is not None and sub is not None  # cmd_check: a track on a substructure
    mesh = cm.soil_mesh.mesh
    print(
        f"substructure    {mesh.n_cells} hexahedra, {cm.n_soil} solid DOFs, "
        f"{cm.interface.n_pairs} interface pairs"
        f"{' (no tension under sleepers)' if sub.interface.unilateral else ''}"
    )
    print(f"total DOFs      {model.n_dofs}")


def _check_track(model: Model) -> None:
    mesh, operators = model.mesh, model.operators
    assert mesh is not None and operators is not None  # cmd_check: a model with a track
    print(f"nodes           {mesh.n_nodes}")
    print(
        f"free DOFs       {operators.n_dofs}  (track; of {6 * mesh.n_nodes}: removed "
        "DOFs are constrained or without stiffness)"
    )
    counts: dict[str, int] = {}
    for g in mesh.beams:
        key = g.name.split(":")[0]
        counts[key] = counts.get(key, 0) + g.n_elements
    for springs in mesh.springs:
        key = springs.name.split(":")[0]
        counts[key] = counts.get(key, 0) + springs.n_springs
    for m in mesh.masses:
        key = f"{m.name.split(':')[0]} masses"
        counts[key] = counts.get(key, 0) + int(m.nodes.size)
    width = max([14, *(len(k) + 2 for k in counts)])
    for key, value in counts.items():
        print(f"  {key:<{width}}{value}")


def _check_soil(model: Model) -> None:
    soil = model.soil
    assert soil is not None  # cmd_check: a soil-only model
    mesh = soil.mesh
    print(f"nodes           {mesh.n_nodes}")
    print(
        f"DOFs            {soil.n_dofs}  (3 per node; {soil.fixed_dynamic.size} held in "
        f"dynamic runs, {soil.fixed_static.size} in static solves)"
    )
    print(
        f"  hexahedra     {mesh.n_cells}  ({soil.unique.stiffness.shape[0]} distinct element "
        "matrices)"
    )
    x, y, z = soil.x, soil.y, soil.z
    if x is not None and y is not None and z is not None:  # soil.structured
        print(f"  grid lines    x {x.size}, y {y.size}, z {z.size}")
    else:
        lo, hi = soil.locator.bounds
        print(f"  mesh file     {soil.mesh_file} (materials {', '.join(mesh.materials)})")
        print(
            f"  extent        x [{lo[0]:g}, {hi[0]:g}], y [{lo[1]:g}, {hi[1]:g}], "
            f"z [{lo[2]:g}, {hi[2]:g}] m"
        )


def _run_outputs(
    args: argparse.Namespace, case: Case, model: Model, out: Path
) -> RunOutputs | None:
    """Frames, picture and checkpoints of a dynamic track run (``None`` for other runs)."""
    from fetrack.case import AnalysisType
    from fetrack.run.output import RunOutputs

    resume = bool(getattr(args, "resume", False))
    dynamic = case.analysis.type == AnalysisType.DYNAMIC
    if not dynamic or model.soil is not None:
        if resume:
            raise CaseError(
                "--resume continues an interrupted dynamic run of a track case; this case is "
                f"a {case.analysis.type.value} "
                f"{'soil-only ' if model.soil is not None else ''}analysis"
            )
        return None
    return RunOutputs.from_case(case, out, resume=resume, pictures=not args.no_plots)


def _analysis_detail(result: Result, seconds: float) -> str:
    """Steps and time per step of a dynamic run; its set-up stages when it timed them."""
    steps = int(result.info.get("steps_done", 0))
    if result.analysis != "dynamic" or not steps:
        return ""
    from fetrack.run.estimate import format_seconds

    timing = result.info.get("timing", {})
    names = {"stable_step_s": "stable step", "static_state_s": "static state"}
    names["integrator_setup_s"] = "integrator"
    setup = {label: timing[key] for key, label in names.items() if key in timing}
    loop = max(seconds - sum(setup.values()), 0.0)
    text = f"{steps:,} steps, {1e3 * loop / steps:.3g} ms per step"
    if setup:
        parts = ", ".join(f"{label} {format_seconds(v)}" for label, v in setup.items())
        text = f"set-up {format_seconds(sum(setup.values()))}: {parts}; time loop "
        text += f"{format_seconds(loop)}: {steps:,} steps, {1e3 * loop / steps:.3g} ms per step"
    return text


def cmd_run(args: argparse.Namespace) -> int:
    """Run a case and write its results."""
    from fetrack.cli.console import Stages, file_snapshot
    from fetrack.fileio import output_folder_problem, prepare_output_folder

    _line_buffered()
    stages = Stages(None if args.quiet else print)
    case = _read(args.case, args.quick)
    out, field = _output_folder(args, case)
    # before the build: a folder that cannot take the results must not cost a run; it is
    # created only once the model has passed its checks (a refused case writes nothing)
    _refuse_output_folder(out, field, output_folder_problem(out))
    kind = case.analysis.type.value
    with stages.stage("build", f"{case.name}: {kind} analysis; building the model …") as st:
        model = _build(case)
        st["detail"] = f"{model.n_dofs:,} DOFs"
    created = not out.exists()
    before = file_snapshot(out)
    try:
        prepare_output_folder(out)
    except OSError as err:
        _refuse_output_folder(out, field, str(err))
    try:
        return _run_into(args, case, model, out, stages, before)
    except (CaseError, NotImplementedError):
        # an input error found by the analysis itself (a time step above the bound), or a
        # combination the analysis refuses: the run wrote nothing, so the folder it made goes
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def _run_into(
    args: argparse.Namespace,
    case: Case,
    model: Model,
    out: Path,
    stages: Stages,
    before: dict[str, tuple[int, int]],
) -> int:
    """The analysis of ``model``, its results written to ``out`` (which exists)."""
    from fetrack.cli.console import (
        format_exceedance,
        format_peak,
        format_written,
        written_since,
    )
    from fetrack.post.summary import summary as post_summary
    from fetrack.post.write import write_result
    from fetrack.run.analysis import simulate
    from fetrack.run.estimate import format_seconds
    from fetrack.run.result import RunStatus

    kind = case.analysis.type.value
    outputs = _run_outputs(args, case, model, out)
    announce = f"analysis …  ({kind}: set-up, then the time loop)" if kind == "dynamic" else ""
    with stages.stage("analysis", announce) as st:
        result = simulate(model, progress=not args.quiet and sys.stderr.isatty(), outputs=outputs)
        st["detail_of"] = lambda seconds: _analysis_detail(result, seconds)
    if not args.quiet and "resumed_from_step" in result.info:
        print(f"resumed from step {result.info['resumed_from_step']} of {out / 'checkpoint.npz'}")
    if "resume_warning" in result.info:
        print(f"fetrack: warning: {result.info['resume_warning']}", file=sys.stderr)
    try:
        with stages.stage("outputs", "writing the results …"):
            write_result(result, out)
    except OSError as err:  # a full disk after the run: the results go elsewhere, not away
        import tempfile

        lost = out
        out = Path(tempfile.mkdtemp(prefix=f"fetrack-{case.name}-"))
        write_result(result, out)
        print(
            f"fetrack: error: cannot write the results to {lost}/ ({err}); they were written "
            f"to {out}/ instead (each file in {lost}/ is its earlier version or the new one, "
            "never a partial file)",
            file=sys.stderr,
        )
        return EXIT_INCOMPLETE
    if case.output.plots and not args.no_plots:
        from fetrack.post.plot import plot_result

        with stages.stage("plots", "plotting …"):
            plot_result(result, out)
    if not args.quiet:
        print(f"{'total':<14} {format_seconds(stages.total()):>9}  (from reading the case)")
        print(format_written(out, written_since(out, before)))
        print("peaks:")
        summary = post_summary(result)
        for name, peak in summary["peaks"].items():
            print(format_peak(name, peak))
        for check in summary.get("limits", {}).get("checked", []):
            if check["exceeded"]:
                print(format_exceedance(check))
        for line in summary.get("stress_lines", {}).get("checked", []):
            if line["check"] is not None:
                word = "ok" if line["passed"] else "EXCEEDED"
                print(f"  STRESS {line['check']} ({word})")
        if result.frequencies is not None:
            freqs = ", ".join(f"{f:.2f}" for f in result.frequencies[:10])
            print(f"  frequencies [Hz]: {freqs}")
        from fetrack.post.transition import format_segment_table, transition_summary

        table = format_segment_table(transition_summary(result))
        if table:
            print("segments (max downward rail displacement along the rail):")
            print(table)
    if result.status is RunStatus.SUSPECT:
        print(
            f"fetrack: run suspect: {result.message}; results written to {out}/",
            file=sys.stderr,
        )
        return EXIT_SUSPECT
    if result.status is not RunStatus.COMPLETED:
        print(
            f"fetrack: run {result.status.value}: {result.message}; partial results kept in {out}/",
            file=sys.stderr,
        )
        return EXIT_INCOMPLETE
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Compare a run's displacement probes with measured LVDT records."""
    from fetrack.post import validation as val

    settings = val.ValidationSettings(
        mapping=val.parse_mapping(args.map) if args.map else None,
        speed=args.speed_kmh * val.KMH if args.speed_kmh is not None else None,
        baseline=val.BaselineMode(args.baseline),
        baseline_fraction=args.baseline_fraction,
        shift_range=val.parse_shift_range(args.shift_range) if args.shift_range else None,
        min_overlap_fraction=args.min_overlap,
    )
    positive = val.PositiveDirection(args.positive) if args.positive else None
    record = val.read_measured(args.measured, positive=positive)
    report = val.validate(val.read_run(args.run_dir), record, settings)
    out = Path(args.out) if args.out else Path(args.run_dir) / "validation"
    files = val.write_validation(report, out, plots=not args.no_plots)
    if not args.quiet:
        print(f"{report.case_name or args.run_dir} vs {args.measured} (by {report.abscissa.value})")
        print(val.format_table(report))
        print(f"wrote {', '.join(p.name for p in files.values())} to {out}/")
    for warning in report.warnings:
        print(f"fetrack: warning: {warning}", file=sys.stderr)
    return 0


def _add_validate_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "validate", help="compare a run with measured LVDT displacements (docs/validation.md)"
    )
    p.add_argument("run_dir", help="folder written by 'fetrack run' (probes.csv, summary.json)")
    p.add_argument("measured", help="measured CSV: time_s or x_m, then 'NAME [mm]' columns")
    p.add_argument("--map", help="MEASURED=PROBE[,...] (default: columns named as probes)")
    p.add_argument("--speed-kmh", type=float, help="train speed; needed for records by x_m")
    p.add_argument("--positive", choices=["up", "down"], help="sign of the LVDT readings")
    p.add_argument("--baseline", choices=["pre-passage", "none"], default="pre-passage")
    p.add_argument(
        "--baseline-fraction",
        type=float,
        default=None,
        help="part of each record, from its start, whose mean is its zero (default: the part "
        "before the load reaches the LVDT, from the run's summary.json; else 0.1)",
    )
    p.add_argument("--shift-range", help="LO,HI bounds of the searched shift (s, or m by x_m)")
    p.add_argument("--min-overlap", type=float, default=0.5, help="of the shorter record")
    p.add_argument("--out", help="output folder (default: RUN_DIR/validation)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.add_argument("--no-plots", action="store_true", help="skip the overlay PNGs")
    p.set_defaults(func=cmd_validate)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a parametric study (docs/sweeps.md) and gather results.csv, study.json and plots."""
    from fetrack.study import sweep as sweep

    study = sweep.Study.from_toml(args.study)
    plan = sweep.plan_study(study, directory=args.out)
    if args.dry_run:
        from fetrack.study.dry_run import dry_run

        _line_buffered()
        return dry_run(plan, workers=args.workers)
    show = study.run.progress and not args.quiet

    def report(outcome: sweep.MemberOutcome, done: int, total: int) -> None:
        if show:
            text = f"[{done}/{total}] {outcome.name}  {outcome.status.value}"
            if outcome.status is not sweep.MemberStatus.SKIPPED:
                text += f"  {outcome.wall_time_s:.2f} s"
            print(text + (f"  ({outcome.error})" if outcome.error else ""), file=sys.stderr)

    result = sweep.run_study(
        plan, workers=args.workers, scheduler=args.scheduler, on_outcome=report
    )
    counts = ", ".join(
        f"{result.count(s)} {s.value}" for s in sweep.MemberStatus if result.count(s)
    )
    if not args.quiet:
        names = [result.table.name, result.summary.name] + [p.name for p in result.plots]
        print(
            f"{study.name}: {len(plan.members)} members ({counts}) in {result.wall_time_s:.1f} s;"
            f" wrote {', '.join(names)} to {plan.directory}/"
        )
    if result.failed:
        for outcome in result.failed:
            print(
                f"fetrack: member {outcome.name} {outcome.status.value}: {outcome.error}",
                file=sys.stderr,
            )
        return EXIT_INCOMPLETE
    return 0


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _add_sweep_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep", help="run a parametric study: every member, results.csv, plots (docs/sweeps.md)"
    )
    p.add_argument("study", help="study file (TOML): base case, [vary], [run]")
    p.add_argument("--workers", type=_positive_int, help="local processes (default: CPU count)")
    p.add_argument(
        "--dask",
        "--scheduler",
        dest="scheduler",
        metavar="ADDRESS",
        help='run the members on Dask: "local" (a LocalCluster of --workers processes) or a '
        "scheduler address, tcp://host:8786",
    )
    p.add_argument("--out", help="study folder (default: [run].directory or runs/NAME)")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="list the members with their steps, memory and wall time; run nothing",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``fetrack`` command."""
    from fetrack.cli.text import COMMANDS, DESCRIPTION, EPILOG

    plain = argparse.RawDescriptionHelpFormatter  # the texts are printed as written
    parser = argparse.ArgumentParser(
        prog="fetrack", description=DESCRIPTION, epilog=EPILOG, formatter_class=plain
    )
    parser.add_argument("--version", action="version", version=f"fetrack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "check", help="validate a case; its size, time step, steps, memory and wall time"
    )
    p.add_argument("case", help="case file (TOML)")
    p.add_argument(
        "--quick", action="store_true", help="the case's quick (coarse) variant, its [quick] table"
    )
    p.add_argument(
        "--exact-step",
        action="store_true",
        help="find the explicit soil's step as the run does (power iteration: can take minutes)",
    )
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("run", help="run a case and write probes.csv, summary.json and plots")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument(
        "--quick", action="store_true", help="the case's quick (coarse) variant, its [quick] table"
    )
    p.add_argument("--out", help="output folder (default: [output].directory or runs/NAME)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted dynamic run from OUT/checkpoint.npz (same case)",
    )
    p.set_defaults(func=cmd_run)
    _add_validate_parser(sub)
    _add_sweep_parser(sub)
    for name, command in sub.choices.items():
        command.description = COMMANDS[name]
        command.formatter_class = plain
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status.

    Sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment sets it: an OpenMP thread left
    spinning after each parallel kernel takes the core that the next step needs whenever the
    machine runs anything else (benchmarks/RESULTS.md: 5–7x the wall time per step of the quick
    reference case at load 4). Sweep workers inherit it.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CaseError as err:
        print(f"fetrack: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except NotImplementedError as err:
        print(f"fetrack: not implemented yet: {err}", file=sys.stderr)
        return EXIT_NOT_IMPLEMENTED
    except SolverError as err:
        print(f"fetrack: solver error: {err}", file=sys.stderr)
        return EXIT_SOLVER
