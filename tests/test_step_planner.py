"""The capture-point step planner (control/step_planner.py): the QP's answers against the LIP.

Every check runs the real QP (OSQP through a persistent workspace, and once through
qpsolvers); the linear-inverted-pendulum prediction is checked against a numerical integration
of the pendulum, the QP's optimum against a brute-force grid over the same feasible set.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from mimetic_control.config import SteppingConfig, load_config
from mimetic_control.geometry import foot_corners, signed_margin
from mimetic_control.step_planner import (
    SIDE_SIGN,
    StepPlanError,
    StepPlanner,
    predict_capture_point,
)

from mimetic.errors import ConfigError, MimeticError

OMEGA = math.sqrt(9.81 / 0.3)
FOOT_HALF = (0.05, 0.03)
LEFT = np.array([0.0, 0.056, 0.0])
RIGHT = np.array([0.0, -0.056, 0.0])

# the planner's own test values (not the shipped tuning), on top of the shipped block
CFG = dataclasses.replace(
    load_config().stepping, enabled=True, trigger_margin_m=0.0, predict_s=0.05,
    step_time_min_s=0.12, step_time_max_s=0.5, step_time_nominal_s=0.2, swing_speed_mps=1.0,
    reach_forward_m=0.1, reach_backward_m=0.08, reach_outward_m=0.2, reach_diagonal_m=0.16,
    min_width_m=0.06, min_foot_gap_m=0.01, nominal_width_m=0.112, max_steps=3,
    cop_fraction=0.5, capture_margin_m=0.005, capture_blend=0.0, double_support_s=0.05,
    weight_capture=1.0, weight_nominal=0.01, weight_time=0.001)


def planner(**changes: object) -> StepPlanner:
    return StepPlanner(dataclasses.replace(CFG, **changes), OMEGA, FOOT_HALF)


def local(pos: np.ndarray, stance_pose: np.ndarray, swing_side: str) -> np.ndarray:
    """Landing position in the stance frame, y' toward the swing foot's own side."""
    c, s = math.cos(stance_pose[2]), math.sin(stance_pose[2])
    d = np.asarray(pos) - stance_pose[:2]
    x, y = c * d[0] + s * d[1], -s * d[0] + c * d[1]
    return np.array([x, SIDE_SIGN[swing_side] * y])


def random_states(n: int, seed: int = 0):
    """Random stance side, stance yaw, capture point, swing position."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        stance = ("left", "right")[int(rng.integers(2))]
        yaw = float(rng.uniform(-0.5, 0.5))
        st = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), yaw])
        sgn = -SIDE_SIGN[stance]
        c, s = math.cos(yaw), math.sin(yaw)
        sw = st[:2] + np.array([-s, c]) * sgn * 0.112
        xi = st[:2] + rng.uniform(-0.2, 0.2, 2)
        yield stance, st, sw, xi


def test_forward_push_steps_forward_and_captures() -> None:
    pl = planner()
    # standing, capture point 3 cm beyond the toes, slightly to the right: the right foot
    # carries (the capture point is nearer it), the left one steps forward
    plan = pl.plan_from_double(np.array([0.08, -0.02]), LEFT, RIGHT)
    step = plan.first
    assert plan.captured and not plan.needs_more_steps and len(plan.steps) == 1
    assert step.side == "left" and step.stance == "right"
    u = local(step.position, RIGHT, "left")
    assert 0.05 < u[0] <= CFG.reach_forward_m + 1e-9  # a forward step of a few centimetres
    assert CFG.min_width_m <= u[1] <= 0.15               # on its own side, about hip width
    # the capture point at touchdown lies in the new foot's sole, with the margin
    sole = foot_corners(step.position, step.yaw, *FOOT_HALF)
    assert signed_margin(step.capture_point, sole) >= CFG.capture_margin_m
    assert step.margin_m >= CFG.capture_margin_m
    # mirrored push: the right foot steps, mirrored
    plan_m = pl.plan_from_double(np.array([0.08, 0.02]), LEFT, RIGHT)
    assert plan_m.first.side == "right"
    np.testing.assert_allclose(plan_m.first.position * (1, -1), step.position, atol=1e-5)


