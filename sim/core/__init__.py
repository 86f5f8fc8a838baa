"""The game of one invader and one guard: its constants, geometry, motion, rules,
players' inputs, start sets, analytic strategies, records and the game loop.
"""
