"""The compiled whole-game loops: the invader against a guard (pair), the
learning guard (guard) and the team game (team).
"""
