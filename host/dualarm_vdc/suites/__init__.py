"""The robustness suite: faults, safety cases, kills, fuzzing."""
