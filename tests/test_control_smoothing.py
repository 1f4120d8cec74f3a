"""Ruckig smoothing: limits respected at pattern switches, converges to the target."""

from __future__ import annotations

import numpy as np
from mimetic_control.smoothing import RuckigSmoother
from mimetic_robot import model as robot_model
from mimetic_robot import motions
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization


def _run(smoother: RuckigSmoother, targets: np.ndarray, dq: np.ndarray | None = None,
         ddq: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    P, V, A = [], [], []
    for k, tgt in enumerate(targets):
        P.append(smoother.update(tgt, None if dq is None else dq[k],
                                 None if ddq is None else ddq[k]))
        V.append(smoother.velocity.copy())
        A.append(smoother.acceleration.copy())
    return np.array(P), np.array(V), np.array(A)


def test_switches_respect_velocity_acceleration_jerk_limits() -> None:
    rng = np.random.default_rng(3)
    n, dt = 20, 0.01
    vmax = rng.uniform(1.0, 4.0, n)
    amax = rng.uniform(10.0, 40.0, n)
    jmax = rng.uniform(100.0, 800.0, n)
    s = RuckigSmoother(dt, vmax, amax, jmax)
    s.reset(np.zeros(n))
    # random pattern switches (jumps of up to 1.5 rad) every 0.2-1 s, sinusoids in between
    targets, level, k = [], rng.uniform(-1, 1, n), 0
    while k < 1500:
        length = int(rng.integers(20, 100))
        level = rng.uniform(-1.5, 1.5, n)
        for i in range(length):
            targets.append(level + 0.2 * np.sin(0.05 * (k + i)))
        k += length
    targets = np.array(targets)
    P, V, A = _run(s, targets)
    tol = 1e-6
    assert np.all(np.abs(V) <= vmax + tol)
    assert np.all(np.abs(A) <= amax + tol)
    jerk = np.abs(np.diff(A, axis=0)) / dt
    assert np.all(jerk <= jmax * (1 + 1e-6) + tol)
    # position is the integral of the velocity (no teleporting)
    assert np.all(np.abs(np.diff(P, axis=0)) <= vmax * dt + 1e-6)
    assert s.errors == 0


def test_converges_to_a_constant_target() -> None:
    s = RuckigSmoother(0.01, [3.0] * 4, [20.0] * 4, [300.0] * 4)
    s.reset(np.zeros(4))
    tgt = np.array([1.0, -0.5, 0.2, 0.0])
    P, _, _ = _run(s, np.tile(tgt, (300, 1)))
    np.testing.assert_allclose(P[-1], tgt, atol=1e-6)
    np.testing.assert_allclose(s.velocity, 0.0, atol=1e-6)


def test_tracks_a_slow_reference_with_small_lag() -> None:
    s = RuckigSmoother(0.01, [3.0], [20.0], [300.0])
    t = np.arange(500) * 0.01
    ref = 0.3 * np.sin(2 * np.pi * 0.5 * t)[:, None]
    w = 2 * np.pi * 0.5
    dref = (0.3 * w * np.cos(w * t))[:, None]
    ddref = (-0.3 * w * w * np.sin(w * t))[:, None]
    s.reset(ref[0])
    P, _, _ = _run(s, ref, dref, ddref)
    assert np.max(np.abs(P[100:] - ref[100:])) < 0.01


def _plain_ruckig(dt: float, vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray,
                  q0: np.ndarray, targets: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
                  ) -> np.ndarray:
    """The straightforward use of Ruckig: every input field set at every tick, the state
    clipped to the limits, the target velocity / acceleration clipped to 90 % (retried with
    zero target acceleration, then at rest, as the smoother documents)."""
    n = len(vmax)
    otg, inp, out = Ruckig(n, dt), InputParameter(n), OutputParameter(n)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = (x.tolist() for x in (vmax, amax,
                                                                                  jmax))
    inp.synchronization = Synchronization.No
    p, v, a = q0.copy(), np.zeros(n), np.zeros(n)
    got = []
    for q, dq, ddq in targets:
        inp.current_position = p.tolist()
        inp.current_velocity = np.clip(v, -vmax, vmax).tolist()
        inp.current_acceleration = np.clip(a, -amax, amax).tolist()
        inp.target_position = q.tolist()
        vt = np.clip(dq, -0.9 * vmax, 0.9 * vmax)
        at = np.clip(ddq, -0.9 * amax, 0.9 * amax)
        for vel, acc in ((vt, at), (vt, 0.0 * at), (0.0 * vt, 0.0 * at)):  # the retry ladder
            inp.target_velocity, inp.target_acceleration = vel.tolist(), acc.tolist()
            try:
                if otg.update(inp, out) in (Result.Working, Result.Finished):
                    break
            except RuckigError:
                pass
        else:
            raise AssertionError("no Ruckig step")
        p, v, a = (np.asarray(x, dtype=float) for x in (out.new_position, out.new_velocity,
                                                         out.new_acceleration))
        got.append(p)
    return np.array(got)


def test_cached_input_gives_exactly_the_plain_ruckig_result() -> None:
    """The smoother keeps Ruckig's input between decisions (its state passed on, targets set
    once per decision): the positions are bit-identical to setting every field every tick."""
    rng = np.random.default_rng(0)
    vmax, amax, jmax = np.full(20, 3.0), np.full(20, 20.0), np.full(20, 300.0)
    demo = np.asarray(motions.sample_demonstration("kick_left", rng).q)
    targets, q, dq, ddq = [], robot_model.STAND_POSE.copy(), np.zeros(20), np.zeros(20)
    for k in range(3 * len(demo)):  # a decision every 3rd tick, held in between
        if k % 3 == 0:
            qn = demo[k // 3].copy()
            dqn = (qn - q) / 0.03
            q, dq, ddq = qn, dqn, (dqn - dq) / 0.03
        targets.append((q, dq, ddq))
    s = RuckigSmoother(0.01, vmax, amax, jmax)
    s.reset(robot_model.STAND_POSE)
    got = np.array([s.update(*t) for t in targets])
    want = _plain_ruckig(0.01, vmax, amax, jmax, robot_model.STAND_POSE, targets)
    assert np.abs(np.diff(want, axis=0)).max() > 0.02  # the reference moves
    assert np.array_equal(got, want)
