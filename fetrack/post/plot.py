"""PNG plots of a result (matplotlib, imported lazily so that the solver does not need it)."""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from fetrack.case.stress_lines import StressBound
from fetrack.post.limits import Bound, limits_for
from fetrack.run.result import Envelope, Result
from fetrack.run.stress_lines import StressLineEnvelope

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_LABELS = {
    "m": "displacement [mm]",
    "m/s": "velocity [m/s]",
    "m/s2": "acceleration [m/s²]",
    "N": "force [kN]",
    "Pa": "stress [kPa]",
}
_SCALE = {"m": 1e3, "N": 1e-3, "Pa": 1e-3}
_UNITS = {"m": "mm", "N": "kN", "Pa": "kPa"}
"""SI unit → the unit plotted (by ``_SCALE``)."""

LIMIT_COLOUR, LIMIT_LINESTYLE = "k", "-."
"""Colour and line style of the limits (:mod:`fetrack.post.limits`) drawn on the plots."""


def draw_limits(ax: Axes, quantity: str, scale: float, tag: bool = False) -> int:
    """Draw the limits of ``quantity`` as horizontal lines (``±value`` for an absolute bound),
    in plot units (``value · scale``); ``tag``: name the quantity in the legend. Returns the
    number of limits drawn."""
    limits = limits_for(quantity)
    for k, lim in enumerate(limits):
        label = f"{quantity} limit {lim.label}" if tag else f"limit {lim.label}"
        lw = 1.0 + 0.5 * k
        label += ", assumed" if lim.assumed else ""
        for sign in (1.0, -1.0) if lim.bound is Bound.ABSOLUTE else (1.0,):
            ax.axhline(
                sign * lim.value * scale,
                color=LIMIT_COLOUR,
                ls=LIMIT_LINESTYLE,
                lw=lw,
                label=label if sign > 0 else "_nolegend_",
            )
    return len(limits)


def _pyplot() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_result(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Write one PNG per probe group (probes sharing a quantity unit) and one per envelope.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    plt = _pyplot()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    quantities = {p.name: p.quantity.value for p in result.case.probes}
    for name in result.probe_names:
        quantities.setdefault(name, "")
    groups: dict[str, list[int]] = {}
    for j, unit in enumerate(result.probe_units):
        groups.setdefault(unit, []).append(j)
    dynamic = result.time.size > 1
    for unit, cols in groups.items():
        fig, ax = plt.subplots(figsize=(8, 4.5))
        scale = _SCALE.get(unit, 1.0)
        for j in cols:
            if dynamic:
                ax.plot(result.time, result.probes[:, j] * scale, label=result.probe_names[j])
            else:
                ax.bar(result.probe_names[j], result.probes[0, j] * scale)
        if dynamic:
            kinds = sorted({quantities[result.probe_names[j]] for j in cols} - {""})
            for q in kinds:
                draw_limits(ax, q, scale, tag=True)
        ax.set_xlabel("time [s]" if dynamic else "probe")
        ax.set_ylabel(_LABELS.get(unit, unit))
        ax.set_title(f"{result.case.name}: {result.analysis}")
        ax.grid(True, alpha=0.3)
        if dynamic:
            ax.legend(fontsize="small")
        fig.tight_layout()
        path = out / f"probes_{unit.replace('/', '_per_')}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    by_wheel: dict[tuple[str, str], list[Envelope]] = {}
    for env in result.envelopes:
        path = out / f"envelope_{env.quantity.replace('.', '_')}_{env.rail}.png"
        if env.wheel is not None:
            by_wheel.setdefault((env.quantity, env.rail), []).append(env)
            continue
        written.append(plot_envelope(result, env, path))
    for (quantity, rail), envs in by_wheel.items():
        path = out / f"envelope_{quantity.replace('.', '_')}_{rail}.png"
        written.append(plot_wheel_envelopes(result, envs, path))
    if result.stress_lines:
        for k, line in enumerate(result.stress_lines):
            written.append(plot_stress_line(result, line, out / f"stress_line_{k}.png"))
    if result.frequencies is not None and result.frequencies.size:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(np.arange(1, result.frequencies.size + 1), result.frequencies, "o-")
        ax.set_xlabel("mode")
        ax.set_ylabel("frequency [Hz]")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = out / "modes.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


_SEGMENT_COLOURS = ("#dbe9f6", "#fde9d2")
"""Alternating light fills of the segments in envelope plots."""


def shade_segments(ax: Axes, result: Result) -> None:
    """Shade the case's segments along x in alternating light colours and name each one."""
    for k, seg in enumerate(result.case.resolved_segments()):
        colour = _SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)]
        ax.axvspan(seg.x0, seg.x1, color=colour, alpha=0.8, lw=0, zorder=0)
        ax.text(
            0.5 * (seg.x0 + seg.x1),
            1.01,
            f"{seg.name}\n({seg.type.value})",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize="x-small",
        )


