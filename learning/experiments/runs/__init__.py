"""The runs researchers start.

Training, evaluation of tables, learning guards, sim-to-real tests and the judging of deep
RL policies.
"""
