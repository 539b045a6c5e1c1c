"""The environment contract every codesign environment follows.

A :class:`CodesignEnv` is a :class:`gymnasium.Env` whose episode is conditioned on a
design-task pair δ = (d, h):

* ``reset(seed=..., options={"design": d, "task": h})`` uses a given design and task as
  given (validated by the class's :class:`~codesign.spaces.DesignSpace` and
  :class:`~codesign.spaces.TaskSpace`); whatever is not given is sampled from
  ``self.np_random`` (universal training mode). No other randomness exists.
* The observation is ``[state, design scaled to [0, 1], task encoding]`` as float32,
  with the slices given by :meth:`CodesignEnv.observation_layout`.
* Actions are ``Box(-1, 1)``; each environment scales them to physical units.
* ``info`` on every step holds ``is_success``, ``robustness`` (this step's q_rob in
  [0, 1]) and the reward terms ``reward_int``, ``reward_suc``, ``reward_rob``; the
  reward
  is exactly ``w_int·reward_int + w_suc·reward_suc + w_rob·reward_rob``.
* The time limit comes from the registration (``max_episode_steps``), never from inside
  :meth:`step`. A detected physics blow-up (non-finite state or reward) truncates the
  episode with ``info["physics_error"] = True`` and a zeroed observation.
* :meth:`step` before the first :meth:`reset`, or after a step that terminated the
  episode (or truncated it on a blow-up), raises :class:`gymnasium.error.ResetNeeded`:
  the simulation has nothing meaningful to continue (Gymnasium leaves it undefined).

Subclasses implement :meth:`_reset_sim` and :meth:`_step_sim`; the base class owns
validation, the observation layout, the reward composition and the blow-up guard, so no
environment can drift from the contract.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar, NamedTuple, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from codesign.spaces import DesignSpace, TaskSpace

__all__ = ["CodesignEnv", "ScriptedController", "SimStep"]

_RESET_OPTIONS = frozenset({"design", "task"})


class SimStep(NamedTuple):
    """What a subclass's :meth:`CodesignEnv._step_sim` reports for one control step.

    Attributes:
        state: The physical-state part of the next observation (``state_dim`` values).
        reward_int: Dense intermediate (shaping) reward term.
        reward_suc: Success reward term (the completion bonus on the success step).
        reward_rob: Robustness reward term (usually ``robustness``).
        robustness: This step's robustness score q_rob in [0, 1].
        success: The task is accomplished: the episode terminates.
        failure: The episode cannot succeed any more (object dropped, left the
            workspace): the episode terminates without success.
        info: Extra, environment-specific info entries (may be empty).
    """

    state: np.ndarray | list[float] | tuple[float, ...]
    reward_int: float
    reward_suc: float
    reward_rob: float
    robustness: float
    success: bool
    failure: bool
    info: dict[str, Any]


class ScriptedController(Protocol):
    """A hand-written controller that shows a task is solvable before any learning.

    It reads the unwrapped environment's privileged state (positions, design) and
    returns an action in ``[-1, 1]``; ``reset`` is called after every ``env.reset``.
    """

    def reset(self, env: CodesignEnv) -> None:
        """Start a new episode of ``env`` (called after every ``env.reset``)."""
        ...

    def act(self, env: CodesignEnv) -> np.ndarray:
        """The action for ``env``'s current state, in ``[-1, 1]``."""
        ...


class CodesignEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base class of the codesign environments (see the module docstring).

    Subclasses set the class attributes ``design_space``, ``task_space``,
    ``state_dim``, ``action_dim`` and ``default_disturbance_sigma`` and implement
    :meth:`_reset_sim`, :meth:`_step_sim` and :meth:`_render_frame`.

    Args:
        w_int: Weight of the intermediate (shaping) reward term.
        w_suc: Weight of the success reward term.
        w_rob: Weight of the robustness reward term; ``0`` removes it.
        disturbance_sigma: σ_ε of the random disturbance on the object, in the
            environment's documented units; ``0`` turns it off; ``None`` takes the
            paper's value ``default_disturbance_sigma``.
        render_mode: ``None`` or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012  (gymnasium reads it per class)
        "render_modes": ["rgb_array"],
        "render_fps": 30,
    }
    #: Constructor arguments that switch off a costly q_rob computation, for callers
    #: that never read it (a w_rob = 0 training, a success-only evaluation). With them
    #: every trajectory, observation and reward is unchanged (q_rob never feeds the
    #: dynamics), and ``info["robustness"]`` and ``reward_rob`` read 0. Empty where
    #: q_rob is cheap or steers the episode; see each environment's docs.
    robustness_off_kwargs: ClassVar[Mapping[str, Any]] = MappingProxyType({})

    design_space: ClassVar[DesignSpace]
    task_space: ClassVar[TaskSpace]
    state_dim: ClassVar[int]
    action_dim: ClassVar[int]
    default_disturbance_sigma: ClassVar[float]

    def __init__(
        self,
        *,
        w_int: float = 1.0,
        w_suc: float = 1.0,
        w_rob: float = 1.0,
        disturbance_sigma: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        for name, value in (("w_int", w_int), ("w_suc", w_suc), ("w_rob", w_rob)):
            if not (
                isinstance(value, numbers.Real)
                and not isinstance(value, bool)
                and math.isfinite(value)
                and value >= 0
            ):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if disturbance_sigma is None:
            disturbance_sigma = self.default_disturbance_sigma
        if not (math.isfinite(disturbance_sigma) and disturbance_sigma >= 0):
            raise ValueError(
                f"disturbance_sigma must be a finite number >= 0, got "
                f"{disturbance_sigma!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.w_int = float(w_int)
        self.w_suc = float(w_suc)
        self.w_rob = float(w_rob)
        self.disturbance_sigma = float(disturbance_sigma)
        self.render_mode = render_mode

        n_obs = self.obs_dim()
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.action_dim,), np.float32)
        self._obs_buf = np.zeros(n_obs, dtype=np.float32)
        self.design: np.ndarray = self.design_space.low
        self.task: int | float = self.task_space.grid(2)[0]
        # Why step() must wait for a reset, or None while an episode runs.
        self._needs_reset: str | None = "before the first reset()"

    # -- layout ------------------------------------------------------------------
    @classmethod
    def obs_dim(cls) -> int:
        """Length of the observation vector."""
        return cls.state_dim + cls.design_space.dim + cls.task_space.encoding_dim

    @classmethod
    def observation_layout(cls) -> dict[str, slice]:
        """Slices of the observation: ``state``, ``design`` (unit cube), ``task``."""
        s, d = cls.state_dim, cls.design_space.dim
        return {
            "state": slice(0, s),
            "design": slice(s, s + d),
            "task": slice(s + d, s + d + cls.task_space.encoding_dim),
        }

    # -- gymnasium API -----------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - _RESET_OPTIONS
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; allowed: "
                f"{sorted(_RESET_OPTIONS)}"
            )
        design = options.get("design")
        task = options.get("task")
        # Both into locals first: a bad design or task raises with the env as it was.
        design = (
            self.design_space.sample(self.np_random)
            if design is None
            else self.design_space.validate(design)
        )
        task = (
            self.task_space.sample(self.np_random)
            if task is None
            else self.task_space.validate(task)
        )
        self.design, self.task = design, task
        s = self.state_dim
        self._obs_buf[s : s + self.design_space.dim] = self.design_space.to_unit(
            self.design
        )
        self._obs_buf[s + self.design_space.dim :] = self.task_space.encode(self.task)
        self._needs_reset = "after a reset() that raised"  # until the scene is built
        state = self._reset_sim(self.design, self.task)
        self._obs_buf[:s] = state
        self._needs_reset = None
        info = {"design": self.design.copy(), "task": self.task}
        return self._obs_buf.copy(), info

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset is not None:
            raise ResetNeeded(f"step() {self._needs_reset}: call reset() first")
        # Python floats: on a 1-6 vector this is 3x cheaper than numpy's isfinite/clip.
        values = (
            action.ravel().tolist()
            if isinstance(action, np.ndarray)
            else np.asarray(action, dtype=np.float64).ravel().tolist()
        )
        if len(values) != self.action_dim:
            raise ValueError(
                f"action must have {self.action_dim} "
                f"value{'s' if self.action_dim != 1 else ''}, got {len(values)}"
            )
        if not math.isfinite(sum(values)):  # one check for the common case
            for x in values:
                if not math.isfinite(x):
                    raise ValueError(f"action must be finite, got {action!r}")
        if min(values) < -1.0 or max(values) > 1.0:
            values = [-1.0 if x < -1.0 else 1.0 if x > 1.0 else x for x in values]
        out = self._step_sim(tuple(values))
        reward = (
            self.w_int * out.reward_int
            + self.w_suc * out.reward_suc
            + self.w_rob * out.reward_rob
        )
        self._obs_buf[: self.state_dim] = out.state
        obs = self._obs_buf.copy()
        info: dict[str, Any] = {
            "is_success": bool(out.success),
            "robustness": float(out.robustness),
            "reward_int": float(out.reward_int),
            "reward_suc": float(out.reward_suc),
            "reward_rob": float(out.reward_rob),
        }
        if out.info:
            info.update(out.info)
        terminated = bool(out.success or out.failure)
        truncated = False
        # Design and task slices are finite by validation: only the state can blow up.
        # A sum is finite iff every term is (short of an overflow near 1e308, itself a
        # blow-up); on a tuple it costs a fifth of ``obs @ obs``.
        state = out.state
        total = sum(state) if isinstance(state, tuple | list) else float(obs @ obs)
        if not math.isfinite(total + reward):
            # A blow-up: hand back a clean observation and end the episode.
            obs[:] = 0.0
            self._obs_buf[: self.state_dim] = 0.0
            reward = 0.0
            info.update(
                is_success=False,
                robustness=0.0,
                reward_int=0.0,
                reward_suc=0.0,
                reward_rob=0.0,
                physics_error=True,
            )
            terminated, truncated = False, True
            self._needs_reset = "after the episode was truncated on a physics blow-up"
        if terminated:
            self._needs_reset = "after the episode terminated"
        return obs, float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array'"
            )
            return None
        return self._render_frame()

    def scripted_controller(self) -> ScriptedController:
        """A scripted controller for this env (see :class:`ScriptedController`)."""
        raise NotImplementedError(f"{type(self).__name__} has no scripted controller")

    # -- subclass hooks ----------------------------------------------------------
    def _reset_sim(self, design: np.ndarray, task: int | float) -> np.ndarray:
        """Build or rebuild the scene for (design, task); return the state part.

        Draw every random quantity from ``self.np_random``.
        """
        raise NotImplementedError

    def _step_sim(self, action: tuple[float, ...]) -> SimStep:
        """Apply a clipped action, simulate one control step, report it.

        ``action`` is a tuple of ``action_dim`` Python floats in [-1, 1] (cheaper than
        an array on 1-6 values; convert with ``np.asarray`` where vector maths helps).
        Returning ``state`` as a tuple of floats is the fast path of the blow-up guard.
        """
        raise NotImplementedError

    def _render_frame(self) -> np.ndarray:
        """An ``H x W x 3`` uint8 frame showing the tool, the object and the goal."""
        raise NotImplementedError
