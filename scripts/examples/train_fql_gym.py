"""Train the project's learning invaders (FQL, the actor-critic) through the Gymnasium interface.

The paper's train-test study (Algorithm 2) for one simulation, written as a plain Gymnasium
loop: ``gymnasium.make("GuardingTerritory-v0", action="continuous")`` is the world; the
learner sees only the environment's observations (the paper's inputs theta, d1, d2) and
rewards (eq. 12) and uses the FQL step functions of :mod:`learning.fql`. Epoch ``j`` is one
training game from the paper's training region with the learning factors of eq. (13), then one
greedy test game from the test starts.

It reproduces ``learning.train.run.run_simulation`` (the compiled native loop) bit for bit: same
test payoffs, same Q-table, for the same seed. Two things make that so:

- Algorithm 2 draws the training starts and the learner's exploration from one stream, so
  the environment is handed the learner's generator (``env.np_random = rng``) and draws the
  random starts from it; the stream is the one ``run_training`` gives simulation ``run_index``.
- The native loop ends a game's bootstrapping at timeout as well as at capture or reaching
  ("Q* taken as 0 when the step ended the game", docs/rules.md §3), so ``done`` here is
  ``terminated or truncated``.

The actor-critic (``--preset improved``) reads the ``state`` observation (both poses: its
critic sees the invader's heading) and adds the environment's rewards over each held decision;
it runs the step functions of :mod:`learning.facl` and is compared with the native loop the
same way.

    python scripts/examples/train_fql_gym.py --epochs 400 --guard optimal --seed 0 \
        [--preset P] [--compare]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import sim.envs.gymnasium  # noqa: F401  (registers GuardingTerritory-v0)
from learning.cli.common import non_negative_int, positive_int, script_parser
from learning.facl import ACFactors, FACLConfig, decide, new_ac_workspace, reset_ac_workspace
from learning.facl import temporal_difference as ac_temporal_difference
from learning.fql import (
    DRAW_BLOCK,
    StepFactors,
    act_on_rules,
    greedy_value,
    new_workspace,
    top_up,
    update_rules,
)
from learning.fuzzy import default_rule_base, fire_rules
from learning.presets import PRESETS, preset
from learning.train.config import TrainingConfig
from learning.train.run import run_simulation
from sim.core.config import GameConfig
from sim.envs.gymnasium import ENV_ID


class FQLAgent:
    """The fuzzy Q-learner driven by observations ``(theta, d1, d2)`` (paper Algorithm 1).

    ``q`` is updated in place; every random number comes from ``rng``.
    """

    def __init__(self, q: np.ndarray, rng: np.random.Generator) -> None:
        self.q = q
        self.rng = rng
        self.rb = default_rule_base()
        self.ws = new_workspace()
        self.n = 0
        self.q_taken = 0.0

    def begin_game(self) -> None:
        # Each game starts with no buffered uniforms, as the native loop does.
        self.ws.cursor[0] = DRAW_BLOCK

    def act(self, obs: np.ndarray, f: StepFactors) -> float:
        """This step's heading ``U`` [rad] (eqs. 4-6)."""
        ws = self.ws
        top_up(self.rng, ws)
        self.n = fire_rules(float(obs[0]), float(obs[1]), float(obs[2]), self.rb, ws.idx, ws.w)
        heading, self.q_taken = act_on_rules(self.q, self.rb, f, ws, self.n)
        return heading

    def learn(self, r: float, next_obs: np.ndarray, done: bool, f: StepFactors) -> None:
        """Temporal difference (eq. 8) with ``Q*(x_{t+1})`` (eq. 7); update the rules (eq. 9)."""
        ws = self.ws
        q_next = 0.0
        if not done:
            theta, d1, d2 = (float(v) for v in next_obs)
            m = fire_rules(theta, d1, d2, self.rb, ws.idx_next, ws.w_next)
            q_next = greedy_value(self.q, ws.idx_next, ws.w_next, m)
        update_rules(self.q, f, ws, self.n, self.q_taken, r, q_next)


class ACAgent:
    """The fuzzy actor-critic driven by ``state`` observations (both poses) and rewards.

    ``actor`` and ``critic`` are updated in place; the exploration draws from ``rng``.
    """

    def __init__(self, config: FACLConfig, rng: np.random.Generator) -> None:
        self.rb = default_rule_base()
        self.actor, self.critic = config.new_tables(self.rb)
        self.q = self.actor  # the main table, as TrainResult calls it
        self.rng = rng
        self.ws = new_ac_workspace(self.rb.n_rules, config.heading_sets)
        self.p = GameConfig().kernel()
        self.step = 0

    def begin_game(self) -> None:
        reset_ac_workspace(self.ws)
        self.step = 0

    def act(self, obs: np.ndarray, f: ACFactors) -> float:
        """The held heading ``U'`` [rad]: a new decision every ``f.hold`` steps."""
        if self.step % f.hold == 0:
            ix, iy, iphi, gx, gy, _ = (float(v) for v in obs)
            learning = f.actor_rate > 0.0 or f.critic_rate > 0.0
            args = (self.actor, self.critic, self.rb, f, ix, iy, iphi, gx, gy, self.p)
            decide(*args, self.ws, self.rng, learning)
        self.step += 1
        return float(self.ws.state[3])

    def learn(self, r: float, next_obs: np.ndarray, done: bool, f: ACFactors) -> None:
        """Add the step's reward to the held decision; settle it when the game ended."""
        self.ws.state[1] += r
        if done and self.ws.state[2] != 0.0:
            ac_temporal_difference(self.actor, self.critic, f, self.ws, 0.0)