def test_step_size_grows_with_the_push() -> None:
    pl = planner(reach_forward_m=0.3, reach_diagonal_m=0.4)  # reach not binding
    xs = []
    for cx in (0.06, 0.07, 0.08):
        plan = pl.plan(np.array([cx, 0.0]), "left", LEFT, RIGHT[:2])
        xs.append(plan.first.position[0])
    assert xs[0] < xs[1] < xs[2]


def test_lip_prediction_matches_integrated_pendulum() -> None:
    """The capture point at touchdown is where the pendulum, integrated with the CoP held at
    the planner's CoP, really puts it."""
    pl = planner()
    xi0 = np.array([0.09, 0.01])
    step = pl.plan(xi0, "left", LEFT, RIGHT[:2]).first
    # CoP the planner assumes: cop_fraction of the way to the sole point nearest xi0
    rel = xi0 - LEFT[:2]
    p = LEFT[:2] + CFG.cop_fraction * np.clip(rel, (-0.05, -0.03), (0.05, 0.03))
    c, v = LEFT[:2] + np.array([0.01, -0.01]), None
    v = (xi0 - c) * OMEGA  # a CoM state with this capture point
    dt = 1e-5
    for _ in range(int(round(step.duration_s / dt))):
        v = v + OMEGA ** 2 * (c - p) * dt
        c = c + v * dt
    np.testing.assert_allclose(c + v / OMEGA, step.capture_point, atol=5e-4)


def test_lateral_push_steps_the_outer_foot() -> None:
    # capture point 4 mm outside the left sole: a quick wide side step of the left foot
    # captures it; the right foot may not cross over (stepping it first next to the left one
    # needs a second step of the left foot)
    pl = planner(step_time_min_s=0.08, reach_outward_m=0.22, reach_diagonal_m=0.2,
                 cop_fraction=1.0, capture_margin_m=0.002)
    inner = pl.plan(np.array([0.0, 0.09]), "left", LEFT, RIGHT[:2])
    assert len(inner.steps) == 2 and inner.steps[1].side == "left"
    plan = pl.plan_from_double(np.array([0.0, 0.09]), LEFT, RIGHT)
    assert plan.captured
    step = plan.first
    assert step.side == "left" and step.stance == "right"
    assert step.position[1] > LEFT[1] + 0.05  # outward, wider than the guard stance
    # and to the right: the right foot, mirrored
    plan_r = pl.plan_from_double(np.array([0.0, -0.09]), LEFT, RIGHT)
    assert plan_r.first.side == "right" and plan_r.first.position[1] < RIGHT[1] - 0.05


def test_reach_limits_bind() -> None:
    pl = planner(max_steps=1)
    fwd = pl.plan(np.array([0.2, -0.056]), "right", RIGHT, LEFT[:2]).first
    assert fwd.position[0] == pytest.approx(CFG.reach_forward_m, abs=1e-6)
    back = pl.plan(np.array([-0.2, -0.056]), "right", RIGHT, LEFT[:2]).first
    assert back.position[0] == pytest.approx(-CFG.reach_backward_m, abs=1e-6)
    out = pl.plan(np.array([0.0, 0.5]), "right", RIGHT, LEFT[:2]).first
    assert local(out.position, RIGHT, "left")[1] == pytest.approx(CFG.reach_outward_m, abs=1e-6)
    # the corner cut: forward and outward at once
    diag = pl.plan(np.array([0.3, 0.4]), "right", RIGHT, LEFT[:2]).first
    u = local(diag.position, RIGHT, "left")
    assert abs(u[0]) + abs(u[1] - CFG.nominal_width_m) == pytest.approx(CFG.reach_diagonal_m,
                                                                        abs=1e-6)
    assert u[0] < CFG.reach_forward_m - 0.01


