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

**What the robot performs.** ``perform="demonstration"`` (default): the robot's own motion
primitive of the symbol, i.e. a fresh demonstration of the pattern the symbol was learned
from (:func:`mimetic_robot.motions.sample_demonstration`, nominal amplitude and speed), with
its support timeline (which foot carries the robot: the controller needs it for single support
in kicks and the leg guard). ``perform="generated"``: the proto-symbol's own pattern by triple
averaging (:func:`mimetic.symbols.generation.triple_average`, Appendix B), smoothed (5-frame moving
average), blended to the guard pose at both ends, time-normalised to the length of a
demonstration of the pattern, whose support labels are used on the same normalised time
(the HMM carries no contact information).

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

Neither alone is enough (measured, see ``/work/notes/imitate_results.md``): without the arm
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
"""

from __future__ import annotations

import json
import threading
import time
from collections import Counter, deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from mimetic_control.reference import sample_frames
from mimetic_robot import model as rm
from mimetic_robot.model import JOINT_NAMES, STAND_POSE, joint_limits
from mimetic_robot.motions import PATTERN_NAMES, sample_demonstration
from mimetic_robot.retarget import (
    REQUIRED_JOINTS,
    ROBOT_POINTS,
    OnlineRetargeter,
    Retargeter,
    canonical_arrays,
)
from mimetic_scenarios.demo import DemoConfig, sample_varied

from mimetic.errors import ConfigError, DataFormatError, DataNotFoundError
from mimetic.mocap.registry import load_motion
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.paths import data_root
from mimetic.stream import StreamReceiver
from mimetic.symbols.generation import triple_average
from mimetic.symbols.recognition import StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget import RetargetResult

    from mimetic.mocap.skeleton import SkeletonMotion
    from mimetic.stream import StreamReceiver
    from mimetic.symbols.space import ProtoSymbolSpace

__all__ = [
    "IDLE_SYMBOLS",
    "ImitationConfig",
    "PersonFrame",
    "PersonFeed",
    "FileFeed",
    "StreamFeed",
    "ImitationReference",
    "add_secondary_motion",
    "imitation_demonstrations",
    "train_imitation_space",
    "load_person_motion",
    "robot_skeleton_motion",
    "ImitationSession",
    "open_imitation",
]

#: Symbols that never make the robot start a pattern (it is at guard anyway).
IDLE_SYMBOLS: tuple[str, ...] = ("guard", "idle_sway")
_ARM_SWING_JOINTS = ("l_shoulder_pitch", "l_elbow", "r_shoulder_pitch", "r_elbow")
_ARM_SWING_GAIN = np.array([1.0, 0.5, 1.0, 0.5])
_SWING_PAD = 8  # [frames] the arm swing starts this long before lift-off, ends after landing


@dataclass(frozen=True)
class ImitationConfig:
    """Parameters of the imitation loop.

    Attributes:
        seed: master seed (training demonstrations, secondary motion, performed patterns).
        n_train: training demonstrations per pattern.
        amplitude, speed: (min, max) uniform random amplitude / speed factor of each
            training demonstration.
        variation: the motion library's variation level.
        arm_swing: secondary arm motion in single support: max shoulder-pitch offset [rad]
            (elbows half of it); 0 disables it (module doc).
        min_var: absolute variance floor of every HMM state [rad^2].
        n_states, n_dims, n_iter: HMM states per symbol, space dimension, Baum-Welch
            iterations.
        dt: frame period of the demonstrations and of the person's frames [s] (= the decision
            period).
        span: recognition window ``W_span`` [s]. temperature: softmax temperature of the
            recognition weights [nats/frame].
        hysteresis: consecutive windows with the same most likely symbol before it starts
            (7 windows = 210 ms: the symbol wins every window over 12 distinct frames;
            with 3, the Bandai punch clips start spurious kicks on 150-180 ms runs).
        idle: symbols that never start a pattern.
        perform: ``"demonstration"`` or ``"generated"`` (module doc).
        perform_variation: variation level of performed demonstrations (amplitude and speed
            are nominal: 1).
        normalise_posture: subtract the person's neutral posture (median of the first
            ``neutral_s`` seconds of retargeted frames) and add ``STAND_POSE`` before
            recognition (off by default; see the module doc).
        neutral_s: length of the neutral-posture calibration [s].
        active_change: a window counts as *active* (it can start a pattern and it enters
            ``recognised_symbol``) when the person's posture changes by at least this [rad]
            across it: the 20-D norm of the difference between the means of its second and
            first halves (3 frames each, 90 ms apart; averaging halves the retargeting
            jitter). The robot's own guard, idle_sway and step_back never reach 0.3 rad,
            its punches and kicks do in 54 % / 26 % of their windows; the retargeted Bandai
            clips jitter and bounce at 0.1-0.3 rad between actions.
    """

    seed: int = 0
    n_train: int = 16
    amplitude: tuple[float, float] = (0.8, 1.2)
    speed: tuple[float, float] = (0.8, 1.25)
    variation: float = 1.0
    arm_swing: float = 1.0
    min_var: float = 0.03
    n_states: int = 20
    n_dims: int = 3
    n_iter: int = 20
    dt: float = 0.03
    span: float = 0.18
    temperature: float = 1.0
    hysteresis: int = 7
    idle: tuple[str, ...] = IDLE_SYMBOLS
    perform: str = "demonstration"
    perform_variation: float = 0.5
    normalise_posture: bool = False
    neutral_s: float = 0.5
    active_change: float = 0.3

    def __post_init__(self) -> None:
        if self.perform not in ("demonstration", "generated"):
            raise ConfigError(f"perform must be 'demonstration' or 'generated', got "
                              f"{self.perform!r}", field="perform")
        if not (isinstance(self.hysteresis, int) and self.hysteresis >= 1):
            raise ConfigError(f"hysteresis must be an int >= 1, got {self.hysteresis!r}",
                              field="hysteresis")
        for name in ("dt", "span", "min_var", "temperature", "neutral_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be > 0, got {v!r}", field=name)
        if not (np.isfinite(self.arm_swing) and self.arm_swing >= 0):
            raise ConfigError(f"arm_swing must be >= 0 rad, got {self.arm_swing!r}",
                              field="arm_swing")
        if self.n_train < 2:
            raise ConfigError(f"n_train must be >= 2, got {self.n_train}", field="n_train")


# --------------------------------------------------------------------------------------------
# the robot's proto-symbol space
# --------------------------------------------------------------------------------------------
def add_secondary_motion(q: np.ndarray, support: np.ndarray, rng: np.random.Generator,
                         arm_swing: float) -> np.ndarray:
    """Add a smooth random arm swing over the single-support phase of a demonstration.

    Args:
        q: (T, 20) joint angles [rad].
        support: (T,) support labels; patterns without single support are returned unchanged
            (a copy).
        rng: draws the four amplitudes (uniform in ``+-arm_swing * [1, .5, 1, .5]`` for left
            shoulder pitch, left elbow, right shoulder pitch, right elbow).
        arm_swing: maximum shoulder-pitch offset [rad].

    Returns:
        (T, 20) joint angles [rad], clipped 0.01 rad inside the joint limits.
    """

    out = np.array(q, dtype=float)
    single = np.flatnonzero(np.asarray(support) != "double")
    if single.size == 0 or arm_swing <= 0:
        return out
    T = out.shape[0]
    a = max(int(single[0]) - _SWING_PAD, 0)
    b = min(int(single[-1]) + 1 + _SWING_PAD, T - 1)
    u = np.clip((np.arange(T) - a) / max(b - a, 1), 0.0, 1.0)
    bump = np.sin(np.pi * u) ** 2
    amp = rng.uniform(-arm_swing, arm_swing, 4) * _ARM_SWING_GAIN
    idx = [JOINT_NAMES.index(n) for n in _ARM_SWING_JOINTS]
    out[:, idx] += bump[:, None] * amp
    lo, hi = joint_limits()
    return np.clip(out, lo + 0.01, hi - 0.01)


def imitation_demonstrations(cfg: ImitationConfig) -> dict[str, list[np.ndarray]]:
    """The robot's training demonstrations: ``cfg.n_train`` varied ones per pattern [rad].

    Random amplitude and speed as in ``mimetic demo``
    (:func:`mimetic_scenarios.demo.sample_varied`),
    plus the secondary arm motion of :func:`add_secondary_motion`.
    """


    dcfg = DemoConfig(seed=cfg.seed, n_train=cfg.n_train, dt=cfg.dt, amplitude=cfg.amplitude,
                      speed=cfg.speed, variation=cfg.variation)
    rng = np.random.default_rng([cfg.seed, 0])
    srng = np.random.default_rng([cfg.seed, 4])
    out: dict[str, list[np.ndarray]] = {}
    for name in PATTERN_NAMES:
        seqs = []
        for _ in range(cfg.n_train):
            demo = sample_varied(name, rng, dcfg)
            seqs.append(add_secondary_motion(demo.q, demo.support, srng, cfg.arm_swing))
        out[name] = seqs
    return out


def train_imitation_space(cfg: ImitationConfig) -> ProtoSymbolSpace:
    """Train the robot's proto-symbol space for imitation (robot patterns only)."""

    demos = imitation_demonstrations(cfg)
    return ProtoSymbolSpace.fit(demos, dt=cfg.dt, n_states=cfg.n_states, n_dims=cfg.n_dims,
                                n_iter=cfg.n_iter, min_var=cfg.min_var,
                                rng=np.random.default_rng([cfg.seed, 2]))


