"""Development tools: the documentation runner."""
