"""The batched game as a TorchRL ``EnvBase``: multi-agent groups ``invaders`` and ``guards``.

:class:`GuardingTerritoryTorchEnv` puts a :class:`sim.envs.vector.Batch` behind TorchRL's
multi-agent conventions (those of its VMAS and PettingZoo wrappers), so that TorchRL's losses
and BenchMARL's algorithms (:mod:`sim.envs.benchmarl`) train on ``B`` games per call:

- **Groups**: the learning invaders are the group ``invaders`` and the learning guards the
  group ``guards`` (:attr:`~GuardingTerritoryTorchEnv.group_map` names their agents), each a
  sub-tensordict of shape ``(B, agents)`` with ``observation`` ``(B, k, D)``, ``action``
  (continuous: ``(B, k, 1)`` in ``[-1, 1]``, the heading ``pi a`` [rad]; discrete: ``(B, k)``
  indices into the eight headings) and ``reward`` ``(B, k, 1)`` (eq. 12 for an invader, minus
  the mean of the playing invaders' rewards for a guard).
- **Ends**: every agent has its own ``done``, ``terminated`` and ``truncated`` ``(B, k, 1)`` (an
  invader ends when captured or reaching, the guards when no invader plays, everyone at the
  time limit); the root ``done`` ``(B, 1)`` is the game's end (``truncated`` when it ran out of
  time). An invader that finished while its team plays on stays done and is paid 0.
- **Resets**: no automatic reset in ``step``: TorchRL's rollouts and collectors call ``reset``
  with the ``_reset`` mask of the games that ended, and only those start again (from their
  own generators); a group's ``_reset`` of agents whose game plays on changes nothing (the
  agents stay done, hence ``allow_done_after_reset``).
- **Seeds**: ``set_seed(S)`` gives game ``b`` the generator ``numpy.random.default_rng(S + b)``,
  as :func:`sim.make_batch` does.

Needs the ``marl`` extra (torchrl).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.envs.vector import Batch, make_batch
from sim.util.validate import check_int, optional_module

torch = optional_module("torch", "sim.envs.torchrl", "marl")
tensordict = optional_module("tensordict", "sim.envs.torchrl", "marl")
specs = optional_module("torchrl.data", "sim.envs.torchrl", "marl")
EnvBase = optional_module("torchrl.envs", "sim.envs.torchrl", "marl").EnvBase

GROUPS = ("invaders", "guards")
"""The multi-agent groups, in the order of the batch's agent axis."""
_ENDS = ("done", "terminated", "truncated")


