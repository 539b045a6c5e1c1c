"""Declarative design and task spaces.

One declaration drives the environment, the policy's observation, every optimiser and
every plot: no bound is written twice. A :class:`DesignSpace` is a box of named,
unit-carrying parameters with optional validity constraints; a :class:`TaskSpace` is
either a finite named set (``TaskSpace.finite``) or a continuous interval
(``TaskSpace.interval``).

Conventions
-----------
* A *design* is a float64 vector of length ``DesignSpace.dim`` in physical units, in the
  order of ``DesignSpace.names``. Functions that take a design also accept a mapping
  ``{name: value}``.
* A *task* is, canonically, an ``int`` index for a finite task space and a ``float`` in
  physical units for an interval. Finite task spaces also accept the task's name.
* The policy sees the design scaled to the unit cube and the task encoded by
  :meth:`TaskSpace.encode` (one-hot, or scaled to ``[0, 1]``).

Example:
    >>> space = DesignSpace([Parameter("alpha", 0.0, 1.0, unit="rad")])
    >>> space.validate([0.5])
    array([0.5])
    >>> space.validate([2.0])
    Traceback (most recent call last):
    ...
    ValueError: design parameter 'alpha' = 2.0 rad is outside its bounds [0, 1] rad
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Constraint", "DesignSpace", "Parameter", "TaskSpace"]

DesignLike = Sequence[float] | np.ndarray | Mapping[str, float]
TaskLike = int | float | str | np.integer | np.floating


def _fmt(x: float) -> str:
    return f"{x:.6g}"


@dataclass(frozen=True)
class Parameter:
    """One named, bounded, unit-carrying design parameter.

    Attributes:
        name: Identifier used in errors, dicts, plots and the CLI (e.g. ``"alpha3"``).
        low: Lower bound, in ``unit``.
        high: Upper bound, in ``unit``; must exceed ``low``.
        unit: Physical unit as text (``"m"``, ``"rad"``, ``"1/m"``).
        description: One line for docs and plots.
    """

    name: str
    low: float
    high: float
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("a parameter needs a non-empty name")
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ValueError(f"parameter {self.name!r}: bounds must be finite")
        if not self.low < self.high:
            raise ValueError(
                f"parameter {self.name!r}: low ({self.low}) must be below high "
                f"({self.high})"
            )

    def bounds_text(self) -> str:
        """``"[low, high] unit"``, as the space's repr and error messages print it."""
        unit = f" {self.unit}" if self.unit else ""
        return f"[{_fmt(self.low)}, {_fmt(self.high)}]{unit}"


@dataclass(frozen=True)
class Constraint:
    """A validity constraint on a design: ``fn(design) >= 0`` means valid.

    Attributes:
        name: Short identifier, e.g. ``"segments_do_not_cross"``.
        fn: Maps a design vector (physical units, ``DesignSpace.names`` order) to a
            float margin; negative means invalid. Must be vectorisable over the
            leading axis only if callers rely on it; the space calls it per design.
        description: What the constraint means, shown in the error message.
    """

    name: str
    fn: Callable[[np.ndarray], float] = field(compare=False)
    description: str = ""

    def margin(self, design: np.ndarray) -> float:
        """``fn(design)`` as a float: negative means the design is invalid."""
        return float(self.fn(design))