def test_legs_never_cross_and_soles_keep_apart() -> None:
    pl = planner()
    y_min = max(CFG.min_width_m, 2 * FOOT_HALF[1] + CFG.min_foot_gap_m)
    n = 0
    for stance, st, sw, xi in random_states(150, seed=1):
        plan = pl.plan(xi, stance, st, sw)
        pose = st
        for step in plan.steps:
            u = local(step.position, pose, step.side)
            assert u[1] >= y_min - 1e-6, (stance, st, xi, step)
            assert -CFG.reach_backward_m - 1e-6 <= u[0] <= CFG.reach_forward_m + 1e-6
            assert u[1] <= CFG.reach_outward_m + 1e-6
            pose = np.array([*step.position, step.yaw])
            n += 1
    assert n > 150  # several multi-step plans among them


def test_step_time_within_bounds() -> None:
    pl = planner()
    for k, (stance, st, sw, xi) in enumerate(random_states(150, seed=2)):
        elapsed = 0.0 if k % 2 == 0 else 0.05 * (k % 6)  # re-planning during a swing
        plan = pl.plan(xi, stance, st, sw, elapsed_s=elapsed)
        t_prev, start = 0.0, sw
        for i, step in enumerate(plan.steps):
            assert CFG.step_time_min_s - 1e-6 <= step.duration_s <= CFG.step_time_max_s + 1e-6
            own = step.duration_s - (elapsed if i == 0 else 0.0)  # time left in this step
            dist = float(np.hypot(*(step.position - start)))
            assert own >= dist / CFG.swing_speed_mps - 1e-3  # the swing can get there
            assert step.touchdown_s > t_prev
            t_prev = step.touchdown_s
            start = (st if i == 0 else plan.steps[i - 1].position)[:2]


def test_huge_push_needs_more_steps() -> None:
    pl = planner()
    plan = pl.plan_from_double(np.array([0.5, 0.0]), LEFT, RIGHT)
    assert plan.needs_more_steps and not plan.captured
    assert len(plan.steps) == CFG.max_steps
    assert plan.residual_m > 0.1 and plan.residual[0] > 0.1
    # a push one step handles is not reported as needing more
    small = pl.plan_from_double(np.array([0.06, 0.0]), LEFT, RIGHT)
    assert small.captured and small.residual_m == 0.0


def test_two_steps_when_one_is_not_enough() -> None:
    # reach 6 cm: a capture point 1 cm beyond the stance toes needs a second step
    pl = planner(reach_forward_m=0.06, reach_diagonal_m=0.1, step_time_min_s=0.1)
    plan = pl.plan(np.array([0.06, 0.056]), "left", LEFT, RIGHT[:2])
    assert len(plan.steps) == 2 and plan.captured, plan
    assert plan.steps[0].margin_m < CFG.capture_margin_m
    assert plan.steps[1].side == "left" and plan.steps[1].stance == "right"
    one = planner(reach_forward_m=0.06, reach_diagonal_m=0.1, step_time_min_s=0.1,
                  max_steps=1).plan(np.array([0.06, 0.056]), "left", LEFT, RIGHT[:2])
    assert one.needs_more_steps and one.residual_m > 0
    assert one.first.position[0] == pytest.approx(plan.first.position[0], abs=1e-6)


def grid_cost(cfg: SteppingConfig, p: np.ndarray, x0: np.ndarray, ux: np.ndarray,
              uy: np.ndarray, tau: np.ndarray, tau_nom: float) -> np.ndarray:
    """The planner's cost, evaluated directly (stance frame)."""
    rx = p[0] + (x0[0] - p[0]) * tau - ux
    ry = p[1] + (x0[1] - p[1]) * tau - uy
    return (cfg.weight_capture * (rx ** 2 + ry ** 2)
            + cfg.weight_nominal * (ux ** 2 + (uy - cfg.nominal_width_m) ** 2)
            + cfg.weight_time * ((tau - tau_nom) / tau_nom) ** 2)