def _learns(f: StepFactors | ACFactors) -> bool:
    return f.alpha > 0.0 if isinstance(f, StepFactors) else f.critic_rate > 0.0


def play(env: gym.Env, agent, f: StepFactors | ACFactors, start: str) -> tuple[float, str, int]:
    """One game; learns when ``f`` has a step size. Returns ``(payoff [units], outcome, steps)``."""
    obs, info = env.reset(options={"start": start})
    agent.begin_game()
    done = False
    while not done:
        heading = agent.act(obs, f)
        obs_next, r, terminated, truncated, info = env.step(np.array([heading]))
        done = terminated or truncated
        if _learns(f):
            agent.learn(float(r), obs_next, done, f)
        obs = obs_next
    return info["payoff"], info["outcome"], info["steps"]


@dataclass
class TrainResult:
    """The learning curve and the final table of one simulation."""

    test_payoffs: np.ndarray
    """Test payoff after each epoch [units]."""
    test_outcomes: list[str]
    """Outcome of each test game."""
    q: np.ndarray
    """Final Q-table ``(225, 8)``, or the actor-critic's actor ``(225,)``."""
    steps: int
    """Control steps played, training and test [-]."""
    wall_s: float
    """Wall time [s]."""


def study_config(guard: str, epochs: int, seed: int, preset_name: str, run_index: int):
    """The study whose simulation ``run_index`` this script reproduces."""
    return preset(preset_name, guard=guard, epochs=epochs, seed=seed, runs=run_index + 1)


def run(
    epochs: int = 3,
    seed: int = 0,
    guard: str = "optimal",
    preset_name: str = "paper",
    run_index: int = 0,
) -> TrainResult:
    """Train one simulation through Gymnasium; ``territory train`` settings and seeding."""
    config: TrainingConfig = study_config(guard, epochs, seed, preset_name, run_index)
    stream = np.random.SeedSequence(config.seed).spawn(config.runs)[run_index]
    rng = np.random.Generator(np.random.PCG64(stream))
    env = gym.make(
        ENV_ID,
        guard=config.guard,
        action="continuous",
        region=config.region,
        invader_start=config.test_invader,
        guard_start=config.test_guard,
        reward_k=config.fql.reward_k if config.learner == "fql" else config.facl.reward_k,
        reward_j=config.fql.reward_j if config.learner == "fql" else config.facl.reward_j,
        observation="fuzzy" if config.learner == "fql" else "state",
    )
    env.np_random = rng  # one stream for starts and learner, as in Algorithm 2
    agent = (
        FQLAgent(np.zeros((225, 8)), rng) if config.learner == "fql" else ACAgent(config.facl, rng)
    )
    payoffs, outcomes, steps = np.zeros(epochs), [], 0
    start = time.perf_counter()
    try:
        for j in range(epochs):
            steps += play(env, agent, config.factors(j), "random")[2]
            payoffs[j], outcome, n = play(env, agent, config.greedy(), "fixed")
            outcomes.append(outcome)
            steps += n
    finally:
        env.close()
    return TrainResult(payoffs, outcomes, agent.q, steps, time.perf_counter() - start)


def native(
    epochs: int = 3,
    seed: int = 0,
    guard: str = "optimal",
    preset_name: str = "paper",
    run_index: int = 0,
):
    """The same simulation on the native compiled loop (``learning.train.invader``)."""
    config = study_config(guard, epochs, seed, preset_name, run_index)
    stream = np.random.SeedSequence(config.seed).spawn(config.runs)[run_index]
    return run_simulation(config, run_index, stream)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--epochs", type=positive_int, default=400, help="training epochs")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="root seed of the study")
    parser.add_argument(
        "--guard",
        choices=("optimal", "irrational"),
        default="optimal",
        help="the guard trained and tested against",
    )
    parser.add_argument(
        "--preset", choices=sorted(PRESETS), default="paper", help="the learner's settings"
    )
    parser.add_argument(
        "--run-index",
        type=non_negative_int,
        default=0,
        help="simulation index in the study (its random stream)",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="also run the native loop and say whether the tables are identical",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    kwargs = dict(
        epochs=args.epochs,
        seed=args.seed,
        guard=args.guard,
        preset_name=args.preset,
        run_index=args.run_index,
    )
    result = run(**kwargs)
    print(
        f"gymnasium: {args.epochs} epochs vs {args.guard}, {result.steps} steps in "
        f"{result.wall_s:.1f} s; final test payoff {result.test_payoffs[-1]:.4f} "
        f"({result.test_outcomes[-1]})"
    )
    if args.compare:
        ref = native(**kwargs)
        same = np.array_equal(ref.test_payoffs, result.test_payoffs) and np.array_equal(
            ref.q, result.q
        )
        print(f"native:    final test payoff {ref.test_payoffs[-1]:.4f}; identical: {same}")


if __name__ == "__main__":
    main()
