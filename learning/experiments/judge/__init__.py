"""Judging learners from anywhere: the league (cross-play),
regret against the best analytic opponent, exploitability, and the analytic guards.
"""