# --------------------------------------------------------------------------------------------
# the person
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PersonFrame:
    """The person at one decision tick.

    Attributes:
        q: (20,) retargeted joint angles [rad] (``JOINT_NAMES`` order).
        skeleton: (12, 3) joint positions [m] of ``REQUIRED_JOINTS`` (source world; the
            Kalman-filtered ones for a file, the received ones for a stream).
        time: the person's time of the frame [s] (from the first frame).
        is_new: a frame not returned before (False: the person's feed had nothing newer).
    """

    q: np.ndarray
    skeleton: np.ndarray
    time: float
    is_new: bool


class PersonFeed(Protocol):
    """Source of the person's retargeted frames for the decision loop."""

    dt: float

    def frame_at(self, t: float) -> PersonFrame | None:
        """The person's newest frame at loop time ``t`` [s] (None: no person / ended)."""
        ...

    def close(self) -> None:
        """Release resources."""
        ...


def load_person_motion(path: str | Path) -> SkeletonMotion:
    """Load a one-person motion file (absolute, or relative to ``$MIMETIC_DATA``).

    Raises:
        DataNotFoundError: the file is missing (the message names ``MIMETIC_DATA``).
    """

    p = Path(path).expanduser()
    if not p.is_absolute():
        p = data_root() / p
    if not p.is_file():
        raise DataNotFoundError(
            f"person motion file {p} not found; relative paths are read from $MIMETIC_DATA "
            f"(now {data_root()}): set MIMETIC_DATA to the data folder or give an absolute "
            "path")
    motion = load_motion(p)
    if isinstance(motion, list):
        motion = motion[0]
    return motion


