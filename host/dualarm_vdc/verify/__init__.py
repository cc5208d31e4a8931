"""Independent references and the verdicts from the plant's ground truth."""
