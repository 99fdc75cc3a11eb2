"""The files of a run: ``probes.csv``, ``summary.json``, ``envelopes.csv``, ``modes.csv``."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fetrack.fileio import atomic_write_text
from fetrack.post.summary import summary
from fetrack.post.transition import counted_nodes, visited
from fetrack.run.result import Result


def _csv_text(headers: list[str], columns: list[NDArray[np.float64]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(headers)
    data = np.column_stack(columns) if columns else np.zeros((0, 0))
    for row in data:
        writer.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def write_result(result: Result, directory: str | os.PathLike[str]) -> dict[str, Path]:
    """Write ``probes.csv``, ``summary.json``, ``envelopes.csv`` and (modal) ``modes.csv``.

    ``envelopes.csv`` has three columns per envelope, ``<tag> x [m]``, ``<tag> min [unit]``
    and ``<tag> max [unit]`` with the tag ``<quantity>:<rail>`` (``wheel.force:<rail>:<wheel>``,
    one envelope per wheel), and for ``rail.uz`` two more, ``<tag> visited`` (1 where a wheel
    or a moving load rolled over the node, :func:`fetrack.post.transition.visited`) and
    ``<tag> counted`` (1 where the segment statistics count the node); shorter envelopes are
    padded with NaN. With a
    ``rail.uz`` envelope, ``summary.json`` also holds the per-segment statistics of
    :func:`fetrack.post.transition.transition_summary` (``segments``, ``segments_basis`` and
    ``metrics``).

    Returns
    -------
    dict
        File role → path.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    headers = ["time [s]"] + [
        f"{n} [{u}]" for n, u in zip(result.probe_names, result.probe_units, strict=True)
    ]
    cols = [result.time] + [result.probes[:, j] for j in range(result.probes.shape[1])]
    files["probes"] = out / "probes.csv"
    atomic_write_text(files["probes"], _csv_text(headers, cols))
    if result.envelopes:
        t_last = float(result.time[-1]) if result.time.size else 0.0
        heads, cols = [], []
        for env in result.envelopes:
            tag = env.tag
            heads += [f"{tag} x [m]", f"{tag} min [{env.unit}]", f"{tag} max [{env.unit}]"]
            cols += [env.x, env.minimum, env.maximum]
            if env.quantity == "rail.uz":
                heads += [f"{tag} visited", f"{tag} counted"]
                cols += [
                    visited(result.case, env.x, t_last).astype(float),
                    counted_nodes(result, env.x).astype(float),
                ]
        n = max(c.size for c in cols)
        cols = [np.pad(c.astype(float), (0, n - c.size), constant_values=np.nan) for c in cols]
        files["envelopes"] = out / "envelopes.csv"
        atomic_write_text(files["envelopes"], _csv_text(heads, cols))
    if result.stress_lines:
        heads, cols = [], []
        for line in result.stress_lines:
            tag = f"stress:{line.spec.label}"
            heads += [f"{tag} x [m]", f"{tag} z [m]"]
            heads += [f"{tag} {q} [Pa]" for q in ("sigma_zz min", "sigma_zz max")]
            heads += [f"{tag} sigma1 max [Pa]", f"{tag} sigma3 min [Pa]"]
            cols += [line.x, line.z, line.sigma_zz_min, line.sigma_zz_max]
            cols += [line.sigma1_max, line.sigma3_min]
        n = max(c.size for c in cols)
        cols = [np.pad(c.astype(float), (0, n - c.size), constant_values=np.nan) for c in cols]
        files["stress_lines"] = out / "stress_lines.csv"
        atomic_write_text(files["stress_lines"], _csv_text(heads, cols))
    if result.frequencies is not None:
        files["modes"] = out / "modes.csv"
        directions = result.info.get("mode_directions", [""] * result.frequencies.size)
        rows = ["mode,frequency [Hz],direction"] + [
            f"{i + 1},{float(f)!r},{d}"
            for i, (f, d) in enumerate(zip(result.frequencies, directions, strict=True))
        ]
        atomic_write_text(files["modes"], "\n".join(rows) + "\n")
    files["summary"] = out / "summary.json"
    atomic_write_text(files["summary"], json.dumps(summary(result), indent=2) + "\n")
    return files
