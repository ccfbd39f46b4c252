"""The results of a solve: states over time (or load factor) and what can be sampled from them."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .atomic import write_atomic
from .fem.chart import Chart
from .fem.fields import Fields, FieldSampler


@dataclass
class Trajectory:
    """States q (T, ndof) at `time` (T,) [s, or the load factor in statics], with the solver's
    statistics per step. Bakers and writers read it; nothing here calls a solver.
    `load_factor` (T,) scales the loads of each sample (defaults to `time` for statics)."""

    model: object
    time: np.ndarray
    q: np.ndarray
    steps: list = field(default_factory=list)
    status: str = "completed"
    message: str = ""
    wall_seconds: float = 0.0
    load_factor: np.ndarray | None = None
    qdot: np.ndarray | None = None  # (T, ndof) rates, dynamics only
    qddot: np.ndarray | None = None  # (T, ndof) accelerations, dynamics only
    series: dict = field(default_factory=dict)  # per-sample scalars, e.g. "energy/kinetic" (T,)
    failed_steps: int = 0  # steps cut back and retried (dynamics)
    poles: np.ndarray | None = None  # (T, elements, 3) the frame chart of each sample (fem/chart.py)
    branches: np.ndarray | None = None  # (T, elements) [rad] its conversions' branches
    reanchors: int = 0  # element re-anchorings of the chart over the run

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        self.load_factor = self.time.copy() if self.load_factor is None else np.asarray(self.load_factor, float)
        self._sampler = None
        self._charts: dict = {}

    @property
    def sampler(self) -> FieldSampler:
        if self._sampler is None:
            self._sampler = FieldSampler(self.model)
        return self._sampler

    def __len__(self) -> int:
        return len(self.time)

    def chart(self, frame: int = -1) -> Chart:
        """The frame chart of a sample (the reference chart when no poles were recorded)."""
        mesh = self.model.mesh
        if self.poles is None:
            return mesh.reference_chart
        poles = self.poles[frame]
        branches = None if self.branches is None else self.branches[frame]
        key = (poles.tobytes(), None if branches is None else branches.tobytes())
        if key not in self._charts:
            if len(self._charts) > 8:
                self._charts.clear()
            self._charts[key] = Chart(mesh, poles, branches)
        return self._charts[key]

    def sample(self, rod: str, s=None, frame: int = -1) -> Fields:
        """Fields of a rod at arc lengths s [m] (default: its nodes) in one time sample."""
        i = self.model.rod_index(rod)
        r = self.model.rods[i]
        s = r.node_s if s is None else s
        accel = None if self.qddot is None else self.qddot[frame]
        return self.sampler.fields(i, s, self.q[frame], float(self.load_factor[frame]), accel, self.chart(frame))

    def sample_rods(self, rods: Sequence[str], s: Sequence | None = None, frame: int = -1,
                    inertia: bool = True) -> list[Fields]:
        """sample() of each of `rods` at its arc lengths s[i] (default: its nodes) in one time
        sample, all in one evaluation (a groom's strands); the same values, to the bit. Without
        `inertia` the forces leave out the inertia of the accelerations (the rest is the same)."""
        index = [self.model.rod_index(rod) for rod in rods]
        s = [self.model.rods[i].node_s for i in index] if s is None else s
        accel = None if self.qddot is None or not inertia else self.qddot[frame]
        return self.sampler.rods_fields(index, s, self.q[frame], float(self.load_factor[frame]), accel,
                                        self.chart(frame))

    def node_fields(self, rod: str) -> list[Fields]:
        """Fields at the nodes of a rod, one per time sample."""
        return [self.sample(rod, frame=t) for t in range(len(self))]

    def arrays(self) -> dict[str, np.ndarray]:
        """The result.npz contents: time, q, and per rod s, positions, frames, forces, moments."""
        out = {"time": np.asarray(self.time, dtype=float), "q": np.asarray(self.q)}
        out["load_factor"] = np.asarray(self.load_factor, dtype=float)  # what a reader needs to rebuild the loads
        for key in ("qdot", "qddot", "poles", "branches"):
            if getattr(self, key) is not None:
                out[key] = np.asarray(getattr(self, key))
        out.update({key: np.asarray(value) for key, value in self.series.items()})
        names = [rod.name for rod in self.model.rods]
        keys = ("positions", "frames", "strains", "forces", "moments")
        for t in range(len(self)):  # every rod of a time sample at once, into arrays over time
            for rod, fields in zip(self.model.rods, self.sample_rods(names, frame=t)):
                if t == 0:
                    out[f"{rod.name}/s"] = rod.node_s
                    out.update({f"{rod.name}/{key}": np.empty((len(self),) + getattr(fields, key).shape)
                                for key in keys})
                for key in keys:
                    out[f"{rod.name}/{key}"][t] = getattr(fields, key)
        return out

    def save(self, path: str | os.PathLike) -> None:
        """Write result.npz atomically (a temporary file, then rename)."""
        write_npz_atomic(path, self.arrays())


def write_npz_atomic(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """np.savez to a temporary file in the target folder, then rename it into place."""
    write_atomic(path, lambda fh: np.savez(fh, **arrays))
