"""What the robot performs in ``perform="generated"`` mode: its symbols' generated patterns.

The imitation loop recognises a symbol and performs *that symbol's* pattern as generated from
the proto-symbol space (:class:`mimetic.symbols.generation.MotionGenerator`, Appendix B triple
averaging): Eq. 6 with all the weight on the recognised symbol, at the symbol's natural
duration (the mean length of its sampled state sequences). The imitation space's variance
floor (``ImitationConfig.min_var`` = 0.03 rad^2) leaves ~0.03 rad of frame-to-frame noise on
every joint of a generated pattern, so it is smoothed (:data:`SMOOTH_FRAMES`-frame centred
moving average) and blended to the guard pose over :data:`BLEND_FRAMES` frames at both ends
(its first and last frames are 0.04-0.09 rad from it). The support schedule comes from the
pattern's own FK foot heights (:func:`mimetic_robot.support_schedule.support_from_motion`);
nothing is read from the procedural library at run time.
"""

from __future__ import annotations

import numpy as np
from mimetic_robot.body_points import BodyPoints
from mimetic_scenarios.generated import GeneratedPattern, generated_pattern

from mimetic.symbols.generation import MotionGenerator
from mimetic.symbols.recognition import SparsenessCompensation
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["SMOOTH_FRAMES", "BLEND_FRAMES", "N_FRAMES", "imitation_generator",
           "performed_pattern"]

SMOOTH_FRAMES = 5
"""Moving-average window [frames] of a performed generated pattern."""
BLEND_FRAMES = 5
"""Blend to / from the guard pose [frames] at each end."""
N_FRAMES = 128
"""The generator's common pattern length [frames] (>= every symbol's natural length)."""


def imitation_generator(space: ProtoSymbolSpace, rng: np.random.Generator) -> MotionGenerator:
    """The motion generator of the imitation loop (its patterns are generated here, once).

    The Eq. 7 compensation is the per-symbol fallback (each symbol's coordinate, isotropic,
    half the distance to its nearest neighbour): the loop performs recognised *symbols*
    (:func:`performed_pattern`), so it is only needed by :meth:`MotionGenerator.generate` for
    other points of the space.
    """
    n = space.n_symbols
    comp = SparsenessCompensation.from_points(space, space.coords, np.arange(n))
    return MotionGenerator(space, comp, rng=rng, n_frames=N_FRAMES)


def performed_pattern(generator: MotionGenerator, k: int, *,
                      body: BodyPoints | None = None) -> GeneratedPattern:
    """Symbol ``k``'s generated pattern as the imitation loop performs it (module doc)."""
    w = np.zeros(generator.space.n_symbols)
    w[int(k)] = 1.0
    return generated_pattern(generator, k, weights=w, smooth_frames=SMOOTH_FRAMES,
                             blend_frames=BLEND_FRAMES, body=body)
