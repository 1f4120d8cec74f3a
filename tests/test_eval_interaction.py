"""``mimetic eval interaction`` end to end on a few SBU sets: the JSON figures, classes unknown
to training reported apart, the label map, argument errors; the DTW and reply pieces."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import _require_dataset
from mimetic_benchmarks.interaction_eval import ray_folds
from mimetic_robot.interaction_data import class_name, load_label_map, load_recordings

from mimetic.cli import main as cli_main
from mimetic.errors import ConfigError, DataFormatError
from mimetic.evaluation.interaction import evaluate_interaction, folds_by_group, serial_folds
from mimetic.evaluation.interaction_reply import dtw_rms
from mimetic.evaluation.interaction_route import (
    RouteSettings,
    SymbolRoute,
    causal_loglik,
    with_states,
)
from mimetic.evaluation.interaction_select import (
    DEFAULT_GRID,
    EXTEND_AXES,
    edge_step,
    select_route,
)
from mimetic.interaction.meta import MetaSpace
from mimetic.interaction.relation import TwoPartyRecording
from mimetic.mocap.registry import load_motion

SETS = ("s01s02", "s01s03", "s06s03")
TRAIN_SETS = ("s01s02", "s02s06", "s03s02", "s04s02", "s05s03", "s06s02")


def _pairs(root: Path, sets, skip_classes=()) -> list[str]:
    """``actor reactor`` lines (absolute paths) of SBU's lists for the given sets."""
    lines = []
    for name in ("Train.txt", "Test.txt"):
        for ln in (root / name).read_text().splitlines():
            toks = ln.split()
            if len(toks) != 2:
                continue
            parts = Path(toks[0]).parts
            if parts[-4] in sets and parts[-3] not in skip_classes:
                lines.append(" ".join(str(root / t) for t in toks))
    return sorted(set(lines))


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    code = cli_main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def sbu() -> Path:
    """The SBU folder; the policy of conftest's ``dataset`` fixture, for module scope (the
    end-to-end run is shared by the tests): fail under CI when missing, else skip."""
    return _require_dataset("sbu_kinect_interaction")


@pytest.fixture(scope="module")
def cv_result(sbu, tmp_path_factory):
    d = tmp_path_factory.mktemp("sbu_small")
    (d / "Train.txt").write_text("\n".join(_pairs(sbu, SETS)) + "\n")
    out = d / "result.json"
    code = cli_main(["eval", "interaction", "--data", str(d), "--cv", "sets", "--json",
                     str(out)])
    assert code == 0
    return json.loads(out.read_text())


def test_cv_sets_runs_end_to_end_and_writes_the_figures(cv_result):
    r = cv_result
    assert r["status"] == "ok" and r["cv"] == "sets" and r["n_folds"] == len(SETS)
    assert r["n_sequences"] + r["unknown"]["n"] == 28
    assert [f["fold"] for f in r["per_fold"]] == sorted(SETS)
    for key in ("accuracy", "reply_accuracy", "reply_dtw", "reply_frame"):
        assert np.isfinite(r[key]), key
    assert set(r["accuracy_at"]) == {"0.25", "0.5", "0.75"}
    for blk in (r, r["closed_loop"], r["plain"]["both"], r["plain"]["person"]):
        assert 0.0 <= blk["accuracy"] <= 1.0
        assert all(0.0 <= v <= 1.0 for v in blk["accuracy_at"].values())
    assert set(r["baselines"]) == {"still", "mirror", "nearest", "class_mean"}
    for b in r["baselines"].values():
        assert {"reply_accuracy", "reply_dtw", "reply_frame", "per_class"} <= set(b)
        assert b["reply_dtw"] <= b["reply_frame"] + 1e-12  # DTW never aligns worse
    # still holds the start pose: its joint displacement is zero, so its frame error is the
    # RMS of the real reply's displacement, which mirror (copying the person) exceeds here
    assert r["baselines"]["mirror"]["reply_frame"] > r["baselines"]["still"]["reply_frame"]
    conf = np.asarray(r["confusion"]["matrix"])
    assert conf.sum() == r["n_sequences"]
    assert np.trace(conf) / conf.sum() == pytest.approx(r["accuracy"])
    assert sum(v["n"] for v in r["per_class"].values()) == r["n_sequences"]
    # the test recordings are SBU's seven classes, numbered folders -> names
    assert set(r["per_class"]) <= {"approaching", "departing", "kicking", "pushing",
                                   "shaking_hands", "exchanging", "punching"}
    # two training sets per fold: well above chance (1/7) all the same
    assert r["accuracy"] > 2 / 7 and r["reply_classifier"]["accuracy_on_real"] > 2 / 7
    assert r["reply_accuracy_real"] == r["reply_classifier"]["accuracy_on_real"]
    # the settings each fold chose inside its training folds, and how often each was chosen
    grid = [dict(g) for g in DEFAULT_GRID]
    assert r["selection"]["grid"] == grid
    assert sum(c["folds"] for c in r["selection"]["chosen"]) == len(SETS)
    for f in r["per_fold"]:
        assert set(f["selected"]) == {k for g in grid for k in g}
        assert [s["candidate"] for s in f["scores"]][:len(grid)] == grid
        # beyond the grid only along a continuous axis, one geometric step at a time
        for s in f["scores"][len(grid):]:
            assert s["extended"] and set(s["candidate"]) <= set(EXTEND_AXES)
        assert f["scores"][f["index"]]["hits"] == max(s["hits"] for s in f["scores"])
    # the other way of generating the reply, computed in the same run
    assert r["reply_other"]["reply"] == "point"
    assert 0.0 <= r["reply_other"]["reply_accuracy"] <= 1.0


