"""Figures of the symbol level: a proto-symbol space with compensation ellipses and a
recognised trajectory, and a recognition timeline (matplotlib, Agg backend).
Builds on :mod:`mimetic.symbols` only."""
