"""Energy-margin estimator on a fake simulator: a damped particle in a well."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from codesign.robustness import energy_margin_score
from codesign.robustness.energy_margin import EnergyMargin, EscapeSimulator


class Well:
    """A 1-D damped particle in a harmonic well of half-width ``width``.

    The force is -k·x inside |x| < width (well depth ½·k·width²); the particle has
    escaped once |x| >= width. One step is a semi-implicit Euler step of ``dt`` with the
    disturbance ε added as a force (unit mass).
    """

    disturbance_dim = 1

    def __init__(
        self, k: float, width: float = 1.0, x: float = 0.0, damping: float = 0.5
    ):
        self.k, self.width, self.damping, self.dt = k, width, damping, 0.05
        self.x, self.v = x, 0.0
        self.steps = 0
        self.saved: dict[int, tuple[float, float, int]] = {}
        self.released: list[int] = []

    def save_state(self) -> int:
        token = len(self.saved)
        self.saved[token] = (self.x, self.v, self.steps)
        return token

    def restore_state(self, state: int) -> None:
        self.x, self.v, self.steps = self.saved[state]

    def release_state(self, state: int) -> None:
        self.released.append(state)

    def disturb_and_step(self, epsilon: np.ndarray) -> None:
        force = -self.k * self.x - self.damping * self.v + float(epsilon[0])
        self.v += self.dt * force
        self.x += self.dt * self.v
        self.steps += 1

    def escaped(self) -> bool:
        return abs(self.x) >= self.width


def score(sim: Well, seed: int = 0, **kwargs: object) -> EnergyMargin:
    args = {"n_samples": 64, "sigma": 1.0, "t_max": 100, **kwargs}
    return energy_margin_score(sim, np.random.default_rng(seed), **args)


def test_fake_simulator_follows_the_protocol() -> None:
    assert isinstance(Well(1.0), EscapeSimulator)


def test_no_disturbance_never_escapes() -> None:
    result = score(Well(1.0), sigma=0.0, n_samples=5, t_max=37)
    assert result.score == 1.0
    assert result.stderr == 0.0
    np.testing.assert_array_equal(result.escape_steps, np.full(5, 37))


def test_already_escaped_scores_zero() -> None:
    result = score(Well(1.0, x=2.0), n_samples=4)
    assert result.score == 0.0
    np.testing.assert_array_equal(result.escape_steps, 0)


def test_deeper_well_scores_higher() -> None:
    # Same disturbances (same seed) in wells of increasing depth ½·k·w².
    scores = [
        score(Well(k), seed=3, sigma=1.5).score for k in (0.5, 1.0, 2.0, 4.0, 8.0)
    ]
    assert all(a <= b for a, b in itertools.pairwise(scores)), scores
    assert scores[0] < 0.5 < scores[-1]


def test_constant_disturbance_closed_form() -> None:
    # Undamped: under a constant force ε the particle oscillates about ε/k with
    # amplitude ε/k, so it escapes iff 2|ε|/k >= w, and then before half a period.
    k, width = 1.0, 1.0
    sim = Well(k, width=width, damping=0.0)
    result = score(sim, n_samples=200, sigma=0.6, t_max=200)
    rng = np.random.default_rng(0)
    eps = 0.6 * np.array([rng.standard_normal(1)[0] for _ in range(200)])
    escapes = 2 * np.abs(eps) / k >= width * 1.02  # margin for the Euler steps
    stays = 2 * np.abs(eps) / k <= width * 0.98
    half_period_steps = math.pi / math.sqrt(k) / sim.dt
    assert (result.escape_steps[stays] == 200).all()
    assert (result.escape_steps[escapes] <= half_period_steps + 1).all()


def test_standard_error_and_mean() -> None:
    result = score(Well(1.0), sigma=1.2, n_samples=50, t_max=60)
    scaled = result.escape_steps / 60
    assert result.score == pytest.approx(scaled.mean())
    assert result.stderr == pytest.approx(scaled.std(ddof=1) / math.sqrt(50))
    assert 0.0 <= result.score <= 1.0
    assert math.isnan(score(Well(1.0), n_samples=1).stderr)


def test_hard_cap_on_steps() -> None:
    class Cage(Well):  # infinitely deep: nothing ever escapes
        def escaped(self) -> bool:
            return False

    sim = Cage(1.0)
    result = score(sim, sigma=10.0, n_samples=3, t_max=25)
    assert (result.escape_steps == 25).all()
    assert result.score == 1.0


def test_state_restored_and_released() -> None:
    sim = Well(0.5, x=0.3)
    sim.v = 0.1
    before = (sim.x, sim.v, sim.steps)
    score(sim, sigma=2.0, n_samples=7)
    assert (sim.x, sim.v, sim.steps) == before
    assert sim.released == [0]


def test_state_restored_on_error() -> None:
    class Failing(Well):
        def disturb_and_step(self, epsilon: np.ndarray) -> None:
            super().disturb_and_step(epsilon)
            if self.steps == 3:
                raise RuntimeError("simulator failed")

    sim = Failing(1.0, x=0.2)
    with pytest.raises(RuntimeError):
        score(sim)
    assert (sim.x, sim.v, sim.steps) == (0.2, 0.0, 0)


def test_seeded_and_only_the_given_rng_advances() -> None:
    a = score(Well(1.0), seed=11, sigma=1.3)
    b = score(Well(1.0), seed=11, sigma=1.3)
    np.testing.assert_array_equal(a.escape_steps, b.escape_steps)
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    energy_margin_score(Well(1.0), rng, n_samples=4, sigma=1.0, t_max=10)
    assert rng.bit_generator.state != state


def test_resampling_each_step() -> None:
    # White-noise forcing of the same σ escapes a wide well less often than a constant
    # push, and it is still bounded and seeded.
    constant = score(Well(1.0), seed=2, sigma=0.8)
    white = score(Well(1.0), seed=2, sigma=0.8, resample=True)
    assert 0.0 <= constant.score <= white.score <= 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": -3}, "n_samples"),
        ({"n_samples": 2.5}, "n_samples"),
        ({"sigma": -0.1}, "sigma"),
        ({"sigma": math.nan}, "sigma"),
        ({"t_max": 0}, "t_max"),
    ],
)
def test_bad_arguments_raise(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        score(Well(1.0), **kwargs)
