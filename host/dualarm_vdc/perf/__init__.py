"""Timings of this machine and of the plant host."""