class GuardingTerritoryTorchEnv(EnvBase):
    """``batch.num_envs`` games as one TorchRL env (see the module docstring)."""

    def __init__(self, batch: Batch, device: str = "cpu") -> None:
        super().__init__(
            batch_size=torch.Size([batch.num_envs]), device=device, allow_done_after_reset=True
        )
        self.batch = batch
        invaders = [a for a in batch.agents if a.startswith("invader")]
        guards = [a for a in batch.agents if a.startswith("guard")]
        self.group_map: dict[str, list[str]] = {
            g: names for g, names in zip(GROUPS, (invaders, guards), strict=True) if names
        }
        """The agents of each group (``invader_i``, ``guard_g``), in the batch's order."""
        edges = np.cumsum([0] + [len(v) for v in self.group_map.values()])
        self._slices = {
            g: slice(int(lo), int(hi))
            for g, lo, hi in zip(self.group_map, edges[:-1], edges[1:], strict=True)
        }
        self._terminated = np.zeros((batch.num_envs, batch.num_agents), dtype=np.bool_)
        self._truncated = self._terminated.copy()
        self._make_specs()

    def _make_specs(self) -> None:
        b, d = self.batch.num_envs, self.batch.obs_size
        obs_dtype = torch.float32 if self.batch.dtype == np.float32 else torch.float64
        observation = specs.Composite(shape=(b,), device=self.device)
        action = specs.Composite(shape=(b,), device=self.device)
        reward = specs.Composite(shape=(b,), device=self.device)
        done = specs.Composite(
            {key: specs.Categorical(2, (b, 1), dtype=torch.bool) for key in _ENDS},
            shape=(b,),
            device=self.device,
        )
        for group, names in self.group_map.items():
            k = len(names)
            if self.batch.action == "discrete":
                act = specs.Categorical(8, (b, k), dtype=torch.int64)
            elif self.batch.action_scale == "unit":
                act = specs.Bounded(-1.0, 1.0, (b, k, 1), dtype=torch.float32)
            else:
                act = specs.Bounded(-np.pi, np.pi, (b, k, 1), dtype=torch.float64)
            observation[group] = specs.Composite(
                observation=specs.Unbounded((b, k, d), dtype=obs_dtype), shape=(b, k)
            )
            action[group] = specs.Composite(action=act, shape=(b, k))
            reward[group] = specs.Composite(
                reward=specs.Unbounded((b, k, 1), dtype=torch.float32), shape=(b, k)
            )
            done[group] = specs.Composite(
                {key: specs.Categorical(2, (b, k, 1), dtype=torch.bool) for key in _ENDS},
                shape=(b, k),
            )
        self.full_observation_spec = observation
        self.full_action_spec = action
        self.full_reward_spec = reward
        self.full_done_spec = done

    # -- EnvBase ------------------------------------------------------------------------------

    def _reset(self, td: Any = None, **kwargs: Any) -> Any:
        games = self._games_to_reset(td)
        if games is None or not self.batch.started:
            self.batch.reset()
            games = np.arange(self.batch.num_envs)
        elif games.size:
            self.batch.start(games)
        self._terminated[games] = False
        self._truncated[games] = False
        return self._output(self.batch.observations(), None)

    def _step(self, td: Any) -> Any:
        parts = [td.get((g, "action")).detach().cpu().numpy() for g in self.group_map]
        obs, rewards, terminated, truncated, _ = self.batch.advance(np.concatenate(parts, axis=1))
        self._terminated |= terminated
        self._truncated |= truncated
        return self._output(obs, rewards)

    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            return
        seed = check_int("seed", seed, 0)
        for b in range(self.batch.num_envs):
            self.batch.reseed(b, seed + b)

    def close(self, **kwargs: Any) -> None:
        self.batch.close()
        super().close(**kwargs)

    # -- internals ----------------------------------------------------------------------------

    def _games_to_reset(self, td: Any) -> np.ndarray | None:
        """The games a ``_reset`` mask starts again, or ``None`` for all of them."""
        if td is None:
            return None
        root = td.get("_reset", None)
        if root is not None:
            return np.flatnonzero(root.reshape(-1).cpu().numpy())
        masks = [td.get((g, "_reset"), None) for g in self.group_map]
        if all(m is None for m in masks):
            return None
        # Agents alone cannot start again: a game does when it is over and one of its
        # agents asks.
        asked = np.zeros(self.batch.num_envs, dtype=np.bool_)
        for m in masks:
            if m is not None:
                asked |= m.reshape(self.batch.num_envs, -1).cpu().numpy().any(axis=1)
        return np.flatnonzero(asked & self.batch.over)

    def _output(self, obs: np.ndarray, rewards: np.ndarray | None) -> Any:
        b = self.batch.num_envs
        over = self.batch.over.copy()
        timed_out = over & self._truncated.any(axis=1)
        done = self._terminated | self._truncated
        source: dict[str, Any] = {
            "done": torch.from_numpy(over.reshape(b, 1)),
            "terminated": torch.from_numpy((over & ~timed_out).reshape(b, 1)),
            "truncated": torch.from_numpy(timed_out.reshape(b, 1)),
        }
        for group, part in self._slices.items():
            k = part.stop - part.start
            fields: dict[str, Any] = {"observation": torch.from_numpy(obs[:, part].copy())}
            if rewards is not None:
                fields["reward"] = torch.from_numpy(
                    rewards[:, part].astype(np.float32).reshape(b, k, 1)
                )
            for key, flags in zip(_ENDS, (done, self._terminated, self._truncated), strict=True):
                fields[key] = torch.from_numpy(flags[:, part].copy().reshape(b, k, 1))
            source[group] = tensordict.TensorDict(fields, batch_size=(b, k), device=self.device)
        return tensordict.TensorDict(source, batch_size=(b,), device=self.device)


def make_torchrl_env(num_envs: int, device: str = "cpu", **options: Any) -> Any:
    """``num_envs`` games as a TorchRL env; ``options`` are :func:`sim.make_batch`'s."""
    return GuardingTerritoryTorchEnv(make_batch(num_envs, **options), device=device)
