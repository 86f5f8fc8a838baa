"""TOML studies.

The study file (:mod:`.spec`), its cells, running them and their outputs.
"""
