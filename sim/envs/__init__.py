"""The game as environments for reinforcement-learning libraries.

Gymnasium (:mod:`.gymnasium`), PettingZoo (:mod:`.pettingzoo`) and the rendering they share
(:mod:`.view`).
"""
