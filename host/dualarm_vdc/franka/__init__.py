"""Real robots: the Franka cell (franky-sim) and, next, the Franka link."""
