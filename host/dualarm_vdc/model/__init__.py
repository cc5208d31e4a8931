"""The plants, the robots and the scenarios, and the in-process closed loops."""
