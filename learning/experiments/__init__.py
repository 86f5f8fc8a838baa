"""Experiments on the learners: what researchers run, above the learners and the world.

Bottom layer first: what long commands share (:mod:`.infra`: executors, checkpoints, output
directories); judging tables and policies (:mod:`.judge`: evaluation, the league, regret,
exploitability); online sessions (:mod:`.online`); training runs, guard runs and deep RL
policies (:mod:`.runs`), TOML studies (:mod:`.study`) and searches (:mod:`.tune`); the paper's
report (:mod:`.paper`: ``territory reproduce``, its claims, sim-to-real).
"""
