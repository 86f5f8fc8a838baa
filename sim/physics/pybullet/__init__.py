"""The PyBullet world of Husky-like robots and the 1v1 and team
backends on it. PyBullet itself is imported only when a world is built.
"""