class FileFeed:
    """A recorded person replayed at real time: retargeted offline once, then frame by frame.

    Args:
        result: the motion retargeted at ``1 / dt`` (:meth:`Retargeter.retarget` with
            ``rate``); needs ``positions`` (the filtered skeleton).
        start: loop time [s] at which the person's frame 0 is shown.
    """

    def __init__(self, result: RetargetResult, *, start: float = 0.0) -> None:
        if result.positions is None:
            raise DataFormatError("the retargeted motion has no skeleton positions",
                                  field="positions")
        self.result = result
        self.dt = float(result.dt)
        self.start = float(start)
        self._last = -1

    @classmethod
    def from_motion(cls, motion: SkeletonMotion, dt: float = 0.03, *,
                    start: float = 0.0) -> FileFeed:
        """Retarget ``motion`` at ``1 / dt`` [Hz] and wrap it."""

        return cls(Retargeter().retarget(motion, rate=1.0 / dt), start=start)

    @property
    def duration(self) -> float:
        """Duration of the recording [s]."""
        return self.result.n_frames * self.dt

    def frame_at(self, t: float) -> PersonFrame | None:
        """Frame ``floor((t - start) / dt)`` (None before the start and after the end)."""
        k = int(np.floor((t - self.start) / self.dt + 1e-9))
        if k < 0 or k >= self.result.n_frames:
            return None
        new = k != self._last
        self._last = k
        return PersonFrame(q=self.result.q[k], skeleton=self.result.positions[k],
                           time=k * self.dt, is_new=new)

    def close(self) -> None:
        """Nothing to release."""


