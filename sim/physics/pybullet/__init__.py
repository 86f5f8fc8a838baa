"""The PyBullet world of Husky-like robots and its backends.

The world (:mod:`.world`), the two-player backend (:mod:`.backend`) and the team backend
(:mod:`.team`). PyBullet itself is imported only when a world is built.
"""
