"""Genetic-algorithm baseline (the paper's: population 4, mutation rate 0.1).

One iteration is one generation: every individual is evaluated on every task (or the
task grid of an interval H), ``population_size * |H| * rollouts_per_pair`` rollouts,
and its fitness is the task mean of its scores (or the empirical ρ_β, see
:mod:`._common`). The next generation is bred with

* **roulette selection**: parents drawn with replacement, with probability
  proportional to fitness. Fitnesses are used as they are when all are >= 0 (scores
  are success rates in the paper); if any is negative all are shifted so the minimum is
  0; if the (shifted) fitnesses sum to 0, e.g. all equal or all zero, selection is
  uniform;
* **one-point crossover** of consecutive parents (0 with 1, 2 with 3, ...), cut point
  uniform in 1..dim−1, both children kept (an odd last parent is copied). A 1-D design
  has no cut point: the children are copies of their parents (the reference's cut at 0
  swaps the two, which gives the same population), so only selection and mutation act;
* **mutation**: each gene, with probability ``mutation_rate``, is re-drawn uniformly in
  its bounds (not a Gaussian step);
* **elitism** (optional, off as in the paper): the best individual of the generation
  replaces the first child.

A child that violates a design-space constraint gets its mutated genes re-drawn (up to
100 tries), else it is replaced by a uniform feasible sample.

d_i* is the best design seen so far (highest fitness of any evaluated individual, not
only the current population, since without elitism the best can be lost), and ρ_β(d_i*)
is reported as its fitness. Generation ``g`` breeds from its own seeded generator
``SeedSequence(seed, spawn_key=(1, g))`` and the saved population, so a resumed run
breeds exactly as an uninterrupted one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from codesign.bo._common import (
    Aggregate,
    aggregate,
    check_aggregate,
    check_int,
    evaluate_on_tasks,
    evaluation_tasks,
)
from codesign.bo._seeding import STREAM_INIT, STREAM_ITERATION, child_rng
from codesign.bo.problem import DesignProblem
from codesign.bo.result import IterationRecord, OptimizationResult
from codesign.spaces import DesignSpace

__all__ = ["GAConfig", "next_generation", "roulette_select", "run_ga"]


@dataclass(frozen=True)
class GAConfig:
    """Settings of :func:`run_ga` (validated when built).

    Attributes:
        population_size: Individuals per generation (the paper's 4).
        mutation_rate: Per-gene probability of a uniform re-draw (the paper's 0.1).
        elitism: Keep the generation's best individual (off in the paper).
        n_task_points: Task grid size for an interval H (a finite H uses all tasks).
        aggregate: ``"mean"`` (the paper's task average) or ``"rho"``.
    """

    population_size: int = 4
    mutation_rate: float = 0.1
    elitism: bool = False
    n_task_points: int = 11
    aggregate: Aggregate = "mean"

    def __post_init__(self) -> None:
        check_int("population_size", self.population_size, 2)
        if isinstance(self.mutation_rate, bool) or not isinstance(
            self.mutation_rate, int | float
        ):
            raise ValueError(
                f"mutation_rate must be a number, got {self.mutation_rate!r}"
            )
        if not isinstance(self.elitism, bool):
            raise ValueError(f"elitism must be True or False, got {self.elitism!r}")
        if not 0.0 <= float(self.mutation_rate) <= 1.0:
            raise ValueError(
                "mutation_rate must be a probability in [0, 1], got "
                f"{self.mutation_rate}"
            )
        check_int("n_task_points", self.n_task_points, 2)
        check_aggregate(self.aggregate)


def roulette_select(
    fitness: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """Indices of ``n`` parents drawn with probability proportional to fitness.

    Negative fitnesses are shifted so the minimum is 0; a zero total gives uniform
    selection.
    """
    f = np.asarray(fitness, dtype=np.float64)
    if np.any(f < 0):
        f = f - f.min()
    total = f.sum()
    if not total > 0:
        return rng.integers(len(f), size=n)
    return rng.choice(len(f), size=n, replace=True, p=f / total)


def _mutate(
    child: np.ndarray, space: DesignSpace, rate: float, rng: np.random.Generator
) -> np.ndarray:
    base = child.copy()
    for _ in range(100):
        out = base.copy()
        genes = rng.random(space.dim) < rate
        out[genes] = space.low[genes] + rng.random(int(genes.sum())) * (
            space.high[genes] - space.low[genes]
        )
        if space.contains(out):
            return out
    return space.sample(rng)


def next_generation(
    population: np.ndarray,
    fitness: np.ndarray,
    space: DesignSpace,
    config: GAConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """Breed the next ``pop x dim`` population (selection, crossover, mutation)."""
    pop = len(population)
    parents = population[roulette_select(fitness, pop, rng)]
    children = parents.copy()
    for k in range(0, pop - 1, 2):
        if space.dim > 1:
            cut = int(rng.integers(1, space.dim))
            children[k, cut:] = parents[k + 1, cut:]
            children[k + 1, cut:] = parents[k, cut:]
    children = np.stack(
        [_mutate(c, space, config.mutation_rate, rng) for c in children]
    )
    if config.elitism:
        children[0] = population[int(np.argmax(fitness))]
    return children


def run_ga(
    problem: DesignProblem,
    config: GAConfig,
    *,
    budget: int,
    beta: float,
    seed: int,
    result: OptimizationResult,
    on_record: Callable[[IterationRecord], None],
) -> None:
    """Run (or continue) the GA until ``result`` holds ``budget`` generations."""
    space = problem.design_space
    tasks = evaluation_tasks(problem, config.n_task_points)
    best_design, best_fit = None, -np.inf
    for r in result.iterations:
        if r.best_value > best_fit:
            best_design, best_fit = np.array(r.best_design), r.best_value
    rollouts_total = result.iterations[-1].rollouts_total if result.iterations else 0
    for g in range(len(result.iterations), budget):
        start = time.perf_counter()
        if g == 0:
            population = space.sample(
                child_rng(seed, STREAM_INIT, 0), config.population_size
            )
        else:
            last = result.iterations[-1].info
            population = next_generation(
                np.array(last["population"]),
                np.array(last["fitness"]),
                space,
                config,
                child_rng(seed, STREAM_ITERATION, g),
            )
        ev = evaluate_on_tasks(problem, population, tasks)
        fitness = aggregate(ev.scores, len(tasks), beta, config.aggregate)
        rollouts_total += ev.rollouts
        i = int(np.argmax(fitness))
        if fitness[i] > best_fit:
            best_design, best_fit = population[i].copy(), float(fitness[i])
        assert best_design is not None
        wall = time.perf_counter() - start
        on_record(
            IterationRecord(
                iteration=g,
                designs=ev.designs.tolist(),
                tasks=list(ev.tasks),
                scores=ev.scores.tolist(),
                stderr=None if ev.stderr is None else ev.stderr.tolist(),
                rollouts=ev.rollouts,
                rollouts_total=rollouts_total,
                best_design=best_design.tolist(),
                best_value=float(best_fit),
                test_success=float(problem.test_success(best_design)),
                wall_time_s=wall,
                info={"population": population.tolist(), "fitness": fitness.tolist()},
            )
        )