def _perturbed(recs, rng):
    """The recordings with noisy motions and relations and shuffled class labels."""
    labels = [r.label for r in recs][::-1]
    return [replace(r, label=c, q_actor=r.q_actor + rng.normal(0, 0.3, r.q_actor.shape),
                    q_reactor=r.q_reactor + rng.normal(0, 0.3, r.q_reactor.shape),
                    rel_actor=r.rel_actor * 1.5, rel_reactor=r.rel_reactor[::-1].copy())
            for r, c in zip(recs, labels, strict=True)]


def test_settings_are_chosen_without_the_test_fold(sbu, tmp_path):
    lst = tmp_path / "l.txt"
    lst.write_text("\n".join(_pairs(sbu, SETS)))
    recs = load_recordings([lst])
    name, train, test = next(f for f in folds_by_group(recs) if f[0] == "s06s03")
    rng = np.random.default_rng(3)
    runs = [evaluate_interaction([(name, train, t)]) for t in (test, _perturbed(test, rng))]
    f0, f1 = (r["per_fold"][0] for r in runs)
    # whatever the test fold holds, the fold chooses the same, with the same inner scores
    assert (f0["selected"], f0["index"], f0["scores"]) == (f1["selected"], f1["index"],
                                                          f1["scores"])
    assert [s["label"] for s in runs[0]["sequences"]] != [s["label"] for s in
                                                          runs[1]["sequences"]]
    # ... while the training folds do decide it (the scores are not constants)
    group = train[0].group
    moved = [*_perturbed([r for r in train if r.group == group], rng),
             *[r for r in train if r.group != group]]
    _, rep = select_route(moved, with_states(RouteSettings(), train),
                          np.random.default_rng(0))
    assert rep["scores"] != f0["scores"]


