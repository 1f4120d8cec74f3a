"""The virtual fight against real attackers (PRECOG strikes): episodes, the attacker, training,
the command ``mimetic eval fight``, and the right kind of reply in the closed loop.

The data tests use small slices of PRECOG in a temporary folder: the first two strikes of
``Seq1`` of two subjects for the command (the recordings cut after their second strike), and
``Seq1`` of subjects 2-7 (symlinks) to train on for the reply
check (subject 1 held out; lighter training than the evaluation's: 10 Baum-Welch iterations,
4 robot demonstrations per pattern, so that the test stays short).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mimetic_benchmarks.fight_real import evaluate, fight_spec, main, run_episode
from mimetic_control.config import load_config
from mimetic_robot.model import STAND_POSE
from mimetic_scenarios.fight.clips import CROSS_DATASET
from mimetic_scenarios.fight.real import (
    EXCHANGES,
    IDLE_LABEL,
    REAL_REPLIES,
    RealFightConfig,
    RecordedAttacker,
    StrikeSegment,
    demonstrated_fight,
    load_strikes,
    person_observation,
    robot_demo_pool,
    strike_episode,
    train_real_model,
)
from mimetic_scenarios.fight.reference import FightReference
from mimetic_scenarios.fight.run import fight_reference
from mimetic_scenarios.fight.training import FightTrainingConfig

from mimetic.cli import main as cli_main
from mimetic.config import parse
from mimetic.errors import ConfigError, DataFormatError
from mimetic.interaction.model import InteractionModel
from mimetic.interaction.playback import PatternPlayer
from mimetic.interaction.strategy import make_strategy
from mimetic.symbols.generation import MotionGenerator
from mimetic.symbols.recognition import SparsenessCompensation
from mimetic.symbols.space import ProtoSymbolSpace

DT = 0.03


def _slice(root: Path, out: Path, files: list[str]) -> Path:
    """A folder of symlinks to some PRECOG CSVs."""
    out.mkdir(parents=True, exist_ok=True)
    csv = root / "Dataset" / "CSV"
    for name in files:
        (out / name).symlink_to(csv / name)
    return out


def _first_strikes(src: Path, out: Path, n: int = 2) -> None:
    """``src`` (a PRECOG CSV) cut after its ``n``-th strike (label runs other than 0)."""
    lines = src.read_text().splitlines()
    labels = [int(x.rsplit(";", 1)[1]) for x in lines[1:]]
    runs = 0
    for k in range(len(labels)):
        if labels[k] and (k == 0 or labels[k - 1] != labels[k]):
            runs += 1
        if runs == n and (k + 1 == len(labels) or labels[k + 1] != labels[k]):
            break
    out.write_text("\n".join(lines[:k + 3]) + "\n")  # header, frames 0..k+1


def _segment(name: str = "right_punch", n: int = 20) -> StrikeSegment:
    q = np.tile(np.asarray(STAND_POSE, dtype=np.float64), (n, 1))
    q[:, 19] += np.sin(np.linspace(0.0, np.pi, n))  # r_elbow swings out and back
    return StrikeSegment(q, DT, name, "s", "test:0-20")


# -- episodes, attacker, observation (no data) ------------------------------------------------
def test_episode_holds_the_strike_between_its_first_and_last_pose() -> None:
    seg = _segment()
    ep = strike_episode(seg, lead_s=0.3, answer_s=2.0)
    assert ep.onset == 10 and ep.end == 30
    assert ep.q.shape == (10 + round(2.0 / DT), 20)
    assert np.allclose(ep.q[:10], seg.q[0]) and np.allclose(ep.q[30:], seg.q[-1])
    assert np.array_equal(ep.q[10:30], seg.q)
    assert set(ep.support) <= {"double", "left", "right"}
    att = RecordedAttacker(ep)
    assert att.attack_at(0.2) is None and att.attack_at(0.45) == (0, "right_punch")
    assert att.frame(0.45)[1] == "right_punch" and att.frame(1.5)[1] == IDLE_LABEL
    assert np.array_equal(att.frame(100.0)[0], ep.q[-1])  # after the end: the last pose


def test_observation_adds_scaled_velocities() -> None:
    q = np.cumsum(np.full((5, 20), 0.03), axis=0)
    obs = person_observation(q, DT, 0.1)
    assert obs.shape == (5, 40)
    assert np.allclose(obs[:, :20], q)
    assert np.allclose(obs[0, 20:], 0.0) and np.allclose(obs[1:, 20:], 0.1 * 1.0)


def test_demonstrated_reply_follows_the_strike_after_the_delay() -> None:
    ep = strike_episode(_segment("side_left_kick"), lead_s=0.3, answer_s=8.0)
    rng = np.random.default_rng(0)
    fight = demonstrated_fight(ep, rng, robot_demo_pool(rng, DT, 2), reaction_s=(0.3, 0.3))
    a = fight.attacks[0]
    assert a.name == EXCHANGES["side_left_kick"] == "left_leg_kick"
    assert a.reply_start == ep.onset + 10
    labels = fight.robot_labels
    assert set(labels[:a.reply_start]) == {"guard"}
    assert set(labels[a.reply_start:a.counter_start]) == {"leg_guard"}
    assert set(labels[a.counter_start:a.reply_end]) == {REAL_REPLIES["side_left_kick"][1]}
    assert set(labels[a.reply_end:]) == {"guard"}
    assert fight.person.shape[0] == a.reply_end + round(1.0 / DT)  # cut 1 s after the reply


def test_a_pattern_past_its_lock_plays_to_its_end() -> None:
    rng = np.random.default_rng(0)
    demos = {n: [c + 0.05 * rng.standard_normal((20, 2)) for _ in range(3)]
             for n, c in (("rest", 0.0), ("a", 1.0), ("b", -1.0))}
    space = ProtoSymbolSpace.fit(demos, dt=DT, n_states=3, n_dims=2, n_iter=5)
    comp = SparsenessCompensation.from_points(space, space.coords, np.arange(3))
    gen = MotionGenerator(space, comp, rng=rng, n_frames=20)
    a, b = (space.coords[space.index(n)] for n in ("a", "b"))

    def played(lock_s: float | None) -> list[str]:
        p = PatternPlayer(gen, hysteresis=1, rest=space.index("rest"), lock_s=lock_s)
        for t, x in ((0.0, a), (0.1, b), (0.4, a)):  # a, b within its lock, a after it
            p.update(x, t)
        return [space.names[h.symbol] for h in p.history]

    assert played(None) == ["a", "b", "a"]
    assert played(0.2) == ["a", "b"]  # b had played 0.3 s: a waits for its end


def test_bad_settings_and_data_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="reaction_s"):
        parse(RealFightConfig, "reaction_s: [0.5, 0.3]\n", path="real.yaml")
    with pytest.raises(DataFormatError, match="no PRECOG"):
        load_strikes(tmp_path)
    with pytest.raises(DataFormatError, match="decision period"):
        train_real_model([replace(_segment(), dt=1 / 30)], [])


# -- with the data ------------------------------------------------------------------------
def _kinematic(model, ep, strategy: str = "short_circuit") -> FightReference:  # type: ignore[no-untyped-def]
    """The decision loop alone (no physics), sampled every 30 ms as the closed loop does."""
    att = RecordedAttacker(ep)
    ref = fight_reference(model, lambda t: att.frame(t)[:2], make_strategy(strategy),
                          fight_spec(), dt=DT)
    for k in range(int(round(ep.duration / DT))):
        ref.reference(k * DT)
    return ref


def test_streamed_strikes_get_the_right_reply(dataset: Callable[[str], Path],
                                              tmp_path: Path) -> None:
    root = dataset("precog")
    folder = _slice(root, tmp_path / "seq1", [f"Seq1_{n}.csv" for n in range(1, 8)])
    strikes, idles, _ = load_strikes(folder)
    held = "precog_s01"
    cfg = RealFightConfig(training=FightTrainingConfig(n_iter=10, n_robot_demos=4))
    model = train_real_model([s for s in strikes if s.subject != held],
                             [s for s in idles if s.subject != held], cfg)
    assert held not in model.info["subjects"]
    test = {s.name: s for s in strikes if s.subject == held}
    ctrl = load_config()
    for name in ("left_punch", "side_right_kick"):
        ep = strike_episode(test[name], answer_s=5.0)
        row = run_episode(model, ep, fight_spec(), ctrl)  # MuJoCo + the whole-body QP
        defence, counter = REAL_REPLIES[name]
        assert (row["reply"], row["counter"]) == (defence, counter), row
        assert 0.0 < row["latency_s"] <= 0.5, row
        assert not row["fell"] and row["self_contacts"] == 0 and row["nan_count"] == 0, row
        # the robot that only holds its guard never replies (the reply is the meta decision's)
        names = {model.robot_space.names[p.symbol]
                 for p in _kinematic(model, ep, "hold").player.history}
        assert names == {"guard"}, names
    # a person who only stands in a strike's first pose is not attacked back
    still = StrikeSegment(np.repeat(test["left_punch"].q[:1], 40, axis=0), DT, "left_punch",
                          held, "still")
    ref = _kinematic(model, strike_episode(still, answer_s=3.0))
    assert {model.robot_space.names[p.symbol] for p in ref.player.history} == {"guard"}


def _two_subjects(dataset: Callable[[str], Path], tmp_path: Path) -> Path:
    """A PRECOG folder of two subjects' first strikes (Seq1_1, Seq1_2)."""
    csv = dataset("precog") / "Dataset" / "CSV"
    folder = tmp_path / "two"
    folder.mkdir()
    for name in ("Seq1_1.csv", "Seq1_2.csv"):
        _first_strikes(csv / name, folder / name)
    return folder


