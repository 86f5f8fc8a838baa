"""TOML studies: the study file, its cells, running them and
their outputs.
"""
