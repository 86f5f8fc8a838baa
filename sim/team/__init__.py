"""The team game: N invaders against M guards.

Its rules, the guards' target assignment, the game loop and a match between policies.
"""
