"""Designs of a parameter study: which runs a sweep makes.

A :class:`Design` is a Cartesian grid of named axes, a sampled set of points (random or
Latin hypercube over ranges), or the product of both (every grid cell at every sampled
point, e.g. P and PD on the same 200 random plants). Its runs are in C order: the last
grid axis varies fastest, and the sample index (dimension ``run``) after all grid axes.

>>> d = grid(w2=[0, 5, 20], wall_stiffness_Npm=log_range(1e3, 1e6, 13))
>>> d.n_runs, d.dims                        # (39, ('w2', 'wall_stiffness_Npm'))
>>> lhs({"w2": Range(0, 20), "beta": Range(1e-4, 1e-2, log=True)}, n=200, seed=1)

Names are those of :meth:`core.SimParams.replace` (``w2``, ``wall_stiffness_Npm``,
``slave.mass_kg``, ``eta``, ``force_control``, ...) or a sweep variable of
:data:`core.studies.sweep.SWEEP_VARIABLES` (``filter_scale``); :func:`core.studies.sweep.study` checks
every run's parameters before anything runs.

Sampling. With u uniform in [0, 1): a linear range maps to lo + u (hi - lo), a log range
to lo (hi/lo)^u. ``random``: u i.i.d. from ``numpy.random.default_rng(seed)``.
``lhs``: for each parameter j, u_ij = (pi_j(i) + v_ij) / n with pi_j an independent
random permutation of 0..n-1 and v_ij uniform in [0, 1): each of the n equal strata of
every parameter's range holds exactly one point (McKay, Beckman and Conover 1979).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

DESIGN_KINDS = ("grid", "random", "lhs")


@dataclass(frozen=True)
class Range:
    """A sampled parameter's interval [lo, hi], linear or (``log=True``) logarithmic."""

    lo: float
    hi: float
    log: bool = False

    def __post_init__(self):
        for name in ("lo", "hi"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name}={v!r}: must be a finite number")
        if not self.lo < self.hi:
            raise ValueError(f"range [{self.lo!r}, {self.hi!r}]: must have lo < hi")
        if self.log and self.lo <= 0:
            raise ValueError(f"log range [{self.lo!r}, {self.hi!r}]: must have lo > 0")

    def map(self, u: np.ndarray) -> np.ndarray:
        """Values for unit-interval numbers u: lo + u (hi - lo), or lo (hi/lo)^u if log."""
        if self.log:
            return self.lo * (self.hi / self.lo) ** u
        return self.lo + u * (self.hi - self.lo)


def log_range(lo: float, hi: float, n: int) -> list[float]:
    """n values from lo to hi evenly spaced in log10 (both ends included)."""
    Range(lo, hi, log=True)
    _count(n, "n")
    return [float(v) for v in np.geomspace(lo, hi, n)]


def lin_range(lo: float, hi: float, n: int) -> list[float]:
    """n values from lo to hi evenly spaced (both ends included)."""
    Range(lo, hi)
    _count(n, "n")
    return [float(v) for v in np.linspace(lo, hi, n)]


def _count(n, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name}={n!r}: must be an integer >= 1")
    return int(n)


def _name(name) -> str:
    if not isinstance(name, str) or not name or name == "run":
        raise ValueError(f"parameter name {name!r}: must be a non-empty string other than 'run'")
    return name


