"""The presets and the seeds they were chosen on: every reported figure is held out."""

import pytest

from learning.experiments.online.replicates import replicate_seeds
from learning.presets import (
    EVALUATION_SEED,
    EVALUATION_SEEDS,
    PRESETS,
    TUNING,
    check_held_out,
    preset,
    tuning_seeds,
)


def test_every_preset_declares_how_it_was_chosen():
    assert set(PRESETS) <= set(TUNING)
    assert TUNING["paper"].seeds == ()
    for name, tuning in TUNING.items():
        assert tuning.kind in ("training", "session"), name
        assert bool(tuning.seeds) == bool(tuning.search), name


def test_evaluation_seeds_are_disjoint_from_every_search():
    assert EVALUATION_SEED == EVALUATION_SEEDS[0]
    assert not set(EVALUATION_SEEDS) & tuning_seeds("training")
    assert not set(EVALUATION_SEEDS) & tuning_seeds("session")
    assert all(s < min(EVALUATION_SEEDS) for s in tuning_seeds("training"))
    # Replicate sessions draw their seeds from the root: none may be a tuning session's.
    for root in EVALUATION_SEEDS:
        assert not set(replicate_seeds(root, 10)) & tuning_seeds("session")


def test_check_held_out_names_the_settings_a_seed_tuned():
    assert check_held_out(EVALUATION_SEED) == []
    assert check_held_out(0) == ["tuned-fql"]
    assert check_held_out(12) == ["improved"]
    assert check_held_out(0, ("paper",)) == []


def test_presets_build_their_learner():
    assert preset("paper").learner == "fql" and preset("improved").learner == "facl"
    assert preset("tuned-fql").fql.reward_k == 2.5
    with pytest.raises(Exception, match="preset: must be one of"):
        preset("nope")
