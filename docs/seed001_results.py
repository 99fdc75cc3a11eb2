"""Seed 001's dynamic results from fetrack's study runs (examples/studies/seed001_*.toml)::

    fetrack sweep examples/studies/seed001_speed_quick.toml   # -> runs/seed001-speed-quick/
    fetrack sweep examples/studies/seed001_mc.toml            # -> runs/seed001-mc-quick/
    fetrack sweep examples/studies/seed001_speed.toml         # -> runs/seed001-speed/ (full)
    python docs/seed001_results.py [--runs runs]              # markdown tables

Per member (speed, trackbed model) it reads ``summary.json``, ``envelopes.csv`` and
``stress_lines.csv``:

* the wheel load at the seed's Points 1–4 (``[[wheel_loads]]``: 0, 35, 49, 58 m) as the change
  from the seed's measured static 85 kN: its lowest and highest value while a wheel is at the
  point's rail node, over the four left wheels of car 2 (the car that runs onto the embankment
  from the bridge; car 1 starts standing inside the settled stretch) and, in brackets, over
  all eight left wheels;
* the impact point: the x of the largest TCL compression (−σ_zz, traffic stress, under the left
  rail) beyond the settled stretch (``IMPACT_WINDOW``), and the x of the largest wheel force
  there (over all wheels);
* the largest TCL and HSB compression in that window and over the whole line.

Members that did not run are left out (the tables say which exist). Seed 001's numbers
(Park et al. 2020, Appl. Sci. 10, 7174, §4.2–4.3) are in ``SEED``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ("seed001-speed-quick", "seed001-mc-quick", "seed001-speed")
STATIC_N = 85e3
#: beyond the settled stretch of the assumed profile (trough 20–50 m): where the level is
#: restored and the seed finds the impact (46–62 m)
IMPACT_WINDOW = (40.0, 75.0)
SEED = {
    "wheel_change_pct": {"Point 2": -9.2, "Point 3": 10.5, "Point 4": 8.0},  # 300 km/h, §4.2
    "impact_m": (46.0, 62.0),  # over 100–300 km/h, §4.3 and Fig. 20
    "tcl_mpa": (0.73, 1.13),  # 100 → 300 km/h, Fig. 21
    "hsb_mpa": (0.24, 0.32),
}


@dataclass(frozen=True)
class Member:
    """One finished member: its study, speed (km/h), trackbed model and outputs."""

    study: str
    speed_kmh: float
    trackbed: str
    summary: dict[str, Any]
    envelopes: dict[str, np.ndarray]
    lines: dict[str, np.ndarray]

    def wheel_changes(self, point: str, car: str = "") -> tuple[float, float]:
        """(lowest, highest) change from 85 kN at ``point`` while a wheel is at its rail node
        (the node nearest the wheel), over the wheels whose name starts with ``car``, %."""
        entry = next(w for w in self.summary["wheel_loads"] if w["name"] == point)
        lows, highs = [], []
        for wheel in entry["wheels"]:
            if wheel["max_N"] is None or not wheel["wheel"].startswith(car):
                continue
            lows.append(100.0 * (wheel["min_N"] / STATIC_N - 1.0))
            highs.append(100.0 * (wheel["max_N"] / STATIC_N - 1.0))
        if not lows:
            return (math.nan, math.nan)
        return (float(min(lows)), float(max(highs)))

    def line(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(x, compression −σ_zz max) along the stress line ``name`` (m, Pa)."""
        return self.lines[f"stress:{name} x [m]"], -self.lines[f"stress:{name} sigma_zz min [Pa]"]

    def impact(self, name: str = "TCL") -> tuple[float, float]:
        """(x, value) of the largest compression of line ``name`` in the impact window."""
        x, c = self.line(name)
        inside = (x >= IMPACT_WINDOW[0]) & (x <= IMPACT_WINDOW[1]) & np.isfinite(c)
        k = int(np.argmax(np.where(inside, c, -np.inf)))
        return float(x[k]), float(c[k])

    def wheel_impact(self) -> tuple[float, float]:
        """(x, force) of the largest wheel force of any wheel in the impact window (m, N)."""
        best = (math.nan, -math.inf)
        for key, values in self.envelopes.items():
            if not (key.startswith("wheel.force:left:") and key.endswith(" max [N]")):
                continue
            x = self.envelopes[key.replace(" max [N]", " x [m]")]
            inside = (x >= IMPACT_WINDOW[0]) & (x <= IMPACT_WINDOW[1]) & np.isfinite(values)
            if np.any(inside):
                k = int(np.argmax(np.where(inside, values, -np.inf)))
                if values[k] > best[1]:
                    best = (float(x[k]), float(values[k]))
        return best