@dataclass(frozen=True)
class Design:
    """The runs of a study: ``axes`` (name -> values, Cartesian) times ``samples``
    (name -> n values, the rows of a random or Latin-hypercube sample).

    kind: "grid" (no samples), "random" or "lhs"; seed: the sampler's seed.
    """

    axes: dict[str, tuple] = field(default_factory=dict)
    samples: dict[str, np.ndarray] = field(default_factory=dict)
    kind: str = "grid"
    seed: int | None = None

    def __post_init__(self):
        if self.kind not in DESIGN_KINDS:
            raise ValueError(f"kind={self.kind!r}: must be one of {DESIGN_KINDS}")
        for name, values in self.axes.items():
            _name(name)
            if len(values) == 0:
                raise ValueError(f"axis {name!r}: must have at least one value")
            if len(set(values)) != len(values):
                raise ValueError(f"axis {name!r} = {list(values)!r}: values must be distinct")
        lengths = {len(v) for v in self.samples.values()}
        if len(lengths) > 1:
            raise ValueError(f"samples: every parameter needs the same number of points, got {lengths}")
        both = set(self.axes) & set(self.samples)
        if both:
            raise ValueError(f"{sorted(both)}: a parameter is either a grid axis or sampled, not both")
        if (self.kind == "grid") != (not self.samples):
            raise ValueError(f"kind={self.kind!r} with {len(self.samples)} sampled parameters: "
                             "a grid has none, random and lhs designs have some")

    @property
    def n_samples(self) -> int:
        """Points of the sample (0 for a pure grid)."""
        return len(next(iter(self.samples.values()))) if self.samples else 0

    @property
    def dims(self) -> tuple[str, ...]:
        """Dimension names of the result: the grid axes, then ``run`` if sampled."""
        return tuple(self.axes) + (("run",) if self.samples else ())

    @property
    def shape(self) -> tuple[int, ...]:
        """Runs along each axis (then samples per run, for a sampled design)."""
        return tuple(len(v) for v in self.axes.values()) + ((self.n_samples,) if self.samples else ())

    @property
    def n_runs(self) -> int:
        """How many runs the design holds (the product of its shape)."""
        return int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1

    @property
    def names(self) -> tuple[str, ...]:
        """Every parameter the design sets."""
        return tuple(self.axes) + tuple(self.samples)

    def runs(self) -> list[dict]:
        """Parameter changes of every run, in C order of :attr:`shape`."""
        grid_runs = [dict(zip(self.axes, vals, strict=True))
                     for vals in itertools.product(*self.axes.values())]
        if not self.samples:
            return grid_runs
        rows = [{k: float(v[i]) for k, v in self.samples.items()} for i in range(self.n_samples)]
        return [{**g, **r} for g in grid_runs for r in rows]

    def __mul__(self, other: Design) -> Design:
        """A grid times a sample: every grid cell at every sampled point."""
        if not isinstance(other, Design):
            return NotImplemented
        if self.samples and other.samples:
            raise ValueError("two sampled designs cannot be multiplied: sample all parameters together")
        sampled = other if other.samples else self
        return Design(axes={**self.axes, **other.axes}, samples=dict(sampled.samples),
                      kind=sampled.kind, seed=sampled.seed)


def grid(axes: dict | None = None, **more) -> Design:
    """The Cartesian product of named axes (name -> values)."""
    merged = {**(axes or {}), **more}
    return Design(axes={_name(k): tuple(_plain(v) for v in vals) for k, vals in merged.items()})


def _plain(v):
    # numpy scalars to Python ones, so SimParams validation and netCDF see plain types
    return v.item() if isinstance(v, np.generic) else v


def _ranges(ranges: dict) -> dict[str, Range]:
    if not ranges:
        raise ValueError("ranges: give at least one parameter -> Range(lo, hi[, log])")
    out = {}
    for k, r in ranges.items():
        if isinstance(r, (tuple, list)):
            r = Range(*r)
        if not isinstance(r, Range):
            raise ValueError(f"{k}={r!r}: must be a Range(lo, hi, log=False) or (lo, hi[, log])")
        out[_name(k)] = r
    return out


def random(ranges: dict, n: int, seed: int | None = 0) -> Design:
    """n points drawn independently and uniformly (per :class:`Range`) over each range."""
    rs = _ranges(ranges)
    n = _count(n, "n")
    rng = np.random.default_rng(seed)
    u = rng.random((n, len(rs)))
    return Design(samples={k: r.map(u[:, j]) for j, (k, r) in enumerate(rs.items())},
                  kind="random", seed=seed)


def lhs(ranges: dict, n: int, seed: int | None = 0) -> Design:
    """n points of a Latin hypercube over the ranges: one point in each of the n equal
    strata of every parameter (see the module docstring)."""
    rs = _ranges(ranges)
    n = _count(n, "n")
    rng = np.random.default_rng(seed)
    u = np.empty((n, len(rs)))
    for j in range(len(rs)):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return Design(samples={k: r.map(u[:, j]) for j, (k, r) in enumerate(rs.items())},
                  kind="lhs", seed=seed)


def as_design(design) -> Design:
    """A Design, or a dict of axes (the grid core.sweep has always taken)."""
    if isinstance(design, Design):
        return design
    if isinstance(design, dict):
        return grid(design)
    raise ValueError(f"design={design!r}: must be a core.studies.designs.Design or a dict name -> values")
