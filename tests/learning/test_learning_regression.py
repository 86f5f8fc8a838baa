"""Learning itself, pinned: a short fixed-seed training of each learner ends where it did.

The pinned payoffs are **self-produced** (measured with this code at the commit that added the
test, not taken from the paper): a change that alters what the learners learn, on purpose or
not, shows up here and must be explained. Beside each pin, a check that can fail on its own:
the learner improved on its first test games.
"""

import numpy as np
import pytest

from learning.presets import preset
from learning.train.run import run_training

# (preset, epochs): final test payoff of each of 2 runs, seed 100, vs the optimal guard.
PINNED = {
    ("paper", 150): [4.83007870651122, 4.852175221136379],
    ("improved", 80): [4.0895130935604325, 4.091248455026168],
}


@pytest.mark.parametrize(("name", "epochs"), sorted(PINNED))
def test_a_short_training_learns_and_ends_at_its_pinned_payoffs(name, epochs):
    result = run_training(preset(name, guard="optimal", runs=2, epochs=epochs, seed=100))
    np.testing.assert_allclose(result.final_payoffs, PINNED[name, epochs], rtol=0, atol=1e-9)
    curves = result.curves
    # Learning: the last test games beat the first ones (FQL starts at random, the
    # actor-critic at its territory prior, 4.7).
    assert curves[:, -10:].mean() < curves[:, :10].mean() - 0.3
    assert curves[:, -10:].mean() < 5.0
