"""Hyperparameter searches (Optuna).

The search (:mod:`.search`) and its named spaces (:mod:`.spaces`).
"""
