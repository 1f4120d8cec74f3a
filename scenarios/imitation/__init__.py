"""The mimesis loop: recognise a person's motion in the robot's proto-symbol space and perform it.

A person's motion (a motion-capture file replayed at real time, or the live ``MMSK`` UDP
stream) is retargeted onto the robot (:mod:`mimetic_robot.retarget`), recognised window by
window in the robot's own proto-symbol space, and the recognised motion is handed to the
whole-body controller as the robot's reference. This is the imitation loop of the paper's prior
work (mimesis: recognition and generation through the same proto-symbols), the first level of
the mimetic communication model.

**Decision loop.** :class:`ImitationReference` is a
:class:`mimetic_control.reference.ReferenceSource`: every decision tick (30 ms) it takes the
person's newest frame from a :class:`PersonFeed`, appends its retargeted joint angles to the
last ``W_span`` = 180 ms (6 frames) window, recognises the window
(:class:`~mimetic.symbols.recognition.StepwiseRecogniser`, paper Eq. 1-2) and decides:

- when the most likely symbol has been the same for ``hysteresis`` consecutive *active*
  windows (7; active = the person's posture changes by at least ``active_change``
  across the window), is not an *idle* symbol (``guard``, ``idle_sway``) and the robot is at
  guard, the robot starts that symbol's pattern; the counter then restarts, so a new start
  needs fresh evidence. A still window resets the counter: every pattern starts and ends at
  the guard pose, so a motionless person is close to the first and last states of *every*
  symbol and the most likely one there is arbitrary (the robot's own standing pose
  retargeted back is recognised as ``step_back``);
- a started pattern is played to its end (no switch mid-kick), then the robot holds the
  guard pose until the next decision.

**What the robot performs.** ``perform="generated"`` (default): the recognised proto-symbol's
own pattern, generated from the space (:mod:`mimetic_scenarios.imitation.repertoire`:
:class:`~mimetic.symbols.generation.MotionGenerator`, Eq. 6 with all the weight on the
symbol, triple averaging of Appendix B, at the symbol's natural duration; smoothed over 5
frames and blended to the guard pose at both ends), with the support timeline read from its
own forward-kinematics foot heights (:func:`mimetic_robot.support_schedule.support_from_motion`:
the controller needs single support for kicks and the leg guard, and the HMM carries no
contact information). Nothing of it comes from the procedural library at run time; the
patterns are generated once when the loop is built (``default_rng([seed, 5])``), so a symbol
is performed the same way every time. ``perform="demonstration"``: the robot's own motion
primitive instead, a fresh demonstration of the pattern the symbol was learned from
(:func:`mimetic_robot.motions.sample_demonstration`, nominal amplitude and speed) with the
library's support labels. Every symbol's generated pattern through the controller, 10 seeds:
``python -m mimetic_benchmarks.generated_patterns --space imitation`` (no fall, no
self-contact, no limit violation).

**Cross-domain recognition (the robot's space, a person's motion).** The proto-symbols are
trained on the robot's own procedural patterns only (never on the person's clips). Trained
as in ``mimetic demo``, a retargeted Bandai-Namco kick is recognised as ``punch_left`` in ~90 %
of its windows: the robot's kicks hold the arms perfectly still at guard (state variances at
the 1e-4 rad^2 floor), while a person swings the arms while kicking (shoulder pitch -1.8 to
+0.6 rad), and the person's front kick extends the knee where the robot's kick keeps it bent.
Each window is then hundreds of standard deviations away from every symbol, and the
symbol with the widest arm variances (a punch) wins by default. The fix used here makes the
robot's demonstration set more realistic, in two documented ways, and keeps everything else:

1. *secondary arm motion in single support* (:func:`add_secondary_motion`): in the patterns
   with a single-support phase (kicks, leg guard) each demonstration gets a smooth arm swing
   over that phase (a sin^2 bump from 8 frames before lift-off to 8 frames after touch-down;
   shoulder pitch offsets uniform in +-``arm_swing`` = +-1 rad, elbows half of that, each arm
   independent, so the mean pattern is unchanged): balancing people move their arms, the
   procedural kicks never do;
2. *an absolute variance floor* ``min_var`` = 0.03 rad^2 (0.17 rad = 10 degrees standard
   deviation) for every state: between-performer posture differences that 16 procedural
   demonstrations cannot show (the default 1e-4 rad^2 = 0.6 degrees is a numerical floor).

Neither alone is enough (measured, see ``docs/imitate-results.md``): without the arm
swing, or without the floor, the Bandai kick clip is recognised as ``punch_left``. With both,
the majority symbol of the active windows is a punch for both Bandai punch clips and a kick
for the Bandai kick clip for the four training seeds tried (0-3); the recognition of the
robot's own held-out stream (as in ``mimetic demo``) stays at 73-77 % window accuracy (84.5 %
with the demo's settings). The two values were chosen on a small grid (arm swing 0.3-1 rad,
floor 0.003-0.03 rad^2) looking at these Bandai clips *and* at the SBU Kinect actors' kicking
and punching clips (64 clips, another recording system and other people): with seeds 0-2,
SBU kicks are recognised as kicks in 29-32 of 33 clips and punches as punches in 13-18 of 31
(the demo's settings: 3 of 33 kicks, 31 of 31 punches). The SBU punches step towards the
partner, which the floor lets count as leg motion: cross-domain recognition remains the weak
point. Also measured and rejected: ``arm_swing`` 0.6 with ``min_var`` 0.01 (passes Bandai,
9 of 31 SBU punches), a floor relative to each joint's overall variance (``c * var``,
c = 0.02-1: the Bandai punch clip with a lunge drifts to kicks before the kick clip is
recognised), heavy-tailed (Student-t) window likelihoods, body-part sub-space evidence (each
symbol's moving body part scored against the guard model) in joint space and in hand/foot
position space, and posture normalisation to the person's first 0.5 s
(``normalise_posture``: keeps the punches, loses the Bandai kick; kept as an option).

The Bandai clips carry no side: which leg kicks is not checked (the retargeted kick clip is
recognised as ``kick_right`` and ``kick_left`` in similar numbers of windows; the stance-side
weight shift that opens a robot kick looks like the other kick's start).

Randomness: the demonstrations use ``default_rng([seed, 0])``, the secondary motion
``default_rng([seed, 4])``, performed patterns ``default_rng([seed, 5])``.

The package, one job a module (``mimetic_scenarios.imitation.<module>``):

- ``config``: :class:`ImitationConfig`;
- ``training``: the robot's proto-symbol space (:func:`train_imitation_space`);
- ``feeds``: the person (:class:`FileFeed`, :class:`StreamFeed`);
- ``decision``: the decision loop (:class:`ImitationReference`);
- ``repertoire``: the generated patterns it performs (:func:`performed_pattern`);
- ``plots``: the timeline figure (:func:`plot_timeline`);
- ``session``: the whole loop for a file or a stream (:func:`open_imitation`);
- ``video``: the robot beside the person's ghost (``GhostVideoRecorder``).
"""

