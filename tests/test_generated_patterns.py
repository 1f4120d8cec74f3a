"""Generated patterns -- not library replays -- through the whole-body controller in MuJoCo
(quick version of ``python -m mimetic_benchmarks.generated_patterns``)."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_benchmarks.generated_patterns import (
    GeneratedPatternsConfig,
    evaluate,
    generator,
    library_pattern,
    pattern,
    play,
    prepare,
    table,
)
from mimetic_control.config import load_config
from mimetic_control.reference import sample_frames
from mimetic_robot.motions import sample_demonstration
from mimetic_robot.support_schedule import support_from_motion
from mimetic_scenarios.imitation import (
    ImitationConfig,
    ImitationReference,
    imitation_generator,
    performed_pattern,
    train_imitation_space,
)

from mimetic.symbols.generation import MotionGenerator, resample

SYMBOLS = ("kick_left", "punch_right")
#: lowest CoM margin of a generated pattern >= this fraction of the library demonstration's
#: (measured over 10 seeds: 0.85-1.07 of it; kicks and leg guard 11.8-14.8 mm, library 13.9)
MARGIN_FRACTION = 0.8


@pytest.fixture(scope="module")
def setup():
    return prepare(GeneratedPatternsConfig(seeds=1, symbols=SYMBOLS))


@pytest.mark.parametrize("name", SYMBOLS)
def test_generated_pattern_played_stably(setup, name: str) -> None:
    space = setup.space
    k = space.index(name)
    p = pattern(setup, generator(setup, 0), name)
    # it is the generator's output (Eq. 6 at the symbol's point, natural length) ...
    g = MotionGenerator(space, setup.compensation, rng=np.random.default_rng(0),
                        n_frames=setup.cfg.n_frames)
    expect = resample(g.generate(space.coords[k]), int(g.natural_frames[k]))
    np.testing.assert_allclose(p.q, expect, atol=1e-12)
    assert (p.support == support_from_motion(expect, space.dt)).all()
    # ... and no library demonstration (training ones, a fresh nominal one)
    lib = library_pattern(name, space.dt)
    for d in [*setup.demos[name], lib.q, sample_demonstration(name, np.random.default_rng(3)).q]:
        assert np.abs(resample(d, len(expect)) - expect).max() > 0.02

    ctrl = load_config()
    m, player = play(p, ctrl, 0.5, 1.0)
    # what the controller got is the generated pattern, frame for frame
    inside = [(t, q, lab) for t, q, lab in player.log if player.start <= t <= player.end]
    assert len(inside) >= 0.9 * p.duration / ctrl.rates.decision_period_s
    for t, q, lab in inside:
        q_exp, i = sample_frames(expect, space.dt, t - player.start)
        np.testing.assert_allclose(q, q_exp, atol=1e-12)
        assert lab == p.support[i]
    assert m["fell"] is False and m["self_contacts"] == 0
    assert m["joint_limit_violations"] == 0 and m["nan_count"] == 0
    assert m["qp_failures_unrecovered"] == 0
    m_lib, _ = play(lib, ctrl, 0.5, 1.0)
    assert m["min_com_margin_m"] >= MARGIN_FRACTION * m_lib["min_com_margin_m"] > 0
    if name.startswith("kick"):  # a real kick: single support on the other foot, foot up
        assert {lab for _, _, lab in inside} == {"double", "right"}
        assert m["single_support_s"] > 0.5 and m["max_swing_foot_height_m"] > 0.05
        assert m["aborted_lifts"] == 0


def test_evaluation_summary_and_table() -> None:
    res = evaluate(GeneratedPatternsConfig(seeds=1, symbols=("punch_left",), baseline=False),
                   log=False)
    s = res["symbols"]["punch_left"]
    assert res["all_ok"] and s["seeds"] == 1 and s["falls"] == 0
    assert s["own_weight_min"] > 0.99 and 0 < s["joint_rmse_rad"] < 0.2
    assert "punch_left" in table(res)


class _NoPerson:
    dt = 0.03

    def frame_at(self, t: float) -> None:
        return None

    def close(self) -> None:
        pass


def test_imitation_performs_generated_patterns_by_default() -> None:
    cfg = ImitationConfig(n_train=4)
    assert cfg.perform == "generated"
    space = train_imitation_space(cfg)
    ref = ImitationReference(space, _NoPerson(), cfg)
    gen = imitation_generator(space, np.random.default_rng([cfg.seed, 5]))
    assert set(ref.repertoire) == set(space.names) - set(cfg.idle)
    for name, p in ref.repertoire.items():
        k = space.index(name)
        np.testing.assert_allclose(p.q, performed_pattern(gen, k).q, atol=1e-12)
        assert len(p.q) == gen.natural_frames[k]
        assert (p.support == support_from_motion(p.q, space.dt)).all()
        demo = sample_demonstration(name, np.random.default_rng([cfg.seed, 5]),
                                    variation=cfg.perform_variation)
        assert np.abs(resample(demo.q, len(p.q)) - p.q).max() > 0.02
    assert set(ref.repertoire["kick_right"].support) == {"double", "left"}
    assert set(ref.repertoire["punch_left"].support) == {"double"}