_UNVISITED = "0.55"
"""Fill of the x ranges no wheel or moving load passed over."""


def grey_unvisited(ax: Axes, result: Result, x: NDArray[np.float64]) -> None:
    """Grey out the parts of ``x`` (m) no wheel or moving load rolled over
    (:func:`fetrack.post.transition.visited`) and mark the range the segment statistics count."""
    from fetrack.post.transition import counted_nodes, visited

    t_last = float(result.time[-1]) if result.time.size else 0.0
    seen = visited(result.case, x, t_last)
    x_min, x_max = result.case.x_range
    label = "no wheel or load passed"
    edges = np.concatenate([[x_min], 0.5 * (x[1:] + x[:-1]), [x_max]])
    for k in np.flatnonzero(~seen):
        ax.axvspan(edges[k], edges[k + 1], color=_UNVISITED, alpha=0.6, lw=0, zorder=1, label=label)
        label = "_nolegend_"
    counted = np.flatnonzero(counted_nodes(result, x))
    if result.case.segments and counted.size and counted.size < x.size:
        lo, hi = x[counted[0]], x[counted[-1]]
        ax.axvline(lo, color="k", ls=":", lw=1.0, label=f"segment statistics {lo:g}..{hi:g} m")
        ax.axvline(hi, color="k", ls=":", lw=1.0)


_NAMES = {
    "pad.force": "railpad force",
    "wheel.force": "wheel–rail force",
    "wheel.lift": "wheel lift",
    "rail.az": "rail acceleration",
    "sleeper.az": "sleeper acceleration",
    "ballast.az": "ballast-block acceleration",
    "subgrade.stress": "subgrade surface stress",
}
"""Axis names of the envelope quantities."""