from __future__ import annotations

from mimetic_scenarios.imitation.config import IDLE_SYMBOLS, ImitationConfig
from mimetic_scenarios.imitation.decision import (
    ImitationReference,
    PerformedPattern,
    TimelineEntry,
    counts_by_label,
)
from mimetic_scenarios.imitation.feeds import (
    FileFeed,
    PersonFeed,
    PersonFrame,
    StreamFeed,
    load_person_motion,
    robot_skeleton_motion,
)
from mimetic_scenarios.imitation.plots import plot_timeline
from mimetic_scenarios.imitation.repertoire import imitation_generator, performed_pattern
from mimetic_scenarios.imitation.session import ImitationSession, open_imitation
from mimetic_scenarios.imitation.training import (
    add_secondary_motion,
    imitation_demonstrations,
    train_imitation_space,
)

__all__ = [
    "IDLE_SYMBOLS",
    "ImitationConfig",
    "PersonFrame",
    "PersonFeed",
    "FileFeed",
    "StreamFeed",
    "ImitationReference",
    "TimelineEntry",
    "PerformedPattern",
    "counts_by_label",
    "plot_timeline",
    "imitation_generator",
    "performed_pattern",
    "add_secondary_motion",
    "imitation_demonstrations",
    "train_imitation_space",
    "load_person_motion",
    "robot_skeleton_motion",
    "ImitationSession",
    "open_imitation",
]
