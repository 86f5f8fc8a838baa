"""Training: the train-test loop of every learner.

The invader (:mod:`.invader`), the guard (:mod:`.guard`), the team (:mod:`.team`), one
simulation's result (:mod:`.simulation`) and the process pool the runs share (:mod:`.pool`).
"""
