"""Stable-Baselines3 integration: :class:`ShapingLogger`, a callback that logs the shaping.

Importing this module imports ``stable_baselines3`` (``pip install "planshape[envs]"``); nothing
else in planshape does, so ``import planshape`` needs neither SB3 nor torch.

What it records, in SB3's logger (so TensorBoard, CSV, stdout, whatever the logger writes), read
from the facts :class:`~planshape.ShapeReward` puts in each step's ``info``:

| key | value |
|---|---|
| ``planshape/shaping_mean`` | the mean shaping term F per step, over the steps since the last dump |
| ``planshape/ep_env_return_mean`` | the mean episode return of the environment's own reward |
| ``planshape/ep_shaped_return_mean`` | the mean episode return of the shaped reward (own reward + F) |
| ``planshape/ep_plan_step_max_mean`` | the mean over episodes of the highest plan step reached |
| ``planshape/episodes`` | episodes of shaped envs finished so far |

The ``ep_`` means are over the last ``stats_window_size`` episodes (SB3's own window, 100 by
default), like SB3's ``rollout/ep_rew_mean``. They are recorded when an episode ends, so they
are present from the first dump after the first episode. ``ep_plan_step_max_mean`` is recorded
only for potentials that report ``plan_step`` (plan potentials); an episode none of whose
states after the start was on the plan counts as step 0 (the start).

The returns are sums of the rewards ShapeReward saw and gave, undiscounted: wrappers outside
ShapeReward that change the reward (``VecNormalize``, reward scaling) are not in them.
"""

from __future__ import annotations

import math
import warnings
from collections import deque
from typing import Any

from planshape.errors import ConfigurationError, MissingDependencyError
from planshape.wrappers import shape_reward as _shape_reward
from planshape.wrappers.shape_reward import ShapeReward, find_shape_reward

try:
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecEnvWrapper
except ImportError as exc:  # the optional extra is missing: say which one
    raise MissingDependencyError(
        f"planshape.wrappers.sb3 needs stable-baselines3, which is not importable here ({exc}); "
        'install it with: pip install "planshape[envs]"'
    ) from exc

#: The info key ShapeReward puts its facts under (ShapeReward's own constant where it defines one;
#: releases without it put the facts in top-level keys, which :func:`shaping_facts` also reads).
INFO_KEY: str = getattr(_shape_reward, "INFO_KEY", "planshape")

_PREFIX = "planshape/"


def shaping_facts(info: Any) -> dict | None:
    """ShapeReward's facts in one step's ``info``, or ``None`` when the step was not shaped.

    Reads ``info["planshape"]``; an ``info`` without it but with the flat keys ``env_reward``
    and ``shaping`` (ShapeReward's earlier layout) is read as it is.
    """
    if not isinstance(info, dict):
        return None
    facts = info.get(INFO_KEY)
    if isinstance(facts, dict):
        return facts
    if "env_reward" in info and "shaping" in info:
        return info
    return None


def shaping_gammas(venv: Any) -> list[float | None]:
    """The discount of each env's ShapeReward in an SB3 VecEnv; ``None`` for an env without one.

    For envs in this process (``DummyVecEnv``, under any ``VecEnvWrapper``) the ShapeReward
    itself is found by unwrapping. For envs in other processes (``SubprocVecEnv``) the envs
    that contain a ShapeReward are asked for ``gamma``, which gymnasium looks up from the
    outermost wrapper inwards: a wrapper with its own ``gamma`` outside the ShapeReward
    (e.g. gymnasium's ``NormalizeReward``) answers in its place.
    """
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    envs = getattr(base, "envs", None)
    if isinstance(envs, list) and len(envs) == venv.num_envs:
        return [None if (s := find_shape_reward(env)) is None else s.gamma for env in envs]
    shaped = venv.env_is_wrapped(ShapeReward)
    indices = [i for i, s in enumerate(shaped) if s]
    values = venv.get_attr("gamma", indices=indices) if indices else []
    out: list[float | None] = [None] * venv.num_envs
    for i, value in zip(indices, values):
        out[i] = float(value)
    return out


