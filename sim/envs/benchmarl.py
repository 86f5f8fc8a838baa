"""The guarding game as a BenchMARL task: BenchMARL's algorithms on the batched game.

:class:`GuardingTerritoryTask` enumerates the tasks (``INVADERS_2V2``: two learning invaders
against the assignment guards ``optimal``; ``GUARDS_2V2``: two learning guards against the
``ne`` invaders; ``BOTH_2V2``: both teams learn); :meth:`GuardingTerritoryTask.get_task` gives
a :class:`GuardingTerritoryClass` whose environments are :class:`sim.envs.torchrl.
GuardingTerritoryTorchEnv` over :func:`sim.make_batch`, so an experiment's collector steps its
``num_envs`` games in one compiled call. A task's config holds :func:`sim.make_batch`'s
options (``teams``, ``learn``, ``invader``, ``guard``, ``starts``, ``hold``, ...); BenchMARL
chooses ``num_envs``, the action kind and the seed. Every task has a default config (no YAML
file needed); ``get_task(config={...})`` overrides it key by key.

Needs the ``marl`` extra (benchmarl, torchrl).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim.envs.torchrl import GuardingTerritoryTorchEnv
from sim.envs.vector import make_batch
from sim.util.validate import ConfigError, optional_module

_common = optional_module("benchmarl.environments.common", "sim.envs.benchmarl", "marl")
Task, TaskClass = _common.Task, _common.TaskClass

DEFAULTS: dict[str, dict[str, Any]] = {
    "INVADERS_2V2": {"teams": "2v2", "learn": "invader", "guard": "optimal"},
    "GUARDS_2V2": {"teams": "2v2", "learn": "guard", "invader": "ne"},
    "BOTH_2V2": {"teams": "2v2", "learn": "both"},
}
"""Each task's own options of :func:`sim.make_batch` (beside :data:`COMMON`)."""
COMMON: dict[str, Any] = {"starts": "arena", "hold": 25}
"""Options every task starts from: arena starts, a decision held 25 control periods."""
_BATCH_KEYS = ("teams", "learn", "invader", "guard", "starts", "hold", "observation", "reward_k",
               "reward_j", "threads")  # fmt: skip


class GuardingTerritoryClass(TaskClass):
    """One guarding task: its config is :func:`sim.make_batch`'s options."""

    def __init__(self, name: str, config: dict[str, Any] | None) -> None:
        unknown = sorted(set(config or {}) - set(_BATCH_KEYS))
        if unknown:
            raise ConfigError(
                f"config: unknown key {unknown[0]!r}; allowed: {', '.join(_BATCH_KEYS)}"
            )
        super().__init__(name, {**COMMON, **DEFAULTS.get(name, {}), **(config or {})})

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], Any]:
        config = dict(self.config)
        action = "continuous" if continuous_actions else "discrete"

        def make() -> GuardingTerritoryTorchEnv:
            batch = make_batch(num_envs, action=action, seed=seed, **config)
            return GuardingTerritoryTorchEnv(batch, device=str(device))

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return True

    def has_render(self, env: Any) -> bool:
        return False

    def max_steps(self, env: Any) -> int:
        """Most decisions of one game: the time limit over the hold [-]."""
        batch = env.batch
        return -(-batch.config.max_steps // batch.hold)

    def group_map(self, env: Any) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: Any) -> Any:
        return env.full_observation_spec_unbatched.clone()

    def info_spec(self, env: Any) -> None:
        return None

    def state_spec(self, env: Any) -> None:
        return None

    def action_spec(self, env: Any) -> Any:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: Any) -> None:
        return None

    @staticmethod
    def env_name() -> str:
        return "guarding_territory"


class GuardingTerritoryTask(Task):
    """The guarding tasks (see the module docstring)."""

    INVADERS_2V2 = None
    GUARDS_2V2 = None
    BOTH_2V2 = None

    @staticmethod
    def associated_class() -> type[GuardingTerritoryClass]:
        return GuardingTerritoryClass

    def get_from_yaml(self, path: str | None = None) -> GuardingTerritoryClass:
        """The task with its default config (the tasks ship no YAML file)."""
        if path is not None:
            raise ConfigError("path: the guarding tasks take a config dict, not a YAML file")
        return self.get_task(config={})
