"""A policy a deep RL library saved, played as the toolkit's tables are.

``scripts/examples/train_sb3.py`` trains an invader with Stable-Baselines3 (PPO or SAC) through the
Gymnasium environment and saves it as ``ALGO-seedS.zip`` beside ``ALGO-seedS.json`` (its
record: the algorithm, the ``hold`` it decided at, the budget). :func:`load_deep_policy` reads
that pair; :meth:`DeepPolicy.greedy_invader` gives a :class:`sim.core.policies.Policy`, so a saved
network plays wherever a table does: in ``territory league`` (against any guard, analytic or
learned, on either backend) and in :func:`learning.experiments.judge.evaluate.evaluate_table` (the
robots and the model with the robots' start jitter, the very games a table plays).

The network sees what it saw in training (:data:`DEEP_ENV`: float32 ``(theta, d1, d2)``)
and its action, the heading ``pi a`` [rad], is held for ``hold`` control periods, as the
environment's ``hold`` option holds it; a test checks that a game played so equals the game
played through the environment step by step.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.core.config import GameConfig
from sim.core.kinematics import steer
from sim.core.policies import GameState
from sim.util.validate import ConfigError

DEEP_ALGOS = ("ppo", "sac")
"""The Stable-Baselines3 algorithms a saved policy may be of."""

INSTALL = "pip install .[deep]"
"""How to install the optional deep RL dependencies."""

DEEP_ENV: dict[str, Any] = {
    "observation": "fuzzy",
    "action": "continuous",
    "action_scale": "unit",
    "dtype": "float32",
}
"""The environment options deep RL libraries expect: float32 ``(theta, d1, d2)`` observations,
a float32 ``Box(-1, 1)`` action standing for the heading ``pi a`` [rad]."""

Predict = Callable[[np.ndarray], Any]
"""A policy: an observation to an action of the environment's action space."""

_TORCH = threading.Lock()
# One network call at a time: torch calls from two threads at once (a league plays its pairs
# on threads) were seen to change an action, and so a game, in the last digits.


def require_sb3() -> Any:
    """The ``stable_baselines3`` module, or a one-line :class:`ConfigError` with the install."""
    try:
        import stable_baselines3
    except ImportError:
        raise ConfigError(
            f"a saved deep RL policy needs the optional dependency stable-baselines3: {INSTALL}"
        ) from None
    return stable_baselines3


def sb3_class(algo: str) -> Any:
    """The Stable-Baselines3 class of ``algo`` (:data:`DEEP_ALGOS`)."""
    sb3 = require_sb3()
    return {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]


class HeldInvader:
    """An invader that asks ``predict`` for a heading every ``hold`` control periods.

    Between decisions it steers to the last heading, as the environment does with ``hold``.
    """

    def __init__(
        self,
        predict: Predict,
        config: GameConfig,
        hold: int = 1,
        options: dict[str, Any] | None = None,
    ) -> None:
        from sim.envs.gymnasium import check_action_scale

        o = {**DEEP_ENV, **(options or {})}
        self._predict = predict
        self._config = config
        self._p = config.kernel()
        self._hold = hold
        self._kind = o["observation"]
        self._action = o["action"]
        self._scale = check_action_scale(self._action, o["action_scale"])
        self._dtype = o["dtype"]
        self._left = 0
        self._heading = 0.0

    def reset(self) -> None:
        self._left = 0

    def command(self, state: GameState) -> float:
        """Turn-rate command [rad/s] towards the held heading."""
        from sim.envs.gymnasium import as_dtype, heading_of, observe

        if self._left == 0:
            obs = as_dtype(observe(self._kind, state, self._config), self._dtype)
            self._heading = heading_of(self._action, self._predict(obs), self._scale)
            self._left = self._hold
        self._left -= 1
        p = self._p
        return steer(self._heading, state.invader.phi, p.max_turn_rate, p.dt)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        pass


@dataclass(frozen=True)
class DeepPolicy:
    """A saved deep RL invader: its file, algorithm, decision hold and training record."""

    path: Path
    """The saved policy (``.zip``)."""
    algo: str
    """``ppo`` or ``sac``."""
    hold: int
    """Control periods (10 ms each) a decision is held."""
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    """The training record saved beside it (``ALGO-seedS.json``)."""
    _model: list[Any] = field(default_factory=list, compare=False, repr=False)

    @property
    def learner(self) -> str:
        """The algorithm's name, as a table's ``learner`` names its learner."""
        return self.algo

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The network's deterministic action for ``obs``."""
        with _TORCH:
            if not self._model:
                import torch

                cls = sb3_class(self.algo)
                torch.set_num_threads(1)
                self._model.append(cls.load(self.path, device="cpu"))
            return self._model[0].predict(obs, deterministic=True)[0]

    def greedy_invader(
        self, config: GameConfig, rng: np.random.Generator | None = None, compiled: bool = True
    ) -> HeldInvader:
        """The policy as a player (``rng`` and ``compiled`` unused: a network has no ties)."""
        return HeldInvader(self.predict, config, self.hold)

    def digest(self) -> bytes:
        """The saved file's bytes and hold, for keys of cached games."""
        return self.path.read_bytes() + f"hold={self.hold}".encode()

    def __getstate__(self) -> dict[str, Any]:
        # The loaded network stays behind: a worker process loads it again from the file.
        return {**self.__dict__, "_model": []}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)


@dataclass(frozen=True)
class PredictPolicy:
    """Any ``predict(obs) -> action`` played as an invader, through the options it sees.

    A stand-in for a network in the tests, or a hand-written policy.
    """

    predict: Predict
    hold: int = 1
    options: dict[str, Any] = field(default_factory=lambda: dict(DEEP_ENV))
    learner: str = "predict"

    def greedy_invader(
        self, config: GameConfig, rng: np.random.Generator | None = None, compiled: bool = True
    ) -> HeldInvader:
        """The policy as a player (``rng`` and ``compiled`` unused)."""
        return HeldInvader(self.predict, config, self.hold, self.options)

    def digest(self) -> bytes:
        """What names it in keys of cached games (the function's qualified name and hold)."""
        name = getattr(self.predict, "__qualname__", repr(self.predict))
        return f"{name}:{self.hold}:{sorted(self.options.items())}".encode()


Network = DeepPolicy | PredictPolicy
"""An invader that decides from an environment observation (not a table of the toolkit's)."""


def record_path(path: Path) -> Path:
    """The training record saved beside a policy file (``ALGO-seedS.json``)."""
    return Path(path).with_suffix(".json")


def load_deep_policy(path: str | Path, field_name: str = "policy") -> DeepPolicy:
    """Read a saved policy and its record; a one-line :class:`ConfigError` names the misfit."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{field_name}: no such policy file {path}")
    rec = record_path(path)
    try:
        meta = json.loads(rec.read_text())
    except (OSError, ValueError):
        raise ConfigError(
            f"{field_name}: {path} needs its record {rec.name} beside it "
            "(scripts/examples/train_sb3.py writes both): the algorithm and the hold it decided at"
        ) from None
    algo, hold = meta.get("algo"), meta.get("hold")
    if algo not in DEEP_ALGOS:
        raise ConfigError(f"{field_name}: {rec}: algo must be one of {', '.join(DEEP_ALGOS)}")
    if not isinstance(hold, int) or hold < 1:
        raise ConfigError(f"{field_name}: {rec}: hold must be an integer >= 1, got {hold!r}")
    require_sb3()
    return DeepPolicy(path, algo, hold, meta)