def plot_envelope(result: Result, env: Envelope, path: str | os.PathLike[str]) -> Path:
    """One envelope along x over the shaded segments, written as a PNG.

    ``rail.uz`` is drawn as the maximum downward displacement ``−min(uz)`` in mm (positive
    down); forces (``pad.force``) as their maximum and minimum in kN, stresses in kPa; other
    quantities as min and max in their unit; a quantity's limits
    (:data:`fetrack.post.limits.LIMITS`) as horizontal lines. The x ranges no wheel or moving
    load passed over are greyed out (their values come from the loads standing there, or
    nothing), and dotted lines bound the nodes the segment statistics count.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    shade_segments(ax, result)
    grey_unvisited(ax, result, np.asarray(env.x, dtype=np.float64))
    if env.quantity == "rail.uz":
        ax.plot(env.x, -env.minimum * 1e3, color="C0", label="max downward displacement")
        ax.set_ylabel("max downward rail displacement [mm]")
        ax.invert_yaxis()
    else:
        scale = _SCALE.get(env.unit, 1.0)
        ax.plot(env.x, env.maximum * scale, color="C3", label="max")
        ax.plot(env.x, env.minimum * scale, color="C0", lw=0.8, label="min")
        unit = _UNITS.get(env.unit, env.unit)
        ax.set_ylabel(f"{_NAMES.get(env.quantity, env.quantity)} [{unit}]")
        draw_limits(ax, env.quantity, scale)
    ax.set_xlabel("x [m]")
    ax.set_xlim(*result.case.x_range)
    ax.set_title(f"{result.case.name}: {env.quantity} envelope, {env.rail} rail", pad=24)
    ax.legend(fontsize="small", loc="best")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_wheel_envelopes(
    result: Result, envelopes: list[Envelope], path: str | os.PathLike[str]
) -> Path:
    """The envelopes of one wheel quantity (``wheel.force`` in kN, ``wheel.lift`` in mm) of the
    wheels of one rail, one colour per wheel: maximum (solid) and minimum (dashed) along x over
    the shaded segments. Each wheel's curve covers the nodes it passed over; compare a force
    with its static load (dotted); the quantity's limits as horizontal lines."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    shade_segments(ax, result)
    quantity = envelopes[0].quantity
    force = quantity == "wheel.force"
    scale = _SCALE.get(envelopes[0].unit, 1.0)
    static = dict(
        zip(
            result.info.get("wheel_names", ()),
            result.info.get("static_wheel_loads_N", ()),
            strict=False,
        )
    )
    for k, env in enumerate(envelopes):
        colour = f"C{k % 10}"
        ax.plot(env.x, env.maximum * scale, color=colour, lw=1.4, label=f"{env.wheel} max")
        if force:
            ax.plot(
                env.x, env.minimum * scale, color=colour, lw=0.8, ls="--", label=f"{env.wheel} min"
            )
        if force and env.wheel in static:
            ax.axhline(
                scale * static[env.wheel], color=colour, ls=":", lw=0.8, label=f"{env.wheel} static"
            )
    draw_limits(ax, quantity, scale)
    unit = _UNITS.get(envelopes[0].unit, envelopes[0].unit)
    ax.set_ylabel(f"{_NAMES.get(quantity, quantity)} [{unit}]")
    ax.set_xlabel("x [m]")
    ax.set_xlim(*result.case.x_range)
    rail = envelopes[0].rail
    ax.set_title(f"{result.case.name}: {quantity} envelope per wheel, {rail} rail", pad=24)
    ax.legend(fontsize="small", loc="best", ncol=2)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_stress_line(
    result: Result, line: StressLineEnvelope, path: str | os.PathLike[str]
) -> Path:
    """Compression ``−σ_zz`` (max and min over the run), ``−σ₃`` and ``σ₁`` along x in MPa
    over the shaded segments, the allowable as a dash-dotted line (compression positive, so
    a compressive allowable is drawn above zero and a tensile one below it)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    shade_segments(ax, result)
    s = line.spec
    mpa = 1e-6
    ax.plot(line.x, -line.sigma_zz_min * mpa, color="C3", label="max compression −σ_zz")
    ax.plot(line.x, -line.sigma_zz_max * mpa, color="C0", lw=0.8, label="min compression −σ_zz")
    ax.plot(line.x, -line.sigma3_min * mpa, color="C1", lw=0.8, ls="--", label="max −σ₃")
    ax.plot(line.x, -line.sigma1_max * mpa, color="C2", lw=0.8, ls="--", label="min −σ₁")
    if s.allowable is not None:
        sign = 1.0 if s.bound is StressBound.COMPRESSION else -1.0
        label = f"allowable {s.allowable * mpa:.3g} MPa" + (f" ({s.source})" if s.source else "")
        ax.axhline(sign * s.allowable * mpa, color="k", ls="-.", lw=1.0, label=label)
    ax.set_xlabel("x [m]")
    if line.x.size > 1:
        ax.set_xlim(float(line.x.min()), float(line.x.max()))
    ax.set_ylabel("stress [MPa], compression positive")
    ax.set_title(
        f"{result.case.name}: {s.layer} at depth {s.depth:g} m, y = {s.y:g} m "
        "(from the self-weight state)",
        pad=24,
    )
    ax.legend(fontsize="small", loc="best")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
