"""The MuJoCo world of the same robots and its backend.

MuJoCo is imported only when a world is built.
"""
