"""The paper's virtual fight (EXPO 2005) as a scenario of the closed loop.

:mod:`.procedural` (the embedded training fights), :mod:`.training` (the robot's, the
person's and the meta space), :mod:`.real` (recorded people's strikes as the attacker, and
training on them), :mod:`.person` (the online procedural person, taking turns),
:mod:`.reference` (the decision loop as the controller's reference source), :mod:`.hits` (the
virtual hit test), :mod:`.scoring`, :mod:`.run` (one fight), :mod:`.config` (the ``fight:``
YAML block), :mod:`.video`, :mod:`.plots` and :mod:`.session` (``mimetic train``, ``mimetic
demo``, ``mimetic run`` of a fight).
"""
