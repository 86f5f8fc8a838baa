"""Training through the Gymnasium environment: native FQL, Stable-Baselines3."""