def test_unknown_test_class_is_reported_apart_and_label_map_merges(sbu, tmp_path, capsys):
    train, test = tmp_path / "train.txt", tmp_path / "test.txt"
    train.write_text("\n".join(_pairs(sbu, TRAIN_SETS, skip_classes=("04",))))
    test.write_text("\n".join(_pairs(sbu, ("s01s03",))))
    lmap = tmp_path / "map.yaml"
    lmap.write_text("03: strike\npunching: strike\n")  # a folder number and a class name
    out = tmp_path / "r.json"
    code, stdout, _ = _run(["eval", "interaction", "--train", str(train), "--test", str(test),
                            "--label-map", str(lmap), "--json", str(out)], capsys)
    assert code == 0
    r = json.loads(out.read_text())
    n_push = sum("/04/" in ln for ln in test.read_text().splitlines())
    assert n_push == 2
    # pushing is not in training: reported apart, in no other figure
    assert r["unknown"]["n"] == n_push and set(r["unknown"]["classes"]) == {"pushing"}
    assert sum(r["unknown"]["classes"]["pushing"]["predicted"].values()) == n_push
    assert "pushing" not in r["per_class"]
    assert r["n_sequences"] == len(test.read_text().splitlines()) - n_push
    assert "classes unknown to training" in stdout and "pushing" in stdout
    # kicking (folder 03) and punching (by name) became one class
    n_strike = sum("/03/" in ln or "/08/" in ln for ln in test.read_text().splitlines())
    assert n_strike >= 3 and r["per_class"]["strike"]["n"] == n_strike
    assert not {"kicking", "punching"} & set(r["per_class"])
    assert r["label_map"] == {"3": "strike", "punching": "strike"}  # YAML reads 03 as 3
    # six training sets: the meta route recognises most interactions of the held-out set
    assert r["accuracy"] > 0.6


def test_argument_errors(sbu, tmp_path, capsys):
    lst = tmp_path / "l.txt"
    lst.write_text("\n".join(_pairs(sbu, ("s06s03",))))
    cases = [
        (["--data", str(tmp_path), "--train", str(lst)], "not both"),
        (["--cv", "sets", "--train", str(lst), "--test", str(lst)], "--cv sets needs --data"),
        (["--train", str(lst)], "expected --data DIR"),
        (["--train", str(lst), "--test", str(lst)], "also training pairs"),
        (["--data", str(tmp_path / "nowhere")], "no pair list"),
    ]
    for argv, msg in cases:
        code, _, err = _run(["eval", "interaction", *argv], capsys)
        assert code == 2 and msg in err, (argv, err)
    bad = tmp_path / "bad.yaml"
    bad.write_text("- a\n- b\n")
    code, _, err = _run(["eval", "interaction", "--train", str(lst), "--test", str(lst),
                         "--label-map", str(bad)], capsys)
    assert code == 2 and "expected a non-empty mapping" in err


def test_class_name_from_numbered_and_named_folders(sbu, tmp_path):
    src = sbu / "Skeletons_Check" / "s01s02" / "08" / "001" / "skeleton_A.mat"
    m = load_motion(src)
    assert class_name(m) == "punching"
    assert class_name(m, {"8": "strike"}) == "strike"  # folder numbers compare as numbers
    assert class_name(m, {"punching": "hit"}) == "hit"
    assert class_name(m, {"kicking": "x"}) == "punching"  # not in the map: unchanged
    named = tmp_path / "punching" / "3" / "skeleton_A.mat"
    named.parent.mkdir(parents=True)
    shutil.copy(src, named)
    assert class_name(load_motion(named)) == "punching"
    lm = tmp_path / "m.yaml"
    lm.write_text("01: approach\n")
    assert load_label_map(lm) == {"1": "approach"}
    lm.write_text("01: [a, b]\n")
    with pytest.raises(ConfigError, match="expected a class name"):
        load_label_map(lm)


def test_dtw_rms_aligns_a_time_shifted_copy():
    t = np.linspace(0, 1, 30)
    a = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=1)
    u = t**1.6  # the same motion, slow at first, then fast: a monotone time warp
    b = np.stack([np.sin(2 * np.pi * u), np.cos(2 * np.pi * u)], axis=1)
    frame = float(np.sqrt(np.mean((a - b) ** 2)))
    assert dtw_rms(a, a) == 0.0
    assert frame > 0.5 and dtw_rms(a, b) < 0.15 * frame
    # brute-force check of the accumulated cost on a tiny case
    x, y = np.array([[0.0], [1.0], [2.0]]), np.array([[0.0], [2.0]])
    # best path (0,0) (1,0)|(1,1) (2,1): costs 0 + 1 + 0 over 3 pairs, 1 column
    assert dtw_rms(x, y) == pytest.approx(np.sqrt(1 / 3))


def test_recording_checks_shapes():
    q = np.zeros((5, 20))
    with pytest.raises(DataFormatError, match="rel_actor"):
        TwoPartyRecording("p", "c", None, 0.1, q, q, np.zeros((4, 10)), np.zeros((5, 10)))


