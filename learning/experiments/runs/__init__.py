"""The runs researchers start: training, evaluation of tables,
learning guards, sim-to-real tests and the judging of deep RL policies.
"""