def _columns(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], np.array(rows[1:], dtype=float)
    return {name: body[:, i] for i, name in enumerate(head)}


def _speed_kmh(vehicle: dict[str, Any]) -> float:
    """The speed of a member's case (written canonical: ``speed`` in m/s), km/h."""
    if "speed_kmh" in vehicle:
        return float(vehicle["speed_kmh"])
    return round(3.6 * float(vehicle["speed"]), 6)


def _trackbed(case: dict[str, Any]) -> str:
    models = {m["name"]: m.get("model", "elastic") for m in case.get("materials", [])}
    return "Mohr–Coulomb" if "mohr_coulomb" in models.values() else "linear"


def load(runs: Path) -> list[Member]:
    """Every finished member of the seed-001 studies under ``runs``."""
    members = []
    for study in STUDIES:
        for folder in sorted((runs / study).glob("*/")):
            summary_path = folder / "summary.json"
            if not summary_path.exists():
                continue
            summary = json.loads(summary_path.read_text())
            if summary.get("status") not in ("completed", "suspect"):
                continue
            case = tomllib.loads((folder / "case.toml").read_text())
            members.append(
                Member(
                    study=study,
                    speed_kmh=_speed_kmh(case["vehicle"]),
                    trackbed=_trackbed(case),
                    summary=summary,
                    envelopes=_columns(folder / "envelopes.csv"),
                    lines=_columns(folder / "stress_lines.csv"),
                )
            )
    return sorted(members, key=lambda m: (m.study, m.trackbed, m.speed_kmh))


def _pct(v: float) -> str:
    return "—" if math.isnan(v) else f"{v:+.1f} %"


def tables(members: list[Member]) -> str:
    """The markdown tables of docs/seed-001.md."""
    out = [
        "| study | trackbed | speed | Point 1 (0 m) | Point 2 (35 m) | Point 3 (49 m) | "
        "Point 4 (58 m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in members:
        cells = []
        for point in ("Point 1", "Point 2", "Point 3", "Point 4"):
            lo2, hi2 = m.wheel_changes(point, "car2.")
            lo, hi = m.wheel_changes(point)
            cells.append(f"{_pct(lo2)} / {_pct(hi2)} ({_pct(lo)} / {_pct(hi)})")
        row = f"| {m.study} | {m.trackbed} | {m.speed_kmh:.0f} km/h | " + " | ".join(cells)
        out.append(row + " |")
    out.append(
        "| seed 001 (300 km/h) | Mohr–Coulomb | 300 km/h | 0 (reference) | −9.2 % | "
        "+10.5 % | +8.0 % |"
    )
    out += [
        "",
        "| study | trackbed | speed | impact x (TCL max) | TCL max there | HSB max there | "
        "wheel max x | wheel max | TCL max (line) | HSB max (line) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in members:
        xi, tcl = m.impact("TCL")
        _, hsb = m.impact("HSB")
        xw, fw = m.wheel_impact()
        checked = {c["name"]: c for c in m.summary["stress_lines"]["checked"]}
        t_all = checked["TCL"]["max_compression_sigma_zz_Pa"]
        h_all = checked["HSB"]["max_compression_sigma_zz_Pa"]
        out.append(
            f"| {m.study} | {m.trackbed} | {m.speed_kmh:.0f} km/h | {xi:.1f} m | "
            f"{tcl / 1e6:.3f} MPa | {hsb / 1e6:.3f} MPa | {xw:.1f} m | {fw / 1e3:.1f} kN | "
            f"{t_all / 1e6:.3f} MPa at {checked['TCL']['x_of_max_compression_m']:.1f} m | "
            f"{h_all / 1e6:.3f} MPa at {checked['HSB']['x_of_max_compression_m']:.1f} m |"
        )
    out.append(
        "| seed 001 | Mohr–Coulomb | 100 → 300 km/h | 46 → 62 m | 0.73 → 1.13 MPa | "
        "0.24 → 0.32 MPa | | | | |"
    )
    studies = sorted({m.study for m in members})
    out += ["", f"Members found: {len(members)} ({', '.join(studies) or 'none'})."]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs", help="the studies' parent folder")
    args = ap.parse_args()
    print(tables(load(args.runs)))


if __name__ == "__main__":
    main()
