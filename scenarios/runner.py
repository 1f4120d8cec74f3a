"""Run a scenario in the MuJoCo closed loop: :func:`run_scenario` (one run, headless or with a
frame callback) and :func:`push_sweep` (the push bisection). The command ``mimetic run`` around
them is :mod:`mimetic_scenarios.run_cli`.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.reference import ConstantReference, ReferenceSource
from mimetic_control.support import PHASE_CODES
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import controller_config, make_imitation, make_pushes, make_reference
from mimetic_scenarios.fight.run import run_fight
from mimetic_scenarios.schema import STANDING, ReferenceSpec

from mimetic.errors import ConfigError

if TYPE_CHECKING:
    from mimetic_control.config import ControllerConfig
    from mimetic_control.loop import RunResult
    from mimetic_scenarios.schema import PushSweepSpec, ScenarioSpec


def run_scenario(spec: ScenarioSpec, seed: int, *, duration: float | None = None,
                 cfg: ControllerConfig | None = None, scenario_path: Path | None = None,
                 frame_callback: Any = None, session: Any = None) -> RunResult:
    """Run one scenario headless (or with a frame callback); returns the loop's result.

    An ``imitate`` scenario uses ``session`` (:func:`mimetic_scenarios.build.make_imitation`;
    built and closed here if None); its metrics gain ``recognised_symbol``, ``performed`` and
    ``imitation`` (the summary), and ``res.imitation`` is the reference (timeline).
    """

    cfg = controller_config(spec, scenario_path) if cfg is None else cfg
    if spec.reference.kind == "fight" and spec.fight is not None:
        res = run_fight(spec.fight, seed, spec.duration_s if duration is None else duration,
                        cfg, frame_callback=frame_callback, pushes=make_pushes(spec)).result
        res.metrics.update(scenario=spec.name, seed=int(seed),
                           min_command_limit_margin_rad=command_limit_margin(res))
        return res
    own = None
    dur = spec.duration_s
    if spec.reference.kind == "imitate":
        if session is None:

            session = own = make_imitation(spec, seed)
        ref = session.reference
        if session.duration is not None and spec.imitate is not None:
            dur = min(dur, session.duration + spec.imitate.tail_s)
    else:
        ref = make_reference(spec.reference, seed)
    dur = dur if duration is None else float(duration)
    try:
        res = run_closed_loop(cfg, ref, dur, pushes=make_pushes(spec),
                              frame_callback=frame_callback)
    finally:
        if own is not None:
            own.close()
    if session is not None:
        summary = ref.summary()
        res.metrics["recognised_symbol"] = summary["recognised_symbol"]
        res.metrics["performed"] = summary["performed"]
        res.metrics["imitation"] = {"source": session.source, **summary}
        res.imitation = ref  # type: ignore[attr-defined]
    res.metrics["scenario"] = spec.name
    res.metrics["seed"] = int(seed)
    res.metrics["pattern_switches"] = int(getattr(ref, "switches", 0))
    res.metrics["min_command_limit_margin_rad"] = command_limit_margin(res)
    return res


def command_limit_margin(res: RunResult) -> float:
    """Smallest distance [rad] of any joint command sent to the servos to the model's joint
    limits over the run (negative: beyond a limit). The QP keeps it at least
    ``limits.joint_margin_rad`` while its joint limits hold."""
    rec = res.recorder
    if rec.n == 0:
        return 0.0
    lo, hi = robot_model.joint_limits()
    q = rec.q_cmd[:rec.n]
    return float(np.minimum(q - lo, hi - q).min())


#: the demonstration a varied push-sweep run (seed > 0) plays: drawn as the pattern scenarios
#: draw theirs (scenarios/kick_left.yaml: amplitude 0.8-1.2, speed 0.85-1.15, variation 1)
VARIED_DEMO = {"amplitude": (0.8, 1.2), "speed": (0.85, 1.15), "variation": 1.0}


def pattern_reference(pattern: str, seed: int = 0) -> ReferenceSource:
    """One demonstration of ``pattern``, then the guard pose for 10 s. Seed 0: the nominal
    demonstration (amplitude 1, speed 1, no variation); any other seed: a random one
    (:data:`VARIED_DEMO`, drawn from that seed)."""
    kw: dict[str, Any] = {"variation": 0.0} if seed == 0 else dict(VARIED_DEMO)
    spec = ReferenceSpec(kind="repeat", patterns=(pattern,), gap_s=(10.0, 10.0), **kw)
    return make_reference(spec, seed)


def varied_model(sweep: PushSweepSpec, seed: int) -> Callable[[mujoco.MjModel], None] | None:
    """The simulated robot of a varied push-sweep run (None for seed 0, the nominal robot):
    each body's mass and inertia scaled by a factor in ``1 +- mass_scale``, the sliding
    friction of every geom by one factor in ``1 +- friction_scale``, each position servo's
    stiffness and damping by a factor in ``1 +- servo_scale`` (uniform, drawn from the seed).
    The controller keeps its nominal model: the variation is a model error, as on a real
    robot."""
    if seed == 0:
        return None

    def hook(m: mujoco.MjModel) -> None:
        rng = np.random.default_rng([seed, 0x6D6F64])  # the same robot at every call

        def u(scale: float, n: int) -> np.ndarray:
            return 1.0 + scale * rng.uniform(-1.0, 1.0, n)

        k = u(sweep.mass_scale, m.nbody - 1)
        m.body_mass[1:] *= k
        m.body_inertia[1:] *= k[:, None]
        m.geom_friction[:, 0] *= u(sweep.friction_scale, 1)[0]
        g = u(sweep.servo_scale, m.nu)
        m.actuator_gainprm[:, 0] *= g
        m.actuator_biasprm[:, 1:3] *= g[:, None]

    return hook


def _window(cfg: ControllerConfig, pattern: str, duration: float, seed: int = 0,
            model_hook: Callable[[mujoco.MjModel], None] | None = None
            ) -> tuple[float, float]:
    """(start, end) [s] of the first single-support phase of the pattern's run (else of the
    demonstration) on the simulated robot ``model_hook`` makes; see :func:`push_window`."""
    ref = pattern_reference(pattern, seed)
    res = run_closed_loop(cfg, ref, 8.0, model_hook=model_hook)
    rec = res.recorder
    single = np.flatnonzero(rec.phase[:rec.n] == PHASE_CODES["single"])
    if single.size:
        end = single[0]
        while end + 1 < rec.n and rec.phase[end + 1] == PHASE_CODES["single"]:
            end += 1
        t0, t1 = rec.t[single[0]], rec.t[end] + cfg.wbc_dt
    else:  # the first demonstration: from 0 to the first pattern switch (the 10 s hold)
        t0, t1 = 0.0, float(ref.history[1][0]) if len(ref.history) > 1 else rec.t[rec.n - 1]
    if t1 - t0 < duration:
        raise ConfigError(f"the {'single-support phase' if single.size else 'demonstration'} "
                          f"of {pattern} lasts {t1 - t0:.2f} s, shorter than the "
                          f"{duration} s push", field="push_sweep.during")
    return float(t0), float(t1)


def push_window(cfg: ControllerConfig, pattern: str, duration: float) -> float:
    """Start time [s] of a ``duration`` [s] push centred in the first single-support phase of
    ``pattern`` (:func:`pattern_reference`, nominal) under ``cfg``, on the WBC tick grid; for a
    pattern without single support, centred in the demonstration. Found by running the
    pattern once unpushed (the loop is deterministic, so a pushed run is the same up to the
    push). A varied seed's start: :func:`push_start`.

    Raises:
        ConfigError: the phase is shorter than the push.
    """
    t0, t1 = _window(cfg, pattern, duration)
    return round(0.5 * (t0 + t1 - duration) / cfg.wbc_dt) * cfg.wbc_dt


def survives_push(cfg: ControllerConfig, direction: tuple[float, float, float],
                  impulse: float, *, push_time: float = 1.0, duration: float = 0.1,
                  settle_s: float = 2.0, pattern: str | None = None, seed: int = 0,
                  model_hook: Callable[[mujoco.MjModel], None] | None = None,
                  log: list[dict[str, Any]] | None = None, clean: bool = True) -> bool:
    """True if the robot survives one trunk push: no fall within ``settle_s`` after it and,
    with ``clean``, no self-contact, joint-limit violation or NaN in the run; standing in
    guard, or -- ``pattern`` -- playing :func:`pattern_reference` of ``seed``;
    ``model_hook`` changes the simulated robot (:func:`varied_model`). ``log`` gets one
    record per run (impulse [N s], push_time [s], survived, fell, self_contacts,
    joint_limit_violations, nan_count, sim_s [s])."""

    push = Push(time=push_time, direction=direction, impulse=impulse, duration=duration)
    ref = ConstantReference(robot_model.STAND_POSE) if pattern is None else \
        pattern_reference(pattern, seed)
    res = run_closed_loop(cfg, ref, push_time + duration + settle_s, pushes=[push],
                          model_hook=model_hook)
    m = res.metrics
    dirty = int(m["self_contacts"]) + int(m["joint_limit_violations"]) + int(m["nan_count"])
    ok = not m["fell"] and not (clean and dirty)
    if log is not None:
        log.append({"impulse": float(impulse), "push_time": float(push_time), "survived": ok,
                    "fell": bool(m["fell"]), "self_contacts": int(m["self_contacts"]),
                    "joint_limit_violations": int(m["joint_limit_violations"]),
                    "nan_count": int(m["nan_count"]), "sim_s": float(m["sim_time_s"])})
    return ok


def push_start(cfg: ControllerConfig, sweep: PushSweepSpec, pattern: str | None,
               seed: int) -> float:
    """When [s] the pushes of one ``during`` entry start for ``seed``: seed 0 at
    ``push_time`` (standing) or in the middle of the pattern's single-support phase; any
    other seed moved by up to ``jitter_s`` either way (uniform, drawn from the seed and the
    entry; a pattern's push kept inside its phase), on the WBC tick grid."""
    if pattern is None:
        if seed == 0:
            return sweep.push_time
        start, lo, hi = sweep.push_time, 0.0, math.inf
    else:
        t0, t1 = _window(cfg, pattern, sweep.duration, seed, varied_model(sweep, seed))
        start, lo, hi = 0.5 * (t0 + t1 - sweep.duration), t0, t1 - sweep.duration
    if seed != 0:
        tag = zlib.crc32((pattern or STANDING).encode())
        off = float(np.random.default_rng([seed, tag]).uniform(-1.0, 1.0)) * sweep.jitter_s
        start = min(max(start + off, lo), hi)
    return round(start / cfg.wbc_dt) * cfg.wbc_dt


def push_sweep(cfg: ControllerConfig, sweep: PushSweepSpec, *, seed: int = 0,
               log: list[dict[str, Any]] | None = None) -> dict[str, float]:
    """Largest survived impulse [N s] per direction, for one seed (:func:`push_sweep_seeds`:
    every seed of ``sweep.seeds``): by bisection in [0, max_impulse], or -- ``method:
    first_fall`` -- the last impulse survived below the first one that did not, pushing every
    ``tolerance`` from the smallest up (survival is not monotone in the impulse: a bisection
    can step over a fall). Survived: :func:`survives_push` with ``sweep.clean`` (default: no
    fall, no self-contact, no joint-limit violation, no NaN).

    For every entry of ``sweep.during``: ``stand`` pushes the standing robot at
    ``push_time``; a pattern (e.g. ``kick_left``) pushes it in the middle of the pattern's
    first single-support phase (:func:`push_window`; ``push_time`` unused). Seed 0 is that
    nominal run; any other seed plays a random demonstration of the pattern
    (:func:`pattern_reference`) on a robot of randomised masses, friction and servo gains
    (:func:`varied_model`) and moves the push start (:func:`push_start`); every
    direction of an entry is pushed in the same situation. Keys: the direction for ``stand``
    (``forward``), ``<pattern>.<direction>`` otherwise (``kick_left.forward``). ``log`` gets
    one record per simulated run (with its ``key`` and ``seed``).
    """

    out = {}
    for during in sweep.during:
        pattern = None if during == STANDING else during
        t_push = push_start(cfg, sweep, pattern, seed)
        for name in sweep.directions:
            d = NAMED_DIRECTIONS[name]
            key = name if pattern is None else f"{pattern}.{name}"
            runs: list[dict[str, Any]] = []
            kw = {"push_time": t_push, "duration": sweep.duration, "seed": seed,
                  "settle_s": sweep.settle_s, "pattern": pattern, "log": runs,
                  "model_hook": varied_model(sweep, seed), "clean": sweep.clean}
            out[key] = (_first_fall if sweep.method == "first_fall" else _bisect)(
                cfg, d, sweep, kw)
            if log is not None:
                log.extend({"key": key, "seed": int(seed), **r} for r in runs)
    return out


def _bisect(cfg: ControllerConfig, d: tuple[float, float, float], sweep: PushSweepSpec,
            kw: dict[str, Any]) -> float:
    lo, hi = 0.0, sweep.max_impulse
    if survives_push(cfg, d, hi, **kw):
        return hi
    while hi - lo > sweep.tolerance:
        mid = 0.5 * (lo + hi)
        if survives_push(cfg, d, mid, **kw):
            lo = mid
        else:
            hi = mid
    return lo


def _first_fall(cfg: ControllerConfig, d: tuple[float, float, float], sweep: PushSweepSpec,
                kw: dict[str, Any]) -> float:
    n = int(math.floor(sweep.max_impulse / sweep.tolerance + 1e-9))
    last = 0.0
    for k in range(1, n + 1):
        x = k * sweep.tolerance
        if not survives_push(cfg, d, x, **kw):
            return last
        last = x
    return last


def seed_summary(by_seed: dict[int, dict[str, float]]) -> dict[str, dict[str, float]]:
    """``min``, ``median`` and ``max`` over the seeds of every key of the per-seed tables (a
    key missing from a seed's table: over the seeds that have it)."""
    keys = list(dict.fromkeys(k for t in by_seed.values() for k in t))
    vals = {k: np.array([t[k] for t in by_seed.values() if k in t]) for k in keys}
    return {stat: {k: float(f(v)) for k, v in vals.items()}
            for stat, f in (("min", np.min), ("median", np.median), ("max", np.max))}


def push_sweep_seeds(cfg: ControllerConfig, sweep: PushSweepSpec, *,
                     log: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """:func:`push_sweep` for every seed of ``sweep.seeds``, one after the other (``mimetic
    sweep`` runs them as parallel Ray tasks). Returns ``by_seed`` {seed: table} and
    :func:`seed_summary`'s ``min``, ``median``, ``max`` tables; ``min`` is the smallest of
    the seeds' limits."""
    by_seed = {int(s): push_sweep(cfg, sweep, seed=int(s), log=log) for s in sweep.seeds}
    return {"by_seed": by_seed, **seed_summary(by_seed)}


def push_table_text(table: dict[str, float], duration: float) -> str:
    """The push-sweep table as text: one row per direction, one column per ``during``."""
    cols: list[str] = []
    rows: dict[str, dict[str, float]] = {}
    for key, v in table.items():
        during, _, name = key.rpartition(".")
        during = during or STANDING
        if during not in cols:
            cols.append(during)
        rows.setdefault(name, {})[during] = v
    lines = [f"largest survived {duration:g} s trunk push [N s] (survived: no fall and, "
             "unless push_sweep.clean is false, no self-contact, limit violation or NaN)",
             f"{'direction':<15}" + "".join(f"{c:>12}" for c in cols)]
    for name, vals in rows.items():
        lines.append(f"{name:<15}" + "".join(
            f"{vals[c]:>12.3f}" if c in vals else f"{'-':>12}" for c in cols))
    return "\n".join(lines)
