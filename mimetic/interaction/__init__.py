"""The interaction level: meta proto-symbols over the joint trajectory of two parties.

Reserved room for the meta proto-symbol space (paper section III): it builds on
:mod:`mimetic.symbols` only (the same HMM, distance and MDS code), never on robots,
controllers or scenarios (``tests/test_layout.py`` keeps it so).
"""
