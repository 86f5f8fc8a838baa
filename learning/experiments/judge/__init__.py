"""Judging learners from anywhere.

The league (cross-play), regret against the best analytic opponent, exploitability, and
the learned guards judged against the analytic ones.
"""
