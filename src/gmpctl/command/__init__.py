"""The command encoder: steers the frozen motion prior with velocity commands."""