class DesignSpace:
    """A box of named design parameters with optional validity constraints.

    Args:
        parameters: The parameters, in vector order.
        constraints: Validity constraints (``fn(design) >= 0`` is valid). Sampling
            rejects invalid draws; :meth:`validate` raises on them.
    """

    def __init__(
        self,
        parameters: Iterable[Parameter],
        constraints: Iterable[Constraint] = (),
    ) -> None:
        self.parameters: tuple[Parameter, ...] = tuple(parameters)
        self.constraints: tuple[Constraint, ...] = tuple(constraints)
        if not self.parameters:
            raise ValueError("a design space needs at least one parameter")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate parameter names in {names}")
        self._low = np.array([p.low for p in self.parameters], dtype=np.float64)
        self._high = np.array([p.high for p in self.parameters], dtype=np.float64)
        self._span = self._high - self._low

    # -- description -------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Number of design parameters."""
        return len(self.parameters)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in vector order."""
        return tuple(p.name for p in self.parameters)

    @property
    def units(self) -> tuple[str, ...]:
        """Parameter units, in vector order (``""`` for none)."""
        return tuple(p.unit for p in self.parameters)

    @property
    def low(self) -> np.ndarray:
        """``dim`` lower bounds (a copy)."""
        return self._low.copy()

    @property
    def high(self) -> np.ndarray:
        """``dim`` upper bounds (a copy)."""
        return self._high.copy()

    @property
    def bounds(self) -> np.ndarray:
        """``2 x dim`` array of (lower, upper) bounds, BoTorch's layout."""
        return np.stack([self._low, self._high])

    def __repr__(self) -> str:
        body = ", ".join(f"{p.name}∈{p.bounds_text()}" for p in self.parameters)
        return f"DesignSpace({body})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, DesignSpace) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (constraints by name; their functions live in code)."""
        return {
            "parameters": [
                {
                    "name": p.name,
                    "low": p.low,
                    "high": p.high,
                    "unit": p.unit,
                    "description": p.description,
                }
                for p in self.parameters
            ],
            "constraints": [c.name for c in self.constraints],
        }

    # -- validation --------------------------------------------------------------
    def _as_vector(self, design: DesignLike) -> np.ndarray:
        if isinstance(design, Mapping):
            unknown = set(design) - set(self.names)
            missing = [n for n in self.names if n not in design]
            if unknown or missing:
                raise ValueError(
                    f"design dict must have exactly the keys {list(self.names)}; "
                    f"missing {missing}, unknown {sorted(unknown)}"
                )
            values = [design[n] for n in self.names]
        else:
            values = design  # type: ignore[assignment]
        try:
            arr = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"design must be numeric, got {design!r}") from exc
        if arr.ndim == 0:
            arr = arr.reshape(1)
        if arr.shape != (self.dim,):
            raise ValueError(
                f"design must have {self.dim} value{'s' if self.dim != 1 else ''} "
                f"{list(self.names)}, got shape "
                f"{arr.shape}"
            )
        return arr

    def validate(self, design: DesignLike) -> np.ndarray:
        """Return the design as a float64 vector, or raise ``ValueError``.

        Raises:
            ValueError: wrong length or keys, NaN/inf, a value outside its bounds
                (the message names the parameter, its value and its bounds), or a
                violated constraint.
        """
        arr = self._as_vector(design)
        for p, x in zip(self.parameters, arr, strict=True):
            unit = f" {p.unit}" if p.unit else ""
            if not math.isfinite(x):
                raise ValueError(
                    f"design parameter {p.name!r} = {x} is not finite; bounds "
                    f"{p.bounds_text()}"
                )
            if not p.low <= x <= p.high:
                raise ValueError(
                    f"design parameter {p.name!r} = {_fmt(x)}{unit} is outside its "
                    f"bounds {p.bounds_text()}"
                )
        for c in self.constraints:
            m = c.margin(arr)
            if not m >= 0.0:
                values = ", ".join(
                    f"{n}={_fmt(v)}" for n, v in zip(self.names, arr, strict=True)
                )
                raise ValueError(
                    f"design ({values}) violates constraint {c.name!r}"
                    f"{': ' + c.description if c.description else ''} "
                    f"(margin {m:.3g} < 0); bounds "
                    + ", ".join(f"{p.name}∈{p.bounds_text()}" for p in self.parameters)
                )
        return arr

    def contains(self, design: DesignLike) -> bool:
        """True if :meth:`validate` would accept the design."""
        try:
            self.validate(design)
        except ValueError:
            return False
        return True

    def as_dict(self, design: DesignLike) -> dict[str, float]:
        """``{name: value}`` of a validated design."""
        arr = self.validate(design)
        return {n: float(v) for n, v in zip(self.names, arr, strict=True)}

    # -- scaling -----------------------------------------------------------------
    def to_unit(self, design: np.ndarray) -> np.ndarray:
        """Scale designs (``... x dim``, physical units) to the unit cube."""
        return (np.asarray(design, dtype=np.float64) - self._low) / self._span

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        """Map unit-cube points (``... x dim``) to physical units (no checks)."""
        return self._low + np.asarray(unit, dtype=np.float64) * self._span

    # -- sampling ----------------------------------------------------------------
    def sample(
        self, rng: np.random.Generator, n: int | None = None, max_tries: int = 10_000
    ) -> np.ndarray:
        """Draw designs uniformly in the box, rejecting constraint violations.

        Args:
            rng: The only source of randomness.
            n: Number of designs; ``None`` returns one ``dim`` vector, else ``n x dim``.
            max_tries: Rejection-sampling budget per design.

        Raises:
            RuntimeError: if no valid design is found within ``max_tries`` draws.
        """
        count = 1 if n is None else int(n)
        out = np.empty((count, self.dim))
        for i in range(count):
            for _ in range(max_tries):
                d = self._low + rng.random(self.dim) * self._span
                if all(c.margin(d) >= 0.0 for c in self.constraints):
                    out[i] = d
                    break
            else:
                raise RuntimeError(
                    f"no valid design in {max_tries} draws; are the constraints "
                    f"{[c.name for c in self.constraints]} satisfiable?"
                )
        return out[0] if n is None else out