class StreamFeed:
    """The live person from a :class:`~mimetic.stream.StreamReceiver`, retargeted online.

    The closed loop runs in simulated time, usually faster than real time; the feed paces it
    to the stream: :meth:`frame_at` waits (wall clock, at most ``wait_s``) until a frame of
    stream time ``>= t`` has arrived (stream time = sender ``source_time`` minus that of the
    first frame received), so loop time and the person's time stay aligned. Every received
    frame goes through the causal Kalman filter and warm-started IK
    (:class:`~mimetic_robot.retarget.OnlineRetargeter`); the decision uses the newest.

    Args:
        receiver: a started receiver. person: wire person index.
        dt: decision period [s] (the stream may run at any rate).
        connect_s: wall time [s] the first call waits for the first frame.
        wait_s: wall time [s] any later call waits for a frame catching up with ``t`` (a
            person who is not streaming costs this much per decision tick; counted in
            ``waits``).
        calib_frames: frames used to estimate the body-size factor of the filter.
    """

    def __init__(self, receiver: StreamReceiver, *, person: int = 0, dt: float = 0.03,
                 connect_s: float = 5.0, wait_s: float = 0.5, calib_frames: int = 5) -> None:
        self.receiver = receiver
        self.person = person
        self.dt = float(dt)
        self.connect_s = float(connect_s)
        self.wait_s = float(wait_s)
        self.calib_frames = int(calib_frames)
        self._online: Any = None
        self._pending: list[tuple[np.ndarray, np.ndarray, float]] = []
        self._t0: float | None = None
        self._latest: PersonFrame | None = None
        self._returned_time: float | None = None
        self._ended = False
        self._connecting_done = False
        self.frames_in = 0
        self.waits = 0

    def _canonical(self, frame: Any) -> tuple[np.ndarray, np.ndarray]:


        names = frame.joint_names
        if names is None:
            raise DataFormatError("stream frame without a joint schema (no HELLO yet)",
                                  field="joint_names")
        m = SkeletonMotion(joint_names=tuple(names), positions=np.asarray(frame.positions)[None],
                           valid=np.asarray(frame.valid)[None], fps=30.0, source="stream")
        pos, valid = canonical_arrays(m)
        return pos[0], valid[0]

    def _ingest(self) -> None:

        for fr in self.receiver.drain():
            if fr.person != self.person or fr.joint_names is None:
                continue
            pos, valid = self._canonical(fr)
            if self._t0 is None:
                self._t0 = fr.source_time
            st = fr.source_time - self._t0
            if self._online is None:
                self._pending.append((pos, valid, st))
                if len(self._pending) < self.calib_frames:
                    continue
                P = np.stack([p for p, _, _ in self._pending])
                V = np.stack([v for _, v, _ in self._pending])
                sch = self.receiver.schema(fr.joint_set)
                rate = float(sch.rate) if sch is not None and sch.rate > 0 else 1.0 / self.dt
                self._online = OnlineRetargeter(1.0 / rate,
                                                scale=OnlineRetargeter.scale_from(P, V))
                todo, self._pending = self._pending, []
            else:
                todo = [(pos, valid, st)]
            for p, v, s in todo:
                q, _, _ = self._online.step(p, v)
                self._latest = PersonFrame(q=np.asarray(q, dtype=float).copy(),
                                           skeleton=np.array(p, dtype=float),
                                           time=float(s), is_new=True)
                self.frames_in += 1

    def frame_at(self, t: float) -> PersonFrame | None:
        """Newest retargeted frame once the stream has reached time ``t`` [s] (see class)."""
        if self._ended and self._latest is None:
            return None
        first = not self._connecting_done
        self._connecting_done = True
        deadline = time.monotonic() + (self.connect_s if first else self.wait_s)
        while True:
            self._ingest()
            reached = self._latest is not None and self._latest.time + 1e-9 >= t
            if reached or self.receiver.ended(self.person):
                break
            if time.monotonic() >= deadline:
                self.waits += 1
                break
            time.sleep(0.002)
        if self.receiver.ended(self.person) and (self._latest is None
                                                 or self._latest.time + self.dt < t):
            self._ended = True
            return None
        if self._latest is None:
            return None
        f = self._latest
        new = f.time != self._returned_time
        self._returned_time = f.time
        return PersonFrame(q=f.q, skeleton=f.skeleton, time=f.time, is_new=new)

    def close(self) -> None:
        """The receiver belongs to the caller; nothing to release here."""