def test_meta_phase_from_start_follows_the_interaction():
    rng = np.random.default_rng(5)
    t = np.linspace(0, 1, 30)[:, None]
    up = [np.hstack([t, t]) + rng.normal(0, 0.02, (30, 2)) for _ in range(6)]
    down = [np.hstack([1 - t, t]) + rng.normal(0, 0.02, (30, 2)) for _ in range(6)]
    meta = MetaSpace.fit({"up": up, "down": down}, robot_dims=1, dt=0.1, rng=rng, n_states=5,
                         n_dims=1, span_frames=4, n_frames=20)
    x = np.hstack([t, t])
    ph = [meta.phase_from_start(x[: n + 1], 0) for n in range(30)]
    assert ph[0] < 0.15 and ph[-1] > 0.85
    assert np.all(np.diff(ph) > -1e-9)  # never runs backwards on a clean interaction
    # the free-start phase of the last window alone agrees at the end
    assert meta.phase(x[-4:], 0) == pytest.approx(ph[-1], abs=0.1)
    # but a trajectory that *begins* with the end's frame is at its start: state 1
    assert meta.phase_from_start(x[-1:], 0) < 0.15 < 0.85 < meta.phase(x[-1:], 0)


def _synthetic_recording(rng, c: int, group: str, k: int) -> TwoPartyRecording:
    """Class ``c`` of 3: the actor swings joint ``c``, the reactor moves joint ``10 + c`` by
    ``0.8 rad`` from its own (random) start pose, and the distance closes at a class rate."""
    T = 24 + int(rng.integers(-2, 3))
    u = np.linspace(0.0, 1.0, T)[:, None]
    qa = rng.normal(0, 0.02, (T, 20))
    qa[:, c] += np.sin(np.pi * u[:, 0])
    q0 = rng.normal(0, 0.3, 20)
    qr = q0 + rng.normal(0, 0.02, (T, 20))
    qr[:, 10 + c] += 0.8 * u[:, 0]
    rel = np.hstack([1.5 - (0.3 + 0.3 * c) * u, rng.normal(0, 0.02, (T, 9))])
    return TwoPartyRecording(f"{group}/{c}/{k}", "abc"[c], group, 1 / 15, qa, qr, rel,
                             rel + rng.normal(0, 0.02, rel.shape))


def test_closed_loop_reply_is_the_recognised_class_reply_from_the_robot_start_pose():
    rng = np.random.default_rng(11)
    train = [_synthetic_recording(rng, c, f"g{g}", k)
             for g in range(4) for c in range(3) for k in range(2)]
    route = SymbolRoute.fit(train, RouteSettings(n_states=4), np.random.default_rng(0))
    assert route.replies is not None and route.replies.shape == (3, 60, 30)
    for c in range(3):
        rec = _synthetic_recording(rng, c, "test", 0)
        _, gen, pred = route.closed_loop(rec)
        assert pred[-1] == "abc"[c]
        q0 = rec.q_reactor[0]
        # the reply starts at the robot's own pose (no jump to another body's mean pose) ...
        assert np.allclose(gen[0, :20], q0)
        # ... and moves the class's joint (by 0.6 of the demonstrated 0.8 rad: first to last
        # state mean of a 4-state HMM of a ramp), the others not
        disp = gen[-1, :20] - q0
        assert disp[10 + c] == pytest.approx(0.6, abs=0.12)
        assert np.abs(np.delete(disp, 10 + c)).max() < 0.15


def test_a_winner_at_the_grid_edge_is_followed_outward():
    base = RouteSettings()  # temperature 3, robot_scale 0.3
    grid = [{}, {"temperature": 1.0}, {"temperature": 9.0}, {"meta_states": 8}]
    assert edge_step(base, grid, {"temperature": 9.0}) == {"temperature": 27.0}
    assert edge_step(base, grid, {"temperature": 1.0}) == {"temperature": pytest.approx(1 / 3)}
    assert edge_step(base, [*grid, {"temperature": 27.0}], {"temperature": 27.0}) == {
        "temperature": 81.0}
    assert edge_step(base, [{}, {"robot_scale": 1.0}], {"robot_scale": 1.0}) == {
        "robot_scale": pytest.approx(1 / 0.3)}
    # not at an edge, not continuous, the default, or two settings at once: no step
    assert edge_step(base, [*grid, {"temperature": 27.0}], {"temperature": 9.0}) is None
    assert edge_step(base, grid, {"meta_states": 8}) is None
    assert edge_step(base, grid, {}) is None
    assert edge_step(base, grid, {"temperature": 9.0, "robot_scale": 1.0}) is None


