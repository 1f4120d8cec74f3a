"""The virtual fight: the meta level, the short-circuit, generation instead of the library, late
decisions, the hit test and the score.

Kinematic runs (no physics: the decision loop's reference is sampled every 30 ms, as the
closed loop does) keep these tests fast; ``test_closed_loop_fight`` runs MuJoCo and the
whole-body controller. Baselines (measured when written, model of :data:`TRAIN`, seeds 0-3 of
:func:`kinematic_fight`): short-circuit right replies 0.92 (35 attacks), a frozen meta input
0.26, the designed counter strategy 0.89.
"""

from __future__ import annotations

import fcntl
import os
import socket
import struct
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mimetic_benchmarks.fight import bench_decision
from mimetic_control.config import load_config
from mimetic_robot import motions
from mimetic_robot.body_points import PARTS, BodyPoints
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.hits import HitTest
from mimetic_scenarios.fight.procedural import REPLIES, PersonStyle, person_pattern
from mimetic_scenarios.fight.reference import FightReference
from mimetic_scenarios.fight.run import annotate, procedural_person, run_fight
from mimetic_scenarios.fight.scoring import score_fight
from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model

from mimetic.cli import main
from mimetic.errors import ConfigError, ModelFileError
from mimetic.interaction.model import InteractionModel
from mimetic.interaction.playback import PlayedPattern
from mimetic.interaction.strategy import Counter, Hold, ShortCircuit, make_strategy
from mimetic.progress import QUIET_ENV
from mimetic.stream.auth import KEY_ENV, KEY_FILE_ENV
from mimetic.stream.source import DEFAULT_CONNECT_S

TRAIN = FightTrainingConfig()
DT = 0.03


@pytest.fixture(scope="module")
def model() -> InteractionModel:
    return train_fight_model(TRAIN)


class Frozen:
    """A cut short-circuit: the meta generation input stays the first recognised point."""

    name = "frozen"

    def __init__(self) -> None:
        self.point: np.ndarray | None = None

    def meta_input(self, recognised, space):  # type: ignore[no-untyped-def]
        if self.point is None:
            self.point = recognised.point.copy()
        return self.point


class Slow(ShortCircuit):
    """Short-circuit with a decision that takes ``delay`` [s] of wall time."""

    def __init__(self, delay: float) -> None:
        self.delay = delay

    def meta_input(self, recognised, space):  # type: ignore[no-untyped-def]
        time.sleep(self.delay)
        return recognised.point


def kinematic_fight(model: InteractionModel, strategy, seed: int, duration: float = 30.0,
                    person=None, **kw) -> tuple[FightReference, list]:  # type: ignore[no-untyped-def]
    spec = FightSpec()
    p = procedural_person(spec, seed, DT) if person is None else person
    ref = FightReference(model, lambda t: p.frame(t)[:2], strategy, annotate=annotate,
                         lookahead_s=spec.lookahead_s, meta_hysteresis=spec.meta_hysteresis,
                         robot_hysteresis=spec.robot_hysteresis,
                         temperature=TRAIN.temperature, **kw)
    rest = model.robot_space.index("guard")
    p.robot_busy = lambda: ref.player.current is not None and ref.player.current.symbol != rest
    for k in range(int(duration / DT)):
        ref.reference(k * DT)
    attacks = [(a.name, a.onset * DT) for a in p.attacks if a.onset * DT < duration]
    return ref, attacks


def right_rate(model: InteractionModel, strategy_factory, seeds=range(4)) -> float:  # type: ignore[no-untyped-def]
    right = n = 0
    for s in seeds:
        ref, attacks = kinematic_fight(model, strategy_factory(), s)
        _, rows = score_fight(attacks, ref.player.history, model.robot_space.names, HitTest(),
                              30.0)
        right += sum(r.right_reply for r in rows)
        n += len(rows)
    return right / n


def test_short_circuit_replies_and_cutting_it_loses_them(model: InteractionModel) -> None:
    sc = right_rate(model, ShortCircuit)
    frozen = right_rate(model, Frozen)
    designed = right_rate(model, lambda: Counter())
    assert sc >= 0.85, sc
    assert designed >= 0.75, designed
    assert frozen <= 0.5 * sc, (frozen, sc)


def test_hold_never_replies(model: InteractionModel) -> None:
    ref, attacks = kinematic_fight(model, Hold("idle"), 0)
    names = {model.robot_space.names[p.symbol] for p in ref.player.history}
    assert names == {"guard"}
    assert attacks


