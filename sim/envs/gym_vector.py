"""``GuardingTerritory-v0`` as one Gymnasium ``VectorEnv``: ``B`` invaders in one compiled call.

``gymnasium.make_vec("GuardingTerritory-v0", num_envs=B, vectorization_mode="vector_entry_point",
**options)`` (:func:`make_vector_env`) gives :class:`GuardingTerritoryVectorEnv`, the batched
game of :mod:`sim.envs.vector` behind Gymnasium's vector API. It takes the options of
:class:`sim.envs.gymnasium.GuardingTerritoryEnv` (kinematic model, no rendering) and equals
``vectorization_mode="sync"`` with the same options, step for step: the same observations,
rewards, terminations, truncations and infos, across automatic resets (Gymnasium's default
``NEXT_STEP`` mode: the step after an episode ends starts the next one, its reward 0), with
Gymnasium's seeding (``reset(seed=S)`` seeds env ``i`` with ``S + i``). With
``backend="physics"`` it gives the robots, one worker process per game.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from sim.core.policies import GUARDS
from sim.core.rules import OUTCOME_NAMES, check_starts
from sim.core.starts import TrainingRegion
from sim.envs.gymnasium import (
    ACTION_KINDS,
    DTYPES,
    OBSERVATIONS,
    STARTS,
    action_space,
    check_action_scale,
    check_hold,
    observation_space,
    single_env_options,
    with_time_limit,
)
from sim.envs.vector import Batch
from sim.util.validate import ConfigError, check_choice, check_int, optional_module

gym = optional_module("gymnasium", "sim.envs.gym_vector", "gym")
batch_space = optional_module("gymnasium.vector.utils", "sim.envs.gym_vector", "gym").batch_space
AutoresetMode = optional_module("gymnasium.vector", "sim.envs.gym_vector", "gym").AutoresetMode

_OUTCOMES = np.array(OUTCOME_NAMES, dtype=object)
MAX_WORKERS = 64
"""Most worker processes of the robots' vector env [-]."""


class GuardingTerritoryVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` single-invader games as one ``VectorEnv`` (see the module docstring).

    Keyword arguments as :class:`sim.envs.gymnasium.GuardingTerritoryEnv`; ``threads`` the
    worker threads of the batch (default: the machine's cores).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(self, num_envs: int, *, threads: int | None = None, **options: Any) -> None:
        o = single_env_options(options)
        if o["backend"] != "kinematic":
            raise ConfigError(
                "backend: GuardingTerritoryVectorEnv plays the kinematic model; "
                "make_vector_env (the vector entry point) puts the robots in worker processes"
            )
        if o["render_mode"] is not None:
            raise ConfigError(
                f"render_mode: the vector env does not render, got {o['render_mode']!r}"
            )
        for name in ("physics", "robot_contact"):
            if o[name] is not None:  # the single env's refusal, word for word
                raise ConfigError(f"{name}: only with backend='physics'")
        config = with_time_limit(o["config"], o["time_limit"])
        guard = check_choice("guard", o["guard"], tuple(GUARDS))
        observation = check_choice("observation", o["observation"], OBSERVATIONS)
        action = check_choice("action", o["action"], ACTION_KINDS)
        action_scale = check_action_scale(action, o["action_scale"])
        dtype = check_choice("dtype", o["dtype"], DTYPES)
        hold = check_hold(o["hold"], config)
        self.start_kind = check_choice("start", o["start"], STARTS)
        starts = check_starts(config, o["invader_start"], o["guard_start"])
        region = o["region"]
        self.batch = Batch(
            num_envs,
            learn="invader",
            guard=guard,
            region=(region or TrainingRegion()) if self.start_kind == "random" else None,
            fixed_starts=(np.array([starts[0]]), np.array([starts[1]])),
            action=action,
            action_scale=action_scale,
            observation=observation,
            dtype=dtype,
            hold=hold,
            reward_k=o["reward_k"],
            reward_j=o["reward_j"],
            config=config,
            threads=threads,
        )
        self.num_envs = self.batch.num_envs
        self.config = config
        self.single_observation_space = observation_space(observation, config, dtype)
        self.single_action_space = action_space(action, action_scale)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every game (or those of ``options["reset_mask"]``); ``seed`` as Gymnasium's."""
        super().reset(seed=seed)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        games = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else seed
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed: a list must hold num_envs={self.num_envs} seeds, got {len(seeds)}"
                )
            for b, s in enumerate(seeds):
                if s is not None:
                    self.batch.reseed(b, s)
        self.batch.start(games, options)
        self.batch.started = True
        self._autoreset[games] = False
        return self.batch.observations()[:, 0], self._infos()

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One decision of every game; a game that ended at the last step starts again."""
        a = np.asarray(actions)
        if self.batch.action == "discrete" and a.shape == (self.num_envs,):
            a = a[:, None]
        obs, rewards, terminated, truncated, _ = self.batch.advance(a)
        restart = np.flatnonzero(self._autoreset)
        if restart.size:
            self.batch.start(restart)
            obs[restart] = self.batch.observations()[restart]
            rewards[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        terminated, truncated = terminated[:, 0], truncated[:, 0]
        self._autoreset = terminated | truncated
        return obs[:, 0], rewards[:, 0], terminated, truncated, self._infos()

    def _infos(self) -> dict[str, Any]:
        """The single envs' infos as a sync vector env gathers them (every key, masks true)."""
        batch = self.batch
        every = np.ones(self.num_envs, dtype=np.bool_)
        steps = batch.steps.copy()
        return {
            "outcome": _OUTCOMES[batch.status[:, 0]],
            "_outcome": every,
            "payoff": batch.payoffs[:, 0],
            "_payoff": every.copy(),
            "steps": steps,
            "_steps": every.copy(),
            "time_s": steps * self.config.dt,
            "_time_s": every.copy(),
        }

    def close_extras(self, **kwargs: Any) -> None:
        self.batch.close()


def make_vector_env(num_envs: int, **options: Any) -> gym.vector.VectorEnv:
    """The vector entry point of ``GuardingTerritory-v0``.

    The kinematic model: :class:`GuardingTerritoryVectorEnv`, every game in one compiled call.
    ``backend="physics"``: the robots, one worker process per game
    (:class:`gymnasium.vector.AsyncVectorEnv` over the single env with the same options, each
    worker on its own PyBullet world), so a deep learner trains on the robots as on the model.
    """
    if options.get("backend", "kinematic") != "physics":
        return GuardingTerritoryVectorEnv(num_envs, **options)
    from sim.envs.gymnasium import GuardingTerritoryEnv

    options.pop("threads", None)
    single_env_options(options)  # an unknown name fails here, not in a worker
    if options.get("render_mode") is not None:
        raise ConfigError("render_mode: the robots' vector env does not render; use one env")

    def make() -> GuardingTerritoryEnv:
        return GuardingTerritoryEnv(**options)

    count = check_int("num_envs", num_envs, 1, MAX_WORKERS)
    return gym.vector.AsyncVectorEnv([make] * count, context="spawn")
