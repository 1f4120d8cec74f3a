"""Scenario spec + seed -> reference source, pushes and controller config."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.config import ControllerConfig, load_config, packaged_config
from mimetic_control.loop import Push
from mimetic_control.probe import ProbeReference
from mimetic_control.reference import ConstantReference, ReferenceSource, Segment, SegmentReference
from mimetic_robot import model as robot_model
from mimetic_robot import motions
from mimetic_scenarios.imitation import ImitationConfig, open_imitation
from mimetic_scenarios.schema import ImitateStreamSpec, ReferenceSpec, ScenarioSpec

from mimetic.config import check_option
from mimetic.errors import ConfigError
from mimetic.stream.source import DEFAULT_CONNECT_S, parse_udp_source


def _demo_segment(spec: ReferenceSpec, name: str, rng: np.random.Generator, start: float,
                  max_length: float | None = None) -> Segment:
    amp = float(rng.uniform(*spec.amplitude))
    spd = float(rng.uniform(*spec.speed))
    demo = motions.sample_demonstration(name, rng, amplitude=amp, speed=spd,
                                        variation=spec.variation, dt=0.03)
    length = len(demo.q) * demo.dt
    if max_length is not None:
        length = min(length, max_length)
    return Segment(start=start, length=length, name=name, q=np.asarray(demo.q),
                   dt=float(demo.dt), support=np.asarray(demo.support).astype(str))


def _hold_segment(start: float, length: float) -> Segment:
    q = np.asarray(robot_model.STAND_POSE, dtype=float)[None, :]
    return Segment(start=start, length=length, name="hold", q=q, dt=max(length, 1e-3),
                   support=np.array(["double"]))


def make_reference(spec: ReferenceSpec, seed: int) -> ReferenceSource:
    """Reference source of a scenario (deterministic for ``seed``).

    - ``stand``: STAND_POSE forever;
    - ``repeat``: random demonstrations of the listed patterns back to back, a guard-pose hold
      of ``gap_s`` (uniform) between them;
    - ``switch_storm``: a new random pattern every ``switch_interval_s`` (uniform) seconds,
      cutting the running demonstration mid-way;
    - ``probe``: the self-collision probe (:class:`mimetic_control.probe.ProbeReference`, fixed
      poses driving the limbs into each other; ``seed`` unused).
    """
    if spec.kind == "stand":
        return ConstantReference(robot_model.STAND_POSE)
    if spec.kind == "probe":
        return ProbeReference()
    rng = np.random.default_rng(seed)
    patterns = list(spec.patterns)
    state = {"gap_next": False}

    def next_repeat(start: float) -> Segment:
        if state["gap_next"] and spec.gap_s[1] > 0:
            state["gap_next"] = False
            gap = float(rng.uniform(*spec.gap_s))
            if gap > 0:
                return _hold_segment(start, gap)
        state["gap_next"] = True
        name = patterns[int(rng.integers(len(patterns)))]
        return _demo_segment(spec, name, rng, start)

    def next_storm(start: float) -> Segment:
        name = patterns[int(rng.integers(len(patterns)))]
        length = float(rng.uniform(*spec.switch_interval_s))
        return _demo_segment(spec, name, rng, start, max_length=length)

    fn = next_repeat if spec.kind == "repeat" else next_storm
    return SegmentReference(fn, robot_model.STAND_POSE)


def make_imitation(spec: ScenarioSpec, seed: int, *, source: str | None = None,
                   connect_s: float | None = None) -> Any:
    """The ``imitate`` reference of a scenario (an ``ImitationSession``).

    Args:
        spec: a scenario whose reference kind is ``imitate``.
        seed: seeds the robot's training demonstrations and the performed patterns.
        source: overrides the YAML's person: a motion file (absolute or relative to
            ``$MIMETIC_DATA``) or ``udp:[HOST:]PORT`` for the live stream (127.0.0.1 by
            default; another host needs a stream key, :mod:`mimetic.stream.auth`).
        connect_s: stream only: overrides ``imitate.stream.connect_s`` (``--connect-s``;
            default the YAML's, else :data:`~mimetic.stream.source.DEFAULT_CONNECT_S`).

    Raises:
        ConfigError: not an imitate scenario; a bad ``udp:`` source or ``connect_s``.
        DataNotFoundError: the file is missing. StreamConnectError: no sender in time.
    """

    im = spec.imitate
    if spec.reference.kind != "imitate" or im is None:
        raise ConfigError(f"scenario {spec.name!r} is not an imitate scenario", field="reference")
    cfg = ImitationConfig(seed=int(seed), hysteresis=im.hysteresis, perform=im.perform,
                          arm_swing=im.arm_swing, min_var=im.min_var, n_train=im.n_train)
    stream = im.stream
    file = im.source or None
    host, port = "127.0.0.1", (None if stream is None else stream.port)
    if source is not None:
        udp = parse_udp_source(source)
        if udp is not None:
            (host, port), file = udp, None
        else:
            port, file = None, source
    if connect_s is not None:
        connect_s = check_option(connect_s, ImitateStreamSpec, "connect_s", "--connect-s")
    elif stream is not None:
        connect_s = stream.connect_s
    if port is not None:
        return open_imitation(stream_port=port, stream_host=host, cfg=cfg,
                              connect_s=DEFAULT_CONNECT_S if connect_s is None else connect_s,
                              person=stream.person if stream is not None else 0)
    return open_imitation(file, cfg=cfg)


def make_pushes(spec: ScenarioSpec) -> list[Push]:
    """The scenario's pushes as loop pushes."""
    return [Push(time=p.time, direction=p.vector(), impulse=p.impulse, duration=p.duration)
            for p in spec.pushes]


def controller_config(spec: ScenarioSpec, scenario_path: Path | None) -> ControllerConfig:
    """The controller config named by the scenario (``default`` = the packaged one; a
    packaged name such as ``stepping_off``; else a path relative to the scenario)."""
    if spec.controller == "default":
        return load_config()
    packaged = packaged_config(spec.controller)
    if packaged is not None:
        return load_config(packaged)
    p = Path(spec.controller)
    if not p.is_absolute() and scenario_path is not None:
        p = scenario_path.parent / p
    return load_config(p)