def robot_skeleton_motion(q: np.ndarray, dt: float) -> SkeletonMotion:
    """A synthetic "person": the robot's own joints (``REQUIRED_JOINTS`` points) by forward
    kinematics of joint angles ``q (T, 20)`` [rad] standing at the origin; ``fps = 1 / dt``."""
    import mujoco


    m, d = rm.load_mujoco(scene=False)
    ids = [m.body(ROBOT_POINTS[j]).id for j in REQUIRED_JOINTS]
    pos = np.empty((len(q), len(ids), 3))
    for t, qt in enumerate(np.asarray(q, dtype=float)):
        d.qpos[:] = rm.make_mujoco_qpos(m, qt)
        mujoco.mj_kinematics(m, d)
        pos[t] = d.xpos[ids]
    return SkeletonMotion(joint_names=tuple(REQUIRED_JOINTS), positions=pos, fps=1.0 / dt,
                          source="robot forward kinematics")


# --------------------------------------------------------------------------------------------
# the decision loop
# --------------------------------------------------------------------------------------------
@dataclass
class _Playing:
    name: str
    start: float
    q: np.ndarray
    support: np.ndarray
    dt: float

    @property
    def end(self) -> float:
        return self.start + (len(self.q) - 1) * self.dt


@dataclass
class TimelineEntry:
    """One recognised window: loop time [s], most likely symbol, its weight, the point."""

    t: float
    best: str
    weight: float
    point: list[float]
    active: bool
    playing: str


@dataclass
class PerformedPattern:
    """A pattern the robot performed: name, start and end [s] (loop time)."""

    name: str
    start: float
    end: float
    trigger_window_t: float