class TaskSpace:
    """The task configurations H: a finite named set or a continuous interval.

    Build with :meth:`finite` or :meth:`interval`. The canonical task value is an
    ``int`` index (finite) or a ``float`` in physical units (interval).
    """

    def __init__(
        self,
        *,
        names: Sequence[str] | None = None,
        name: str = "task",
        low: float | None = None,
        high: float | None = None,
        unit: str = "",
        description: str = "",
    ) -> None:
        self.description = description
        if names is not None:
            if low is not None or high is not None:
                raise ValueError("a task space is either finite (names) or an interval")
            names = tuple(str(n) for n in names)
            if len(names) < 1 or len(set(names)) != len(names):
                raise ValueError(f"task names must be non-empty and unique: {names}")
            self._names: tuple[str, ...] | None = names
            self.name = name
            self.low = self.high = math.nan
            self.unit = ""
        else:
            if low is None or high is None:
                raise ValueError("an interval task space needs low and high")
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(
                    f"task interval [{low}, {high}] is not a valid interval"
                )
            self._names = None
            self.name = name
            self.low = float(low)
            self.high = float(high)
            self.unit = unit

    @classmethod
    def finite(cls, names: Sequence[str], description: str = "") -> TaskSpace:
        """A finite set of named tasks (indexed 0..n-1 in the given order)."""
        return cls(names=names, description=description)

    @classmethod
    def interval(
        cls, name: str, low: float, high: float, unit: str = "", description: str = ""
    ) -> TaskSpace:
        """A continuous task parameter ``name`` in ``[low, high]`` (``unit``)."""
        return cls(name=name, low=low, high=high, unit=unit, description=description)

    # -- description -------------------------------------------------------------
    @property
    def is_finite(self) -> bool:
        """Whether H is a finite set of named tasks (not an interval)."""
        return self._names is not None

    @property
    def names(self) -> tuple[str, ...]:
        """Task names (finite spaces only)."""
        if self._names is None:
            raise TypeError("a continuous task space has no task names")
        return self._names

    @property
    def n_tasks(self) -> int:
        """Number of tasks (finite spaces only)."""
        return len(self.names)

    @property
    def encoding_dim(self) -> int:
        """Length of :meth:`encode`'s output: the number of tasks, or 1."""
        return len(self._names) if self._names is not None else 1

    def __repr__(self) -> str:
        if self._names is not None:
            return f"TaskSpace.finite({list(self._names)})"
        unit = f" {self.unit}" if self.unit else ""
        bounds = f"[{_fmt(self.low)}, {_fmt(self.high)}]{unit}"
        return f"TaskSpace.interval({self.name!r}, {bounds})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TaskSpace) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``{"kind": "finite", "names": ...}`` or the interval's
        name, bounds and unit."""
        if self._names is not None:
            return {"kind": "finite", "names": list(self._names)}
        return {
            "kind": "interval",
            "name": self.name,
            "low": self.low,
            "high": self.high,
            "unit": self.unit,
        }

    # -- validation --------------------------------------------------------------
    def validate(self, task: TaskLike) -> int | float:
        """The canonical task (``int`` index or ``float``); raises ``ValueError``."""
        if self._names is not None:
            if isinstance(task, str):
                if task not in self._names:
                    raise ValueError(
                        f"unknown task {task!r}; expected one of {list(self._names)} "
                        f"or an index in [0, {len(self._names) - 1}]"
                    )
                return self._names.index(task)
            if isinstance(task, bool) or not isinstance(
                task, int | np.integer | float | np.floating
            ):
                raise ValueError(
                    f"task must be a name in {list(self._names)} or an index, got "
                    f"{task!r}"
                )
            if isinstance(task, float | np.floating) and not float(task).is_integer():
                raise ValueError(
                    f"task index {task!r} is not an integer; expected one of "
                    f"{list(range(len(self._names)))} (names {list(self._names)})"
                )
            idx = int(task)
            if not 0 <= idx < len(self._names):
                raise ValueError(
                    f"task index {idx} is outside [0, {len(self._names) - 1}]; tasks "
                    f"are {list(self._names)}"
                )
            return idx
        if isinstance(task, str | bool) or not isinstance(
            task, int | float | np.integer | np.floating
        ):
            raise ValueError(
                f"task {self.name!r} must be a number in [{_fmt(self.low)}, "
                f"{_fmt(self.high)}] {self.unit}, got {task!r}"
            )
        x = float(task)
        if not math.isfinite(x) or not self.low <= x <= self.high:
            raise ValueError(
                f"task parameter {self.name!r} = {x} {self.unit} is outside its bounds "
                f"[{_fmt(self.low)}, {_fmt(self.high)}] {self.unit}"
            )
        return x

    def label(self, task: TaskLike) -> str:
        """A human-readable label: the name, or ``"name=value unit"``."""
        t = self.validate(task)
        if self._names is not None:
            return self._names[int(t)]
        return f"{self.name}={_fmt(float(t))} {self.unit}".rstrip()

    # -- encoding and scaling ----------------------------------------------------
    def encode(self, task: TaskLike) -> np.ndarray:
        """Policy encoding: one-hot (finite), or the value scaled to [0, 1]."""
        t = self.validate(task)
        if self._names is not None:
            out = np.zeros(len(self._names), dtype=np.float32)
            out[int(t)] = 1.0
            return out
        return np.array([(float(t) - self.low) / (self.high - self.low)], np.float32)

    def to_unit(self, task: np.ndarray | float) -> np.ndarray | float:
        """Scale interval task values to [0, 1] (interval spaces only)."""
        self._require_interval()
        return (np.asarray(task, dtype=np.float64) - self.low) / (self.high - self.low)

    def from_unit(self, unit: np.ndarray | float) -> np.ndarray | float:
        """Map [0, 1] to interval task values (interval spaces only)."""
        self._require_interval()
        return self.low + np.asarray(unit, dtype=np.float64) * (self.high - self.low)

    def _require_interval(self) -> None:
        if self._names is not None:
            raise TypeError("scaling applies to interval task spaces only")

    # -- sampling ----------------------------------------------------------------
    def sample(self, rng: np.random.Generator) -> int | float:
        """Draw a task uniformly: an index, or a value in the interval."""
        if self._names is not None:
            return int(rng.integers(len(self._names)))
        return float(self.low + rng.random() * (self.high - self.low))

    def grid(self, n: int | None = None) -> list[int | float]:
        """All tasks (finite), or ``n`` equally spaced values including both ends.

        This is the task grid over which a continuous H is averaged or minimised
        (e.g. by the design score ρ_β); ``n`` defaults to 11.
        """
        if self._names is not None:
            return list(range(len(self._names)))
        n = 11 if n is None else int(n)
        if n < 2:
            raise ValueError(f"a task grid needs at least 2 points, got {n}")
        return [float(x) for x in np.linspace(self.low, self.high, n)]