def test_eval_fight_command_writes_the_report(dataset: Callable[[str], Path],
                                              tmp_path: Path) -> None:
    folder = _two_subjects(dataset, tmp_path)
    out = tmp_path / "fight.json"
    args = argparse.Namespace(data=str(folder), cv="subject", json_out=str(out),
                              no_cache=True, seed=0)
    assert main(args) == 0
    r = json.loads(out.read_text())
    for key in ("right_reply_rate", "defence_rate", "counter_rate", "reaction_latency_s",
                "hits_taken", "falls", "self_contacts", "joint_limit_violations", "nan_count",
                "per_subject", "per_class", "confusion", "episodes_rows", "settings",
                "wall_s"):
        assert key in r, key
    assert r["episodes"] == 4 and set(r["per_subject"]) == {"precog_s01", "precog_s02"}
    assert set(r["reaction_latency_s"]) == {"median", "p90"}
    c = r["confusion"]
    assert sum(map(sum, c["matrix"])) == 4 and set(c["rows"]) == {"right_punch", "left_punch"}
    assert r["falls"] == 0 and r["nan_count"] == 0
    assert r["settings"]["real"]["meta_lock_s"] == RealFightConfig().meta_lock_s
    # the folds as Ray tasks (one per held-out subject) give the same episodes
    keys = ("subject", "strike", "reply", "counter", "latency_s", "hit", "fell",
            "self_contacts", "min_com_margin_m", "max_tilt_deg")
    on_ray = evaluate(folder, cache=False, workers=2)
    assert [[e[k] for k in keys] for e in on_ray["episodes_rows"]] == [
        [e[k] for k in keys] for e in r["episodes_rows"]]
    assert set(on_ray["train_s"]) == set(r["train_s"])
    with pytest.raises(ConfigError, match="at least 2 subjects"):
        main(argparse.Namespace(data=str(folder / "Seq1_1.csv"), cv="subject", json_out=None,
                                no_cache=True, seed=0))


