"""The measurement and metric shortcuts agree with the plain definitions: foot forces and CoP
with mj_contactForce, the vectorised support margins with the hull + signed_margin."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.geometry import convex_hull, foot_corners, signed_margin
from mimetic_control.loop import run_closed_loop
from mimetic_control.measurement import Measurement, MujocoSensors
from mimetic_control.metrics import support_margins
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import make_reference
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path


def _contact_truth(m: mujoco.MjModel, d: mujoco.MjData, sensors: MujocoSensors
                   ) -> tuple[float, float, np.ndarray]:
    """Foot normal forces and CoP from mj_contactForce, contact by contact."""
    f6 = np.zeros(6)
    fl = fr = fz = 0.0
    p = np.zeros(2)
    feet = {sensors.foot_body["left"]: "left", sensors.foot_body["right"]: "right"}
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        if (b1 == 0) == (b2 == 0):
            continue  # robot-robot: not a floor force
        mujoco.mj_contactForce(m, d, i, f6)
        fn = f6[0]
        if fn <= 0:
            continue
        side = feet.get(b2 if b1 == 0 else b1)
        fl += fn if side == "left" else 0.0
        fr += fn if side == "right" else 0.0
        fz += fn
        p += fn * c.pos[:2]
    return fl, fr, p / fz if fz > 0 else np.full(2, np.nan)


def test_foot_forces_and_cop_match_mj_contact_force() -> None:
    m, d = robot_model.load_mujoco()
    sensors = MujocoSensors(m)
    sensors.set_velocity_filter(20.0, 0.01)
    meas = Measurement()
    rng = np.random.default_rng(0)
    act = robot_model.actuator_indices(m)
    lo, hi = robot_model.joint_limits()
    checked = 0
    for k in range(400):  # the robot wobbling on its servos, lifting feet now and then
        if k % 40 == 0:
            q = np.clip(robot_model.STAND_POSE + rng.normal(0, 0.15, 20), lo, hi)
            d.ctrl[act] = q
        mujoco.mj_step(m, d, 5)
        sensors.read(d, meas)
        fl, fr, cop = _contact_truth(m, d, sensors)
        assert abs(meas.foot_force["left"] - fl) < 1e-9
        assert abs(meas.foot_force["right"] - fr) < 1e-9
        if np.isfinite(cop).all():
            np.testing.assert_allclose(meas.cop, cop, atol=1e-12)
            checked += 1
        else:
            assert not np.isfinite(meas.cop).any()
    assert checked > 300


def test_vectorised_support_margins_equal_hull_signed_margin() -> None:
    rng = np.random.default_rng(1)
    half = (robot_model.FOOT_SOLE_SIZE[0] / 2, robot_model.FOOT_SOLE_SIZE[1] / 2)
    k = 600
    feet = np.zeros((k, 2, 3))
    feet[:, 0, :2] = rng.normal([0.01, 0.056], 0.02, (k, 2))
    feet[:, 1, :2] = rng.normal([0.01, -0.056], 0.02, (k, 2))
    feet[:, :, 2] = rng.normal(0.0, 0.3, (k, 2))
    mask = np.array([(True, True), (True, False), (False, True)])[rng.integers(0, 3, k)]
    pts = rng.normal([0.01, 0.0], [0.06, 0.09], (k, 2))  # inside and outside
    got = support_margins(pts, feet, mask, half)
    for i in range(k):
        corners = [foot_corners(feet[i, s, :2], feet[i, s, 2], *half)
                   for s in range(2) if mask[i, s]]
        poly = convex_hull(np.vstack(corners))
        assert abs(got[i] - signed_margin(pts[i], poly)) < 1e-12, i
    assert (got > 0).sum() > 100 and (got < 0).sum() > 100


def _run(name: str, seconds: float, **metrics: float) -> tuple[dict, np.ndarray]:
    spec = load_scenario(resolve_scenario_path(name))
    cfg = load_config()
    cfg = replace(cfg, metrics=replace(cfg.metrics, **metrics))
    res = run_closed_loop(cfg, make_reference(spec.reference, 0), seconds)
    rec = res.recorder
    rec.finalize()
    return res.metrics, rec.cop_margin[:rec.n]


def test_cop_edge_time_counts_the_ticks_a_foot_rolls_on_its_edge() -> None:
    # the duck rises from its crouch at about 1 s with the CoP on the heels (rolling back),
    # which the minimum margin (about 0 in any run that rolls at all) cannot tell apart
    duck, cm = _run("duck", 1.3)
    edge = np.isfinite(cm) & (cm < 0.002)
    assert duck["cop_edge_s"] == pytest.approx(np.count_nonzero(edge) * 0.01)
    assert duck["cop_edge_s"] >= 0.05
    assert duck["min_cop_margin_m"] < 1e-4
    wide, _ = _run("duck", 1.3, cop_edge_m=0.02)  # a wider edge band counts more ticks
    assert wide["cop_edge_s"] > duck["cop_edge_s"]
    guard, cm = _run("guard", 1.3)  # the guard stands on flat feet: never on an edge
    assert guard["cop_edge_s"] == 0.0 and np.nanmin(cm) > 0.02