def test_reply_is_generated_not_replayed(model: InteractionModel,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    # the motion library may not be touched once the model is trained
    def refuse(*a, **k):  # type: ignore[no-untyped-def]
        raise AssertionError("the motion library was used at run time")

    person = procedural_person(FightSpec(), 1, DT)
    for k in range(int(13.0 / DT)):  # the person's motion may come from the library ...
        person.frame(k * DT)
    monkeypatch.setattr(motions, "sample_demonstration", refuse)  # ... the robot's not
    person.robot_busy = lambda: True  # no new attack: the person's frames are all made
    ref, attacks = kinematic_fight(model, ShortCircuit(), 1, duration=12.0, person=person)
    played = [model.robot_space.names[p.symbol] for p in ref.player.history]
    assert {"duck", "leg_guard"} & set(played)
    # every reference frame is Eq. 6 of the generator's patterns at the player's phase
    pat = ref.player.current
    assert pat is not None
    t = pat.start + 0.3 * pat.duration
    q, _ = ref.player.sample(t)
    P = model.robot_generator.patterns
    u = ref.player.phase(t) * (P.shape[1] - 1)
    i = min(int(u), P.shape[1] - 2)
    expect = ref.player.weights @ ((1 - (u - i)) * P[:, i] + (u - i) * P[:, i + 1])
    np.testing.assert_allclose(q, expect, atol=1e-12)


def test_late_decision_never_blocks_the_control_loop(model: InteractionModel) -> None:
    p = procedural_person(FightSpec(), 0, DT)
    ref = FightReference(model, lambda t: p.frame(t)[:2], Slow(0.12), annotate=annotate,
                         decisions="threaded")
    worst = 0.0
    for k in range(60):  # 1.8 s of decisions at real time
        t0 = time.perf_counter()
        q, label = ref.reference(k * DT)
        worst = max(worst, time.perf_counter() - t0)
        time.sleep(max(DT - (time.perf_counter() - t0), 0.0))
        assert q.shape == (20,) and np.isfinite(q).all() and label in ("double", "left", "right")
    ref.close()
    assert worst < 0.05, f"a reference call waited {worst:.3f} s for a decision"
    assert ref.decisions_late > 20
    assert ref.log.t, "no decision ever finished"


def test_inline_decisions_count_late_ones(model: InteractionModel) -> None:
    p = procedural_person(FightSpec(), 0, DT)
    ref = FightReference(model, lambda t: p.frame(t)[:2], Slow(0.04), annotate=annotate)
    for k in range(12):
        ref.reference(k * DT)
    assert ref.decisions_late >= 6


def test_model_round_trip(model: InteractionModel, tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = model.save(tmp_path / "m")
    back = InteractionModel.load(out)
    assert back.meta.names == model.meta.names
    np.testing.assert_array_equal(back.meta.generator.patterns, model.meta.generator.patterns)
    a, _ = kinematic_fight(model, ShortCircuit(), 2, duration=6.0)
    b, _ = kinematic_fight(back, ShortCircuit(), 2, duration=6.0)
    np.testing.assert_allclose(np.array(a.log.x_robot), np.array(b.log.x_robot), atol=1e-9)
    with pytest.raises(ModelFileError, match="exists"):
        model.save(out)
    (tmp_path / "plain").mkdir()
    with pytest.raises(ModelFileError, match="exists"):
        model.save(tmp_path / "plain", overwrite=True)  # not a model folder: never replaced
    (out / "generation.npz").write_bytes(b"garbage")
    with pytest.raises(ModelFileError, match="generation.npz"):
        InteractionModel.load(out)
    with pytest.raises(ModelFileError, match="model.json"):
        InteractionModel.load(tmp_path)


def test_strategies() -> None:
    assert make_strategy("short_circuit").name == "short_circuit"
    assert make_strategy("hold", hold_symbol="idle").symbol == "idle"
    with pytest.raises(ConfigError, match="short_circuit"):
        make_strategy("attack_always")


def test_hit_test_geometry() -> None:
    rng = np.random.default_rng(0)
    body = BodyPoints()
    style = PersonStyle(speed=1.0, amplitude=1.0, aim=-0.5, inward=0.3, arm_bias=np.zeros(20))
    q, sup = person_pattern("punch_left", style, rng, variation=0.0)
    k = int(np.argmax(np.abs(q[:, 15] - motions.GUARD_POSE[15])))  # left elbow: full extension
    fist = BodyPoints.place(body.points(q[k], str(sup[k])), 0.18)
    guard = body.points(motions.GUARD_POSE)
    duck = motions.sample_demonstration("duck", rng, variation=0.0)
    low = body.points(duck.q[int(np.argmin([body.points(x)[PARTS.index("head"), 2]
                                            for x in duck.q]))])
    h = HitTest()
    h.step(0.0, guard, BodyPoints.place(body.points(q[k]), 1.0), attack=(0, "punch_left"),
           counter=None)
    assert h.attacks[0].verdict == "missed"  # out of reach
    h.step(0.1, guard, fist, attack=(0, "punch_left"), counter=None)
    assert h.attacks[0].verdict == "hit" and h.attacks[0].part == "head"
    h.step(0.2, low, fist, attack=(1, "punch_left"), counter=None)
    assert h.attacks[1].verdict == "missed"  # ducked under it
    assert h.hits_taken == 1
    # a kick against a raised leg is blocked, against a standing leg it hits
    kq, ks = person_pattern("kick_left", style, rng, variation=0.0)
    i = int(np.argmax([body.points(x, str(s))[PARTS.index("l_sole"), 0]
                       for x, s in zip(kq, ks, strict=True)]))
    foot = BodyPoints.place(body.points(kq[i], str(ks[i])), 0.18)
    lg = motions.sample_demonstration("leg_guard", rng, variation=0.0)
    j = int(np.argmax([body.points(x, str(s))[PARTS.index("l_sole"), 2]
                       for x, s in zip(lg.q, lg.support, strict=True)]))
    raised = body.points(lg.q[j], str(lg.support[j]))
    h.step(0.3, guard, foot, attack=(2, "kick_left"), counter=None)
    h.step(0.4, raised, foot, attack=(3, "kick_left"), counter=None)
    assert h.attacks[2].verdict == "hit" and h.attacks[3].verdict == "blocked"
    # the robot's counter punch against the person standing there lands
    rq = motions.sample_demonstration("punch_right", rng, variation=0.0).q
    m = int(np.argmax(np.abs(rq[:, 19] - motions.GUARD_POSE[19])))
    h.step(0.5, body.points(rq[m]), BodyPoints.place(guard, 0.18), attack=None,
           counter=(7, "punch_right"))
    assert h.counters_landed == 1


def test_score_rows() -> None:
    names = ("guard", "duck", "leg_guard", "punch_left", "punch_right", "kick_left",
             "kick_right")
    hist = [PlayedPattern(0.0, 1.0, 0), PlayedPattern(1.3, 1.0, 1), PlayedPattern(2.3, 1.0, 4),
            PlayedPattern(5.0, 0.1, 2), PlayedPattern(5.05, 3.0, 2)]
    agg, rows = score_fight([("punch_left", 1.0), ("kick_left", 4.9)], hist, names, HitTest(),
                            9.0)
    assert rows[0].reply == "duck" and rows[0].right_reply and rows[0].latency_s == 0.3
    assert rows[0].counter == "punch_right" and rows[0].right_counter
    assert rows[1].reply == "leg_guard" and rows[1].reply_onset_s == 5.05  # 0.05 s: not a reply
    assert agg["right_reply_rate"] == 1.0
    assert REPLIES["punch_left"] == ("duck", "punch_right")


def test_closed_loop_fight(model: InteractionModel) -> None:
    """Seeds 0-2, 20 s each, in MuJoCo. Baseline when written: 8 attacks, 8 right replies,
    3 hits, 4 counters landed, latency 0.27-0.36 s, CoM margin >= 1.26 cm; the guard-only
    robot: 12 attacks, 11 hits."""
    cfg = load_config()
    fights = [run_fight(FightSpec(), s, 20.0, cfg, model=model).metrics for s in range(3)]
    holds = [run_fight(FightSpec(strategy="hold"), s, 20.0, cfg, model=model).metrics
             for s in range(3)]
    for m in fights + holds:
        assert not m["fell"]
        assert m["self_contacts"] == 0 and m["joint_limit_violations"] == 0
        assert m["nan_count"] == 0 and m["qp_failures_unrecovered"] == 0
    for m in fights:
        assert m["attacks_from"] == "person"  # the procedural person's own attacks are scored
        assert m["min_com_margin_m"] >= 0.008  # baseline 1.26-1.38 cm
        assert m["reaction_latency_s"]["median"] <= 0.45
    attacks = sum(m["attacks"] for m in fights)
    right = sum(a["right_reply"] for m in fights for a in m["per_attack"])
    assert attacks >= 6 and right / attacks >= 0.75
    hit_share = sum(m["hits_taken"] for m in fights) / attacks
    hold_share = sum(m["hits_taken"] for m in holds) / sum(m["attacks"] for m in holds)
    assert hit_share < hold_share - 0.2, (hit_share, hold_share)
    assert sum(m["counters_landed"] for m in fights) >= 2


def test_threaded_closed_loop_keeps_balance(model: InteractionModel) -> None:
    spec = FightSpec(decisions="threaded")
    m = run_fight(spec, 0, 4.0, load_config(), model=model,
                  strategy=Slow(0.05)).metrics
    assert not m["fell"] and m["decisions_late"] > 0


def test_fight_spec_validation() -> None:
    with pytest.raises(ConfigError, match="strategy"):
        FightSpec(strategy="run_away")
    with pytest.raises(ConfigError, match="distance_m"):
        FightSpec(distance_m=-1.0)


def test_train_progress_is_reported() -> None:
    seen: list[float] = []
    lock = threading.Lock()

    def progress(stage: str, frac: float) -> None:
        with lock:
            seen.append(frac)

    train_fight_model(FightTrainingConfig(n_fights=1, fight_s=20.0, n_robot_demos=3,
                                          n_person_demos=3, n_iter=3), progress=progress)
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen)


def test_bench_decision_step_runs() -> None:
    r = bench_decision(np.random.default_rng(0), True, ShortCircuit())
    assert r["proto_symbols"] == 16 and r["meta_symbols"] == 8
    assert 0 < r["decision_step_us"]["median"] < r["hmmlearn_step_us"]["median"]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_fight_udp_source_honours_connect_s(model: InteractionModel, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """``mimetic run FIGHT --source udp:PORT --connect-s 0.5`` with no sender: exit 2 naming
    0.5 s, well before the default 10 s (it once always waited 10 s)."""
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    model.save(tmp_path / "model")  # a saved model: no training inside the timed command
    yaml = tmp_path / "fight.yaml"
    yaml.write_text(f"name: live_fight\nduration_s: 5.0\nreference:\n  kind: fight\n"
                    f"fight:\n  model: {tmp_path / 'model'}\n")
    port = _free_port()
    t0 = time.monotonic()
    code = main(["run", str(yaml), "--out", str(tmp_path / "run"), "--source", f"udp:{port}",
                 "--connect-s", "0.5"])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert code == 2
    assert f"no MMSK stream on udp://127.0.0.1:{port} within 0.5 s" in err, err
    assert elapsed < DEFAULT_CONNECT_S, elapsed
    assert main(["run", str(yaml), "--out", str(tmp_path / "run2"), "--source", "udp:1",
                 "--connect-s", "0.01"]) == 2  # the option's range (0.1 s up) is checked
    assert "connect" in capsys.readouterr().err


def _stderr_of_bars(env: dict[str, str], *, tty: bool) -> str:
    """Standard error of a child drawing two stages of ``progress_bar`` (on a 100-column
    pseudo-terminal, or a pipe)."""
    code = ("from mimetic_scenarios.fight.session import progress_bar as bar\n"
            "for f in (0.0, 0.5, 1.0):\n    bar('training robot space', f)\n"
            "bar('fight (4 s)', 0.25)\nbar('fight (4 s)', 1.0)\n")
    env = {**os.environ, **env}
    if not tty:
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True).stderr
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    child = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    assert child.wait() == 0
    return out.decode("utf-8", "replace")


def test_progress_bar_is_mimetic_progress() -> None:
    """The fight's stage bars: drawn on a terminal (one per stage), silent with -q /
    MIMETIC_QUIET and in a pipe."""
    drawn = _stderr_of_bars({QUIET_ENV: ""}, tty=True)
    assert "training robot space" in drawn and "fight (4 s)" in drawn
    assert _stderr_of_bars({QUIET_ENV: "1"}, tty=True) == ""
    assert _stderr_of_bars({QUIET_ENV: ""}, tty=False) == ""
