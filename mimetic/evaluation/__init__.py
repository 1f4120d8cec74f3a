"""Evaluations of the symbol level on labelled datasets (cross-validated recognition,
generation error). Builds on :mod:`mimetic.symbols` and :mod:`mimetic.datasets` only."""
