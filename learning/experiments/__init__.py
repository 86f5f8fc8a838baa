"""Experiments on the learner: what researchers run, above the learner and the world.

Evaluation of tables (:mod:`.evaluate`), training outputs (:mod:`.training_outputs`), online
sessions with checkpoints (:mod:`.online`, :mod:`.session_config`, :mod:`.checkpoint`,
:mod:`.online_outputs`), replicate sessions (:mod:`.replicates`), sim-to-real tests
(:mod:`.sim_to_real`), TOML studies (:mod:`.study`, :mod:`.study_cells`, :mod:`.study_run`,
:mod:`.study_outputs`), ``territory reproduce`` (:mod:`.reproduce`), and the process pool and
statistics they share (:mod:`.pool`, :mod:`.stats`).
"""