def test_eval_fight_options_through_the_command_line(dataset: Callable[[str], Path],
                                                     tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """``mimetic eval fight``: bad options are refused before any work, and ``--save-model``
    with ``--cross-dataset`` writes a model that observes the person relative to their rest
    posture (what a Bandai or live person needs)."""
    folder = _two_subjects(dataset, tmp_path)
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine\n")
    for argv, message in (
        (["--set", "bogus=1"], "RealFightConfig has no number field 'bogus'"),
        (["--max-per-subject", "0"], "--max-per-subject"),
        (["--save-model", str(taken)], "--save-model"),
        (["--workers", "2", "--save-model", str(tmp_path / "m")], "not with --clips or --save"),
    ):
        assert cli_main(["-q", "eval", "fight", "--data", str(folder), *argv]) == 2, argv
        assert message in capsys.readouterr().err, argv
    assert (taken / "notes.txt").read_text() == "mine\n"  # nothing already saved is lost
    out = tmp_path / "xd"
    assert cli_main(["-q", "eval", "fight", "--data", str(folder), "--cross-dataset",
                     "--save-model", str(out)]) == 0
    info = InteractionModel.load(out).info
    assert info["person_rest"]["rest_s"] == CROSS_DATASET["rest_s"] > 0, info["person_rest"]
    assert cli_main(["-q", "eval", "fight", "--data", str(folder), "--save-model",
                     str(out)]) == 2  # an existing model folder needs --force
    assert "--force" in capsys.readouterr().err