def test_the_proto_variance_floor_reaches_the_route_and_gets_its_own_proto_spaces():
    rng = np.random.default_rng(12)
    train = [_synthetic_recording(rng, c, f"g{g}", k)
             for g in range(4) for c in range(3) for k in range(2)]
    st = RouteSettings(n_states=4)
    # the default grid holds the floor, alone and with the softer temperature
    assert {"proto_var_floor": 0.1} in DEFAULT_GRID
    assert {"proto_var_floor": 0.1, "temperature": 9.0} in DEFAULT_GRID

    def floor_ratio(route: SymbolRoute) -> float:
        """Smallest state variance over the class data's variance, per dimension."""
        out = []
        for space, obs in ((route.person, "actor_obs"), (route.robot, "reactor_obs")):
            for name, m in zip(space.names, space.models, strict=True):
                v = np.vstack([getattr(r, obs)() for r in train if r.label == name]).var(0)
                out.append((m.vars_ / v).min())
        return float(min(out))

    floored, rep = select_route(train, st, np.random.default_rng(0),
                                grid=[{"proto_var_floor": 0.5}])
    assert floor_ratio(floored) >= 0.5 - 1e-9 and rep["proto_fits"] == 1
    plain, rep = select_route(train, st, np.random.default_rng(0), grid=[{}])
    assert floor_ratio(plain) < 0.5
    # candidates differing only in the floor are scored on their own proto spaces
    _, rep = select_route(train, st, np.random.default_rng(0),
                          grid=[{}, {"temperature": 9.0}, {"proto_var_floor": 0.5}])
    assert rep["proto_fits"] == 2 and len(rep["scores"]) >= 3
    with pytest.raises(ConfigError, match="proto_var_floor"):
        RouteSettings(proto_var_floor=-0.1)


def test_a_one_frame_window_scores_each_frame_alone():
    rng = np.random.default_rng(13)
    train = [_synthetic_recording(rng, c, f"g{g}", k)
             for g in range(2) for c in range(3) for k in range(2)]
    route = SymbolRoute.fit(train, RouteSettings(n_states=4, span_frames=1),
                            np.random.default_rng(0))
    x = train[0].actor_obs()
    ll = causal_loglik(route.person.bank, x, 1)
    want = np.stack([route.person.bank.score(x[t:t + 1], free_start=True)
                     for t in range(len(x))])
    assert np.allclose(ll, want)
    # and a longer window is not the same thing
    assert not np.allclose(causal_loglik(route.person.bank, x, 4), want)


def test_folds_as_ray_tasks_give_the_same_result(sbu, tmp_path):
    lst = tmp_path / "l.txt"
    lst.write_text("\n".join(_pairs(sbu, SETS)))
    folds = folds_by_group(load_recordings([lst]))
    here = evaluate_interaction(folds)
    on_ray = evaluate_interaction(folds, map_folds=ray_folds(2, None))
    assert on_ray["sequences"] == here["sequences"]
    assert on_ray["per_fold"] == here["per_fold"]
    assert (on_ray["accuracy"], on_ray["reply_dtw"]) == (here["accuracy"], here["reply_dtw"])


def test_a_fold_without_test_recordings_is_refused_before_any_work():
    rng = np.random.default_rng(14)
    train = [_synthetic_recording(rng, c, f"g{g}", 0) for g in range(2) for c in range(3)]
    calls = []

    def counting(fn, args, on_fold):
        calls.append(len(args))
        return serial_folds(fn, args, on_fold)

    with pytest.raises(ConfigError, match="fold 'empty' has no test recording"):
        evaluate_interaction([("full", train, train[:1]), ("empty", train, [])],
                             map_folds=counting)
    assert calls == []  # no fold was trained
