"""Support schedule from FK foot heights (``mimetic_robot.support_schedule``): the library's own
demonstrations, read by their joints only, get (nearly) the library's labels back."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_robot.body_points import BodyPoints
from mimetic_robot.model import STAND_POSE
from mimetic_robot.motions import PATTERN_NAMES, sample_demonstration
from mimetic_robot.support_schedule import foot_lifts, support_from_lifts, support_from_motion

from mimetic.errors import DataFormatError

DT = 0.03
#: frame agreement with the library's labels (module doc: 0.950-1.000 per demonstration,
#: 0.980-1.000 per pattern on 50 demonstrations each)
MIN_EACH, MIN_MEAN = 0.93, 0.97
STANCE = {"kick_left": "right", "leg_guard": "right", "kick_right": "left"}


@pytest.fixture(scope="module")
def body() -> BodyPoints:
    return BodyPoints()


@pytest.mark.parametrize("name", PATTERN_NAMES)
def test_agrees_with_library_labels(body: BodyPoints, name: str) -> None:
    rng = np.random.default_rng(11)
    agree = []
    for _ in range(6):
        demo = sample_demonstration(name, rng, amplitude=float(rng.uniform(0.8, 1.2)),
                                    speed=float(rng.uniform(0.8, 1.25)), dt=DT)
        sup = support_from_motion(demo.q, DT, body=body)  # joints only
        assert sup.shape == demo.support.shape
        agree.append(float(np.mean(sup == demo.support)))
        single = set(sup[sup != "double"].tolist())
        assert single == ({STANCE[name]} if name in STANCE else set())
    assert min(agree) >= MIN_EACH, agree
    assert np.mean(agree) >= MIN_MEAN, agree


def test_label_leads_the_lift_and_lags_the_landing(body: BodyPoints) -> None:
    demo = sample_demonstration("kick_left", np.random.default_rng(0), variation=0.0, dt=DT)
    h = foot_lifts(demo.q, body)
    sup = support_from_motion(demo.q, DT, body=body)
    lifted = np.flatnonzero(h[:, 0] > 0.012)
    single = np.flatnonzero(sup == "right")
    assert single[0] < lifted[0] - 3 and single[-1] > lifted[-1] + 3  # >= 0.1 s either side
    assert h[:, 1].max() < 1e-9  # the right (stance) sole is never above the left one


def test_standing_is_double(body: BodyPoints) -> None:
    q = np.repeat(STAND_POSE[None], 40, axis=0)
    assert (support_from_motion(q, DT, body=body) == "double").all()
    assert support_from_motion(q[:1], DT, body=body).tolist() == ["double"]


def test_jitter_and_short_lifts_are_not_steps() -> None:
    h = np.zeros((60, 2))
    h[20:22, 0] = 0.03  # a 60 ms spike of 3 cm: smoothed below 12 mm / shorter than 0.1 s
    assert (support_from_lifts(h, DT) == "double").all()
    h[20:40, 0] = 0.05
    sup = support_from_lifts(h, DT)
    assert set(sup.tolist()) == {"double", "right"}
    # a left lift then a right lift close together: split, never overlapping
    h2 = np.zeros((80, 2))
    h2[10:30, 0] = 0.05
    h2[36:56, 1] = 0.05
    s2 = support_from_lifts(h2, DT)
    r, L = np.flatnonzero(s2 == "right"), np.flatnonzero(s2 == "left")
    assert r.size and L.size and r[-1] < L[0]


@pytest.mark.parametrize("bad", [np.zeros((10, 19)), np.zeros(20), np.zeros((0, 20)),
                                 np.full((5, 20), np.nan)])
def test_bad_trajectory(bad: np.ndarray) -> None:
    with pytest.raises(DataFormatError, match="q"):
        support_from_motion(bad, DT)


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"dt": float("nan")}, {"lift_m": -0.01},
                                {"lead_s": -0.1}, {"lag_s": float("inf")}, {"min_lift_s": -1.0},
                                {"smooth_s": float("nan")}])
def test_bad_parameters(kw: dict) -> None:
    args = {"dt": DT, **kw}
    dt = args.pop("dt")
    name = next(iter(kw))
    with pytest.raises(DataFormatError, match=name):
        support_from_motion(np.repeat(STAND_POSE[None], 5, axis=0), dt, **args)
    with pytest.raises(DataFormatError, match=name):
        support_from_lifts(np.zeros((5, 2)), dt, **args)
    with pytest.raises(DataFormatError, match="h"):
        support_from_lifts(np.zeros((5, 3)), DT)
