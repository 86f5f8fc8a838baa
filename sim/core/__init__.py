"""The two-player game.

Its constants, geometry, motion, rules, the players' inputs, start sets, analytic
strategies, records and the game loop.
"""
