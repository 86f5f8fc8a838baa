"""The searches that chose presets, kept as their record, and one-off studies."""
