"""Hyperparameter searches (Optuna): the search and its spaces.
"""
