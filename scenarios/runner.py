"""Run a scenario in the MuJoCo closed loop: :func:`run_scenario` (one run, headless or with a
frame callback) and :func:`push_sweep` (the push bisection). The command ``mimetic run`` around
them is :mod:`mimetic_scenarios.run_cli`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import controller_config, make_imitation, make_pushes, make_reference
from mimetic_scenarios.fight.run import run_fight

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
                        cfg, frame_callback=frame_callback).result
        res.metrics.update(scenario=spec.name, seed=int(seed))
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
    return res


def survives_push(cfg: ControllerConfig, direction: tuple[float, float, float],
                  impulse: float, *, push_time: float = 1.0, duration: float = 0.1,
                  settle_s: float = 2.0) -> bool:
    """True if the standing robot survives one trunk push (no fall within ``settle_s``)."""

    push = Push(time=push_time, direction=direction, impulse=impulse, duration=duration)
    res = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE),
                          push_time + duration + settle_s, pushes=[push])
    return not res.metrics["fell"]


def push_sweep(cfg: ControllerConfig, sweep: PushSweepSpec) -> dict[str, float]:
    """Largest survived impulse [N s] per direction, by bisection in [0, max_impulse]."""

    out = {}
    for name in sweep.directions:
        d = NAMED_DIRECTIONS[name]
        kw = {"push_time": sweep.push_time, "duration": sweep.duration,
              "settle_s": sweep.settle_s}
        lo, hi = 0.0, sweep.max_impulse
        if survives_push(cfg, d, hi, **kw):
            out[name] = hi
            continue
        while hi - lo > sweep.tolerance:
            mid = 0.5 * (lo + hi)
            if survives_push(cfg, d, mid, **kw):
                lo = mid
            else:
                hi = mid
        out[name] = lo
    return out
