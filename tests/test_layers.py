"""The layers run one way: the world (sim) stands without the learner above it."""

import subprocess
import sys


def test_importing_sim_and_its_environments_imports_nothing_from_learning():
    code = (
        "import sys, sim, sim.backends, sim.game, sim.physics, sim.physics.view, sim.envs, "
        "sim.pz_env\n"
        "print(sorted(m for m in sys.modules if m == 'learning' or m.startswith('learning.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_learner_imports_nothing_from_the_experiments_or_the_cli():
    code = (
        "import sys, learning.fql, learning.kernel, learning.qtable, learning.training\n"
        "print(sorted(m for m in sys.modules if m.startswith(('learning.experiments', "
        "'learning.cli'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