class ShapingLogger(BaseCallback):
    """Logs the shaping of :class:`~planshape.ShapeReward` envs to SB3's logger (see the module's table).

    Use: ``model.learn(total_timesteps, callback=ShapingLogger())``. At the start of training
    it checks that some env of ``model.get_env()`` is shaped (else ConfigurationError) and
    warns, once, when ``model.gamma`` differs from a ShapeReward's ``gamma`` (shaping keeps
    the optimal policies only for the learner's own discount: pass ``gamma=model.gamma``).

    Args:
        stats_window_size: how many recent episodes the ``ep_`` means are over; ``None`` takes
            the model's (SB3's ``stats_window_size``, 100 by default).
        verbose: SB3's verbosity (0: silent).

    Raises:
        ConfigurationError: a bad ``stats_window_size``; at the start of training, no env is
            shaped; during it, an algorithm that gives callbacks no ``infos`` and ``dones``.
    """

    def __init__(self, stats_window_size: int | None = None, verbose: int = 0) -> None:
        if stats_window_size is not None and (
            isinstance(stats_window_size, bool) or not isinstance(stats_window_size, int) or stats_window_size < 1
        ):
            raise ConfigurationError(
                f"stats_window_size must be a positive int or None (the model's), got {stats_window_size!r}"
            )
        super().__init__(verbose=verbose)
        self.stats_window_size = stats_window_size
        self.episodes = 0
        self._warned_gamma = False
        self._env_returns: deque[float] = deque()
        self._shaped_returns: deque[float] = deque()
        self._plan_steps: deque[int] = deque()
        self._env_acc: list[float] = []
        self._shaped_acc: list[float] = []
        self._step_acc: list[int | None] = []
        self._has_plan_step: list[bool] = []

    def _on_training_start(self) -> None:
        window = self.stats_window_size or int(getattr(self.model, "_stats_window_size", 100))
        for buffer in ("_env_returns", "_shaped_returns", "_plan_steps"):
            setattr(self, buffer, deque(getattr(self, buffer), maxlen=window))
        n = self.training_env.num_envs
        # As SB3 does for its own episode buffer: learn(reset_num_timesteps=True) resets the envs (and
        # num_timesteps to 0), so episodes start afresh; otherwise the envs' current episodes go on.
        if self.model.num_timesteps == 0 or len(self._env_acc) != n:
            self.episodes = 0
            for buffer in (self._env_returns, self._shaped_returns, self._plan_steps):
                buffer.clear()
            self._env_acc, self._shaped_acc = [0.0] * n, [0.0] * n
            self._step_acc, self._has_plan_step = [None] * n, [False] * n
        gammas = shaping_gammas(self.training_env)
        shaped = [g for g in gammas if g is not None]
        if not shaped:
            raise ConfigurationError(
                f"ShapingLogger found no ShapeReward in any of the {n} env(s) of the model's VecEnv; shape each env "
                "(planshape.shape_env or ShapeReward) inside the VecEnv, or drop the callback"
            )
        model_gamma = float(getattr(self.model, "gamma", math.nan))
        differ = sorted({g for g in shaped if not math.isclose(g, model_gamma, rel_tol=0.0, abs_tol=1e-12)})
        if differ and not self._warned_gamma:
            self._warned_gamma = True
            warnings.warn(
                f"the model discounts with gamma={model_gamma!r} but ShapeReward shapes with gamma="
                f"{', '.join(map(repr, differ))}: potential-based shaping keeps the optimal policies only for the "
                "learner's own discount; shape with gamma=model.gamma. This warning is shown once",
                UserWarning,
                stacklevel=2,
            )

    def _on_step(self) -> bool:
        infos = self.locals.get("infos")
        dones = self.locals.get("dones")
        if infos is None or dones is None:
            raise ConfigurationError(
                f"ShapingLogger reads the step's infos and dones, which {type(self.model).__name__} does not give "
                f"its callbacks (locals: {sorted(self.locals)})"
            )
        for i, info in enumerate(infos):
            facts = shaping_facts(info)
            if facts is None:
                continue
            shaping = float(facts["shaping"])
            env_reward = float(facts["env_reward"])
            self.logger.record_mean(_PREFIX + "shaping_mean", shaping)
            self._env_acc[i] += env_reward
            self._shaped_acc[i] += env_reward + shaping
            if "plan_step" in facts:
                self._has_plan_step[i] = True
                step = facts["plan_step"]
                # -1 is off the plan (None in older releases).
                if step is not None and step >= 0 and (self._step_acc[i] is None or step > self._step_acc[i]):
                    self._step_acc[i] = int(step)
            if dones[i]:
                self._end_episode(i)
        return True

    def _end_episode(self, i: int) -> None:
        self.episodes += 1
        self._env_returns.append(self._env_acc[i])
        self._shaped_returns.append(self._shaped_acc[i])
        record = self.logger.record
        record(_PREFIX + "ep_env_return_mean", sum(self._env_returns) / len(self._env_returns))
        record(_PREFIX + "ep_shaped_return_mean", sum(self._shaped_returns) / len(self._shaped_returns))
        if self._has_plan_step[i]:
            self._plan_steps.append(self._step_acc[i] if self._step_acc[i] is not None else 0)
            record(_PREFIX + "ep_plan_step_max_mean", sum(self._plan_steps) / len(self._plan_steps))
        record(_PREFIX + "episodes", self.episodes)
        self._env_acc[i] = self._shaped_acc[i] = 0.0
        self._step_acc[i], self._has_plan_step[i] = None, False


__all__ = ["INFO_KEY", "ShapingLogger", "shaping_facts", "shaping_gammas"]