def test_qp_optimum_against_a_grid_and_qpsolvers() -> None:
    """The workspace's answer = qpsolvers' answer = the best point of a fine grid of the
    feasible set (cost evaluated directly)."""
    cfg = dataclasses.replace(CFG, max_steps=1)
    pl = StepPlanner(cfg, OMEGA, FOOT_HALF)
    ref = StepPlanner(cfg, OMEGA, FOOT_HALF, backend="qpsolvers")
    y_min = max(cfg.min_width_m, 2 * FOOT_HALF[1] + cfg.min_foot_gap_m)
    for xi in ([0.09, 0.0], [0.02, 0.15], [-0.12, 0.05], [0.15, 0.12]):
        xi = np.array(xi)
        a = pl.plan(xi, "left", LEFT, RIGHT[:2]).first
        b = ref.plan(xi, "left", LEFT, RIGHT[:2]).first
        np.testing.assert_allclose(a.position, b.position, atol=2e-5)
        assert a.duration_s == pytest.approx(b.duration_s, abs=2e-4)
        # brute force over (ux, uy', T)
        x0 = local(xi, LEFT, "right")
        p = cfg.cop_fraction * np.clip(x0, (-0.05, -0.03), (0.05, 0.03))
        tau_nom = math.exp(OMEGA * cfg.step_time_nominal_s)

        ux, uy, T = np.meshgrid(np.linspace(-cfg.reach_backward_m, cfg.reach_forward_m, 91),
                                np.linspace(y_min, cfg.reach_outward_m, 71),
                                np.linspace(cfg.step_time_min_s, cfg.step_time_max_s, 81),
                                indexing="ij")
        ok = np.abs(ux) + np.abs(uy - cfg.nominal_width_m) <= cfg.reach_diagonal_m
        tau = np.exp(OMEGA * T)
        sw0 = local(RIGHT[:2], LEFT, "right")
        ok &= T >= np.hypot(ux - sw0[0], uy - sw0[1]) / cfg.swing_speed_mps
        grid_best = grid_cost(cfg, p, x0, ux, uy, tau, tau_nom)[ok].min()
        ua = local(a.position, LEFT, "right")
        qp = float(grid_cost(cfg, p, x0, ua[0], ua[1], math.exp(OMEGA * a.duration_s), tau_nom))
        assert qp <= grid_best + 1e-6


def test_trigger_predicts_the_capture_point() -> None:
    pl = planner(predict_s=0.05)
    poly = np.array([[0.05, 0.086], [-0.05, 0.086], [-0.05, -0.086], [0.05, -0.086]])
    assert pl.predicted_margin(0.0, 0.0, poly) > 0.04
    assert pl.predicted_margin(0.07, 0.0, poly) < -0.02      # outside now
    # inside now (4.5 mm from the toe edge) but out within 50 ms
    assert pl.predicted_margin(0.0455, 0.0, poly) < 0.0
    assert planner(predict_s=0.0).predicted_margin(0.0455, 0.0, poly) == pytest.approx(0.0045)
    pred = predict_capture_point(np.array([0.0455, 0.0]), poly, OMEGA, 0.05, 0.5)
    assert pred[0] > 0.05
    # the float fast path inside and the general prediction agree
    assert pl.predicted_margin(0.0455, 0.0, poly) == pytest.approx(
        signed_margin(pred, poly), abs=1e-12)


