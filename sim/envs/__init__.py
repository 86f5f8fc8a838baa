"""The game as environments for reinforcement-learning libraries: Gymnasium,
PettingZoo, and the rendering they share.
"""
