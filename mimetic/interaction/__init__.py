"""The interaction level: meta proto-symbols over the joint trajectory of two parties.

:mod:`.meta` (the meta proto-symbol space, fitted with the proto level's own code),
:mod:`.strategy` (what the recognised interaction state makes the robot generate:
short-circuit, designed, hold), :mod:`.decision` (one decision step of paper Fig. 2(3)),
:mod:`.playback` (generation from a moving point unfolded in time) and :mod:`.model` (a
trained interaction model and its files). Builds on :mod:`mimetic.symbols` only, never on
robots, controllers or scenarios (``tests/test_layout.py`` keeps it so).
"""
