"""What a run produced: the probe histories, envelopes, status and run information.

A passive container (the solving stage fills it); what is derived from it for people and
files — ``summary.json``, the per-segment statistics, the CSV files, the plots — is
:mod:`fetrack.post`."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Case
from fetrack.run.stress_lines import StressLineEnvelope


class RunStatus(StrEnum):
    """How a run ended."""

    COMPLETED = "completed"
    INTERRUPTED = "interrupted"  # Ctrl-C: the result holds what was computed so far
    FAILED = "failed"  # a numerical failure: the result holds the steps before it
    # completed, but the results leave physical bounds (fetrack.run.plausibility): a wheel force
    # many times the static load, a displacement of decimetres, a soil strain beyond 1e-2
    SUSPECT = "suspect"


@dataclass(frozen=True)
class Envelope:
    """Extreme values of a quantity along a rail: ``x`` ``(n,)`` m, ``minimum``/``maximum``;
    ``wheel``: the wheel of a ``wheel.force`` envelope (one per wheel), else ``None``."""

    quantity: str
    rail: str
    unit: str
    x: NDArray[np.float64]
    minimum: NDArray[np.float64]
    maximum: NDArray[np.float64]
    wheel: str | None = None

    @property
    def tag(self) -> str:
        """``quantity:rail`` (``quantity:rail:wheel`` per wheel), the CSV column prefix."""
        return f"{self.quantity}:{self.rail}" + (f":{self.wheel}" if self.wheel else "")


@dataclass(frozen=True)
class Result:
    """What a run produced.

    ``time`` ``(n_t,)`` s (a static run has one row at t = 0); ``probes`` ``(n_t, n_probes)``
    in SI units (``probe_units``). Modal runs fill ``frequencies`` (Hz).
    """

    case: Case
    analysis: str
    n_dofs: int
    time: NDArray[np.float64]
    probe_names: tuple[str, ...]
    probe_units: tuple[str, ...]
    probes: NDArray[np.float64]
    envelopes: tuple[Envelope, ...] = ()
    stress_lines: tuple[StressLineEnvelope, ...] = ()
    frequencies: NDArray[np.float64] | None = None
    wall_time: float = 0.0
    status: RunStatus = RunStatus.COMPLETED
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def probe(self, name: str) -> NDArray[np.float64]:
        """History ``(n_t,)`` of the probe called ``name``."""
        try:
            return self.probes[:, self.probe_names.index(name)]
        except ValueError:
            raise KeyError(f"no probe '{name}'; probes: {list(self.probe_names)}") from None
