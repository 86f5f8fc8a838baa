"""The layers run one way: each layer stands without the ones above it."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("modules", "above"),
    [
        (
            "sim, sim.registry, sim.core.game, sim.physics, sim.physics.view, "
            "sim.envs.gymnasium, sim.envs.pettingzoo, "
            "sim.team.assignment, sim.team.rules, sim.team.game, sim.plotting",
            ("learning",),
        ),
        (
            "learning.fql, learning.kernels.pair, learning.qtable, learning.train.invader",
            ("learning.experiments", "learning.cli"),
        ),
    ],
)
def test_a_layer_imports_nothing_from_the_layers_above(modules, above):
    code = (
        f"import sys, {modules}\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] == 'learning' and "
        f"any(m == a or m.startswith(a + '.') for a in {above!r})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