class ImitationReference:
    """The imitation decision loop as a :class:`~mimetic_control.reference.ReferenceSource`.

    Args:
        space: the robot's proto-symbol space (:func:`train_imitation_space`).
        feed: the person (:class:`FileFeed`, :class:`StreamFeed`).
        cfg: parameters (:class:`ImitationConfig`).

    Attributes:
        timeline: recognised windows (:class:`TimelineEntry`).
        performed: started patterns (:class:`PerformedPattern`).
        pattern: name of what the robot is doing now ("guard" between patterns).
        latest: the person's last frame (for the ghost), or None.
    """

    def __init__(self, space: ProtoSymbolSpace, feed: PersonFeed,
                 cfg: ImitationConfig | None = None) -> None:


        self.cfg = cfg or ImitationConfig()
        self.space = space
        self.feed = feed
        unknown = [n for n in space.names if n not in PATTERN_NAMES]
        if unknown:
            raise ConfigError(f"symbols {unknown} are not robot motion patterns "
                              f"({', '.join(PATTERN_NAMES)}): the robot cannot perform them",
                              field="space")
        self.recogniser = StepwiseRecogniser(space, span=self.cfg.span, step=1,
                                             temperature=self.cfg.temperature)
        self.W = self.recogniser.span_frames
        self._buf: deque[np.ndarray] = deque(maxlen=self.W)
        self._neutral_buf: list[np.ndarray] = []
        self._neutral: np.ndarray | None = None
        self._stand = np.asarray(STAND_POSE, dtype=float)
        self._rng = np.random.default_rng([self.cfg.seed, 5])
        self._cand: str | None = None
        self._count = 0
        self._playing: _Playing | None = None
        self._last_q: np.ndarray | None = None
        self.timeline: list[TimelineEntry] = []
        self.performed: list[PerformedPattern] = []
        self.pattern = "guard"
        self.switches = 0
        self.latest: PersonFrame | None = None
        self.person_frames = 0
        self._lock = threading.Lock()

    # -- what the robot performs ---------------------------------------------------------------
    def _pattern(self, name: str, start: float) -> _Playing:

        demo = sample_demonstration(name, self._rng, variation=self.cfg.perform_variation,
                                    dt=self.cfg.dt)
        q = np.asarray(demo.q, dtype=float)
        support = np.asarray(demo.support).astype(str)
        if self.cfg.perform == "generated":

            model = self.space.models[self.space.index(name)]
            g = triple_average(model, self._rng, n_frames=len(q))
            k = 5
            pad = np.concatenate([np.repeat(g[:1], k // 2, 0), g, np.repeat(g[-1:], k // 2, 0)])
            g = np.stack([np.convolve(pad[:, j], np.ones(k) / k, mode="valid")
                          for j in range(g.shape[1])], axis=1)
            n = len(q)
            ramp = np.clip(np.minimum(np.arange(n), n - 1 - np.arange(n)) / 5.0, 0.0, 1.0)
            w = (ramp * ramp * (3.0 - 2.0 * ramp))[:, None]
            q = w * g + (1.0 - w) * self._stand
        return _Playing(name=name, start=start, q=q, support=support, dt=self.cfg.dt)

    # -- ReferenceSource ---------------------------------------------------------------------
    def _features(self, q: np.ndarray) -> np.ndarray:
        if not self.cfg.normalise_posture:
            return q
        if self._neutral is None:
            self._neutral_buf.append(q)
            if len(self._neutral_buf) * self.cfg.dt >= self.cfg.neutral_s:
                self._neutral = np.median(np.stack(self._neutral_buf), axis=0)
            else:
                return self._stand + q - np.median(np.stack(self._neutral_buf), axis=0)
        return self._stand + q - self._neutral

    def _recognise(self, t: float) -> None:
        window = np.stack(self._buf)
        rec = self.recogniser.recognise_window(window)
        best = self.space.names[rec.best]
        h = len(window) // 2
        change = float(np.linalg.norm(window[-h:].mean(axis=0) - window[:h].mean(axis=0)))
        active = change >= self.cfg.active_change
        if not active:  # a still person starts nothing (every pattern begins at guard)
            self._cand, self._count = None, 0
        elif best == self._cand:
            self._count += 1
        else:
            self._cand, self._count = best, 1
        self.timeline.append(TimelineEntry(t=float(t), best=best, weight=float(rec.weights.max()),
                                           point=[float(x) for x in rec.point], active=active,
                                           playing=self.pattern))
        if (self._playing is None and self._count >= self.cfg.hysteresis
                and best not in self.cfg.idle):
            self._playing = self._pattern(best, t)
            self.pattern = best
            self.switches += 1
            self.performed.append(PerformedPattern(best, float(t), float(self._playing.end),
                                                   float(t)))
            self._count = 0

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        """Reference at loop time ``t`` [s]: ``(q_ref (20,) [rad], support label)``."""
        with self._lock:
            frame = self.feed.frame_at(t)
            if frame is not None:
                self.latest = frame
                if frame.is_new:
                    self.person_frames += 1
                    self._buf.append(self._features(np.asarray(frame.q, dtype=float)))
                    if len(self._buf) == self.W:
                        self._recognise(t)
            p = self._playing
            if p is not None and t > p.end + 1e-9:
                self._playing = p = None
                self.pattern = "guard"
                self._count = 0
            if p is None:
                return self._stand, "double"
            q, i = sample_frames(p.q, p.dt, t - p.start)
            return q, str(p.support[i])

    # -- results -------------------------------------------------------------------------------
    def recognised_symbol(self) -> str | None:
        """Majority most-likely symbol over the active windows, idle symbols excluded."""
        c = Counter(e.best for e in self.timeline if e.active and e.best not in self.cfg.idle)
        return c.most_common(1)[0][0] if c else None

    def summary(self) -> dict[str, Any]:
        """Recognition and performance metrics (JSON-ready)."""
        active = [e for e in self.timeline if e.active and e.best not in self.cfg.idle]
        counts = Counter(e.best for e in active)
        all_counts = Counter(e.best for e in self.timeline)
        return {
            "recognised_symbol": self.recognised_symbol(),
            "performed": [p.name for p in self.performed],
            "performed_times_s": [[round(p.start, 3), round(p.end, 3)] for p in self.performed],
            "n_windows": len(self.timeline),
            "n_active_windows": len(active),
            "active_counts": dict(counts.most_common()),
            "window_counts": dict(all_counts.most_common()),
            "person_frames": self.person_frames,
        }

    def write(self, folder: str | Path, *, title: str = "") -> dict[str, Any]:
        """Write ``imitation_timeline.json`` and ``imitation_timeline.png`` into ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        summary = self.summary()
        doc = {
            "format_version": 1,
            "kind": "mimetic.imitation_timeline",
            "symbols": list(self.space.names),
            "config": asdict(self.cfg),
            "summary": summary,
            "windows": [asdict(e) for e in self.timeline],
            "performed": [asdict(p) for p in self.performed],
        }
        (folder / "imitation_timeline.json").write_text(json.dumps(doc, indent=1) + "\n")
        plot_timeline(self.timeline, self.performed, list(self.space.names),
                      folder / "imitation_timeline.png", title=title)
        return summary


def plot_timeline(timeline: Sequence[TimelineEntry], performed: Sequence[PerformedPattern],
                  names: Sequence[str], path: str | Path, *, title: str = "") -> None:
    """Recognised symbol per window (dots; filled = active) and performed patterns (bars)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    idx = {n: i for i, n in enumerate(names)}
    fig, ax = plt.subplots(figsize=(10, 3.8))
    t = np.array([e.t for e in timeline])
    y = np.array([idx[e.best] for e in timeline])
    act = np.array([e.active for e in timeline], dtype=bool)
    if len(t):
        ax.scatter(t[~act], y[~act], s=8, facecolors="none", edgecolors="0.5",
                   label="recognised (person still)")
        ax.scatter(t[act], y[act], s=10, color="C0", label="recognised (person moving)")
    for k, p in enumerate(performed):
        ax.barh(idx[p.name], p.end - p.start, left=p.start, height=0.6, color="C1", alpha=0.5,
                label="performed by the robot" if k == 0 else None)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("time [s]")
    ax.set_title(title or "imitation: recognised symbol and performed pattern")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def counts_by_label(summary: Mapping[str, Any], label: str) -> int:
    """Active windows whose symbol's name contains ``label`` (e.g. ``"kick"``)."""
    return int(sum(v for k, v in summary.get("active_counts", {}).items() if label in k))



@dataclass
class ImitationSession:
    """A ready imitation loop: the reference source, its person feed and what to close.

    Attributes:
        reference: the :class:`ImitationReference` to hand the closed loop.
        feed: the person's feed. source: description (file path or ``udp://127.0.0.1:port``).
        duration: the recording's duration [s] for a file, None for a stream.
        receiver: the stream receiver this session started (None for a file).
    """

    reference: ImitationReference
    feed: PersonFeed
    source: str
    duration: float | None
    receiver: Any = None

    def close(self) -> None:
        """Stop the stream receiver (if any)."""
        self.feed.close()
        if self.receiver is not None:
            self.receiver.close()
            self.receiver = None


def open_imitation(
    source: str | Path | None = None,
    *,
    stream_port: int | None = None,
    cfg: ImitationConfig | None = None,
    space: ProtoSymbolSpace | None = None,
    connect_s: float = 10.0,
    person: int = 0,
) -> ImitationSession:
    """Build the imitation loop for a motion file or the live stream.

    Args:
        source: a motion file (any format :func:`mimetic.mocap.registry.load_motion` reads;
            relative paths are read from ``$MIMETIC_DATA``), retargeted once offline at
            ``1 / cfg.dt`` and replayed at real time from loop time 0.
        stream_port: instead of a file: listen on ``127.0.0.1:stream_port`` for ``MMSK``
            frames (``mimetic stream serve FILE --port PORT``); 0 = any free port.
        cfg: loop parameters. space: a trained space (default :func:`train_imitation_space`).
        connect_s: stream only: wall time [s] to wait for the first frame.
        person: stream only: wire person index.

    Raises:
        ConfigError: neither or both of ``source`` and ``stream_port``.
        DataNotFoundError: the file is missing (names ``MIMETIC_DATA``).
    """
    if (source is None) == (stream_port is None):
        raise ConfigError("give exactly one person source: a motion file or a stream port",
                          field="source")
    cfg = cfg or ImitationConfig()
    if source is not None:
        motion = load_person_motion(source)
        feed: PersonFeed = FileFeed.from_motion(motion, cfg.dt)
        space = space if space is not None else train_imitation_space(cfg)
        return ImitationSession(ImitationReference(space, feed, cfg), feed, str(motion.source),
                                feed.duration)

    rx = StreamReceiver(port=int(stream_port)).start()
    try:
        feed = StreamFeed(rx, person=person, dt=cfg.dt, connect_s=connect_s)
        space = space if space is not None else train_imitation_space(cfg)
        ref = ImitationReference(space, feed, cfg)
    except BaseException:
        rx.close()
        raise
    return ImitationSession(ref, feed, f"udp://127.0.0.1:{rx.port}", None, rx)
