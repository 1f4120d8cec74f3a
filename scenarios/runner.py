"""Run a scenario in the MuJoCo closed loop: :func:`run_scenario` (one run, headless or with a
frame callback) and :func:`push_sweep` (the push bisection). The command ``mimetic run`` around
them is :mod:`mimetic_scenarios.run_cli`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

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


def pattern_reference(pattern: str) -> ReferenceSource:
    """One nominal demonstration of ``pattern`` (amplitude 1, speed 1, no variation: the same
    for every seed), then the guard pose for 10 s."""
    spec = ReferenceSpec(kind="repeat", patterns=(pattern,), variation=0.0, gap_s=(10.0, 10.0))
    return make_reference(spec, 0)


def push_window(cfg: ControllerConfig, pattern: str, duration: float) -> float:
    """Start time [s] of a ``duration`` [s] push centred in the first single-support phase of
    ``pattern`` (:func:`pattern_reference`) under ``cfg``, on the WBC tick grid; for a pattern
    without single support, centred in the demonstration. Found by running the pattern once
    unpushed (the loop is deterministic, so a pushed run is the same up to the push).

    Raises:
        ConfigError: the phase is shorter than the push.
    """
    ref = pattern_reference(pattern)
    res = run_closed_loop(cfg, ref, 8.0)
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
    start = 0.5 * (t0 + t1 - duration)
    return round(start / cfg.wbc_dt) * cfg.wbc_dt


def survives_push(cfg: ControllerConfig, direction: tuple[float, float, float],
                  impulse: float, *, push_time: float = 1.0, duration: float = 0.1,
                  settle_s: float = 2.0, pattern: str | None = None,
                  log: list[dict[str, Any]] | None = None) -> bool:
    """True if the robot survives one trunk push (no fall within ``settle_s`` after it):
    standing in guard, or -- ``pattern`` -- playing :func:`pattern_reference`. ``log`` gets
    one record per run (impulse [N s], push_time [s], survived, sim_s [s])."""

    push = Push(time=push_time, direction=direction, impulse=impulse, duration=duration)
    ref = ConstantReference(robot_model.STAND_POSE) if pattern is None else \
        pattern_reference(pattern)
    res = run_closed_loop(cfg, ref, push_time + duration + settle_s, pushes=[push])
    ok = not res.metrics["fell"]
    if log is not None:
        log.append({"impulse": float(impulse), "push_time": float(push_time), "survived": ok,
                    "sim_s": float(res.metrics["sim_time_s"])})
    return ok


def push_sweep(cfg: ControllerConfig, sweep: PushSweepSpec, *,
               log: list[dict[str, Any]] | None = None) -> dict[str, float]:
    """Largest survived impulse [N s] per direction, by bisection in [0, max_impulse].

    For every entry of ``sweep.during``: ``stand`` pushes the standing robot at
    ``push_time``; a pattern (e.g. ``kick_left``) pushes it in the middle of the pattern's
    first single-support phase (:func:`push_window`; ``push_time`` unused). Keys: the
    direction for ``stand`` (``forward``), ``<pattern>.<direction>`` otherwise
    (``kick_left.forward``). ``log`` gets one record per simulated run (with its ``key``).
    """

    out = {}
    for during in sweep.during:
        pattern = None if during == STANDING else during
        t_push = sweep.push_time if pattern is None else push_window(cfg, pattern,
                                                                      sweep.duration)
        for name in sweep.directions:
            d = NAMED_DIRECTIONS[name]
            key = name if pattern is None else f"{pattern}.{name}"
            runs: list[dict[str, Any]] = []
            kw = {"push_time": t_push, "duration": sweep.duration,
                  "settle_s": sweep.settle_s, "pattern": pattern, "log": runs}
            lo, hi = 0.0, sweep.max_impulse
            if survives_push(cfg, d, hi, **kw):
                lo = hi
            while hi - lo > sweep.tolerance:
                mid = 0.5 * (lo + hi)
                if survives_push(cfg, d, mid, **kw):
                    lo = mid
                else:
                    hi = mid
            out[key] = lo
            if log is not None:
                log.extend({"key": key, **r} for r in runs)
    return out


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
    lines = [f"largest survived {duration:g} s trunk push [N s]",
             f"{'direction':<15}" + "".join(f"{c:>12}" for c in cols)]
    for name, vals in rows.items():
        lines.append(f"{name:<15}" + "".join(
            f"{vals[c]:>12.3f}" if c in vals else f"{'-':>12}" for c in cols))
    return "\n".join(lines)