def test_fixed_time_landing_is_the_qp_answer() -> None:
    """:meth:`StepPlanner.landing` (closed form, the re-planning during a swing) against
    :meth:`StepPlanner.plan` with the same duration (OSQP), over random states, some with
    the reach limits binding; and the landing region is the QP's feasible set."""
    pl = planner()
    rng = np.random.default_rng(5)
    bound = 0
    for stance, st, sw, xi in random_states(300, seed=4):
        elapsed = float(rng.uniform(0.0, 0.2))
        total = elapsed + float(rng.uniform(0.01, 0.25))
        qp = pl.plan(xi, stance, st, sw, elapsed_s=elapsed, max_steps=1, duration_s=total)
        got = np.array(pl.landing(xi, stance, st, total - elapsed))
        np.testing.assert_allclose(got, qp.first.position, atol=2e-5)
        u = local(got, st, qp.first.side)
        bound += bool(np.isclose(u[0], [-CFG.reach_backward_m, CFG.reach_forward_m]).any()
                      or np.isclose(u[1], CFG.reach_outward_m))
    assert bound > 30  # the projection was exercised
    reach = np.array(pl._reach)
    assert signed_margin(np.array([0.0, CFG.nominal_width_m]), reach) > 0.0
    for x, y in reach:
        assert -CFG.reach_backward_m - 1e-12 <= x <= CFG.reach_forward_m + 1e-12
        assert pl.y_min - 1e-12 <= y <= CFG.reach_outward_m + 1e-12
        assert abs(x) + abs(y - CFG.nominal_width_m) <= CFG.reach_diagonal_m + 1e-12
    with pytest.raises(StepPlanError, match="capture_point"):
        pl.landing(np.array([math.nan, 0.0]), "left", LEFT, 0.1)


def test_bad_input_is_a_clear_error() -> None:
    pl = planner()
    with pytest.raises(StepPlanError, match="capture_point"):
        pl.plan(np.array([np.nan, 0.0]), "left", LEFT, RIGHT[:2])
    with pytest.raises(StepPlanError, match="stance"):
        pl.plan(np.array([0.1, 0.0]), "middle", LEFT, RIGHT[:2])
    with pytest.raises(StepPlanError, match="stance_pose"):
        pl.plan(np.array([0.1, 0.0]), "left", np.array([0.0, np.inf, 0.0]), RIGHT[:2])
    with pytest.raises(StepPlanError, match="elapsed_s"):
        pl.plan(np.array([0.1, 0.0]), "left", LEFT, RIGHT[:2], elapsed_s=CFG.step_time_max_s)
    with pytest.raises(MimeticError, match="min_foot_gap_m"):
        planner(min_foot_gap_m=0.1, reach_outward_m=0.15)  # soles cannot fit side by side
    with pytest.raises(ConfigError, match="step_time_max_s"):
        dataclasses.replace(CFG, step_time_max_s=0.1)  # below step_time_min_s
    with pytest.raises(ConfigError, match="nominal_width_m"):
        dataclasses.replace(CFG, nominal_width_m=0.3)
    with pytest.raises(ConfigError, match="cop_fraction"):
        dataclasses.replace(CFG, cop_fraction=1.5)
    with pytest.raises(StepPlanError, match="backend"):
        StepPlanner(CFG, OMEGA, FOOT_HALF, backend="cvxopt")


def test_the_compiled_solver_path_is_the_wrappers_answer_bit_for_bit() -> None:
    """With osqp >= 1 the planner drives OSQP's compiled solver directly (no Python wrapper
    per call); over random plans, one- and multi-step, it returns exactly what the public
    ``OSQP.update`` / ``OSQP.solve`` path returns (the same C calls, in the same order)."""
    fast = StepPlanner(CFG, OMEGA, FOOT_HALF)
    assert fast._direct is not None  # osqp >= 1 is what pyproject installs
    public = StepPlanner(CFG, OMEGA, FOOT_HALF)
    public._direct = None
    for stance, st, sw, xi in random_states(60, seed=3):
        a = fast.plan(xi, stance, st, sw).steps
        b = public.plan(xi, stance, st, sw).steps
        assert len(a) == len(b)
        for sa, sb in zip(a, b, strict=True):
            assert np.array_equal(sa.position, sb.position)
            assert sa.duration_s == sb.duration_s and sa.margin_m == sb.margin_m
