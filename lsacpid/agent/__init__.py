"""Hand-written LSAC agent: networks, replay buffer, algorithm."""
