"""The compiled whole-game loops.

The invader against a guard (:mod:`.pair`), the learning guard (:mod:`.guard`) and the
team game (:mod:`.team`).
"""
