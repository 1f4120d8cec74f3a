"""``mimetic eval interaction``: the meta level on real two-person recordings, against plain
classifiers and reply baselines computed in the same run.

Input: :class:`~mimetic.interaction.relation.TwoPartyRecording` s (the actor plays the person,
the reactor the robot's role), split into folds (``--cv sets``: leave one recording group,
SBU's two-person set, out; or one train/test fold). Per fold everything is trained on the
training recordings only (:mod:`.interaction_route`, :mod:`.interaction_reply`); a test
recording whose class training does not know is *reported apart* (``unknown``: how many, and
what each was taken for) and enters no other figure.

Figures (``--json``), over the test recordings of known classes:

- ``accuracy``: class of the whole recording by meta recognition (maximum likelihood of the
  meta symbols, start in state 1) of the joint trajectory ``[x_R; x_H]`` as recorded (the
  reactor's motion is the robot's own, known motion); ``accuracy_at`` {"0.25", "0.5",
  "0.75"}: from the first 25/50/75 % of the frames (``max(1, round(f T))``; the points are
  causal, so this is what was recognisable at that moment). ``confusion``: rows true, columns
  predicted (whole recordings). ``per_class``.
- ``closed_loop``: the same when the robot *replaces* the reactor: its half of the joint
  trajectory is what it generates itself, from the person alone (Fig. 2(3),
  :meth:`SymbolRoute.closed_loop`).
- ``reply_accuracy``, ``reply_dtw``, ``reply_frame`` [rad]: the robot's generated reply of the
  closed loop judged by an independent classifier of replies and against the real reactor's
  retargeted reply (joint space relative to the start pose; :mod:`.interaction_reply`).
  ``reply_accuracy_real`` (= ``reply_classifier.accuracy_on_real``) is that classifier on
  the real test replies: the ceiling of ``reply_accuracy``. ``reply_other``: the same
  figures and the closed-loop recognition for the route's other way of generating the reply
  (``RouteSettings.reply``, computed in the same run).
- ``plain``: the plain classifiers the route is built from, per-class HMMs on the same
  observations: ``both`` (the two parties' observations side by side: compare with
  ``accuracy``) and ``person`` (the actor's alone: compare with ``closed_loop``);
  ``both_floor`` and ``person_floor``: the same with the proto HMMs' variance floor of the
  grid (:data:`PLAIN_VAR_FLOOR`).
- ``baselines``: ``still``, ``mirror``, ``nearest``, ``class_mean`` replies with the same reply
  figures; ``class_mean`` uses the route's closed-loop recognition. ``nearest_recognition``:
  the class of the nearest training recording (a DTW 1-nearest-neighbour classifier of the
  person's motion so far), whole recording and at the fractions.
- ``sequences``: every test recording's predictions and reply figures; ``unknown``: the
  recordings of classes training does not know, with what each was taken for.

**Settings.** No fold's choice uses its test set. Per fold, the route's window, meta states,
softmax temperature, robot weight and proto variance floor are chosen among a grid
(:data:`~mimetic.evaluation.interaction_select.DEFAULT_GRID`; how it grew, and what of it was
fixed before the first test: that module's doc) by cross-validation inside the training
recordings (:func:`~mimetic.evaluation.interaction_select.select_route`); the choice of every
fold is reported (``per_fold[i].selected``, ``scores``; ``selection``). The other settings
are fixed rules: ``n_states`` by :func:`auto_states`, 10 Baum-Welch iterations, a 5-fold
cross-fit of the training points, 60-frame patterns, the reply classifier's 5 % variance
floor.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mimetic.errors import ConfigError
from mimetic.evaluation.interaction_reply import (
    BASELINES,
    ClassMeanReply,
    as_reply,
    mirror_reply,
    nearest_replies,
    real_reply,
    reply_errors,
    still_reply,
)
from mimetic.evaluation.interaction_route import (
    HMMClassifier,
    RouteSettings,
    SymbolRoute,
    with_states,
)
from mimetic.evaluation.interaction_select import (
    DEFAULT_GRID,
    EXTEND_AXES,
    EXTEND_STEPS,
    SELECT_FOLDS,
    select_route,
)
from mimetic.interaction.relation import TwoPartyRecording

__all__ = ["FRACTIONS", "Fold", "FoldMap", "folds_by_group", "evaluate_fold",
           "serial_folds", "evaluate_interaction"]

#: Observed fractions of ``accuracy_at``.
FRACTIONS = (0.25, 0.5, 0.75)
#: Relative variance floor of the reply classifier (5 % of the pooled variance, as the meta
#: space's floor): it judges smooth generated or averaged replies as well as the noisy
#: recorded ones it learns from (without it a class's mean reply is taken for another class).
REPLY_VAR_FLOOR = 0.05

#: Relative variance floor of the plain classifiers ``plain.both_floor`` and
#: ``plain.person_floor``: the route's grid value of ``proto_var_floor``, so that the route is
#: compared with the plain classifier it is built from under the same regulariser too.
PLAIN_VAR_FLOOR = 0.1

Fold = tuple[str, Sequence[TwoPartyRecording], Sequence[TwoPartyRecording]]


def folds_by_group(recs: Sequence[TwoPartyRecording]) -> list[Fold]:
    """Leave-one-group-out folds ``(group, train, test)``.

    Raises:
        ConfigError: a recording without a group, or fewer than 2 groups.
    """
    missing = [r.name for r in recs if r.group is None]
    if missing:
        raise ConfigError(f"--cv sets needs the set of every recording; none for {missing[0]} "
                          "(layout <set>/<class>/<rep>/<file>)", field="--cv")
    groups = sorted({str(r.group) for r in recs})
    if len(groups) < 2:
        raise ConfigError(f"--cv sets needs at least 2 sets, got {groups}", field="--cv")
    return [(g, [r for r in recs if r.group != g], [r for r in recs if r.group == g])
            for g in groups]


def _at(predict: Callable[[int | None], str], T: int) -> dict[str, str]:
    out = {"1.0": predict(None)}
    out.update({str(f): predict(max(1, int(round(f * T)))) for f in FRACTIONS})
    return out


def _test_one(rec: TwoPartyRecording, route: SymbolRoute, plain: dict[str, HMMClassifier],
              reply_clf: HMMClassifier, cm: ClassMeanReply, train: Sequence[TwoPartyRecording]
              ) -> dict[str, Any]:
    T = rec.n_frames
    joint = route.observed(rec)
    cl_joint, gen, pred_frames = route.closed_loop(rec)
    other = "point" if route.settings.reply == "symbol" else "symbol"
    alt = SymbolRoute(route.person, route.robot, route.meta, route.robot_gen,
                      replace(route.settings, reply=other), route.lengths, route.replies)
    alt_joint, alt_gen, _ = alt.closed_loop(rec)
    both = _both_obs(rec)
    person = rec.actor_obs()
    nq = rec.q_reactor.shape[1]
    near, near_labels = nearest_replies(rec, train)
    replies = {"symbol": as_reply(gen[:, :nq], gen[:, nq:]),
               "symbol_other": as_reply(alt_gen[:, :nq], alt_gen[:, nq:]),
               "still": still_reply(rec),
               "mirror": mirror_reply(rec), "nearest": near,
               "class_mean": cm.reply(rec, pred_frames)}
    real = real_reply(rec)
    rep = {}
    for k, r in replies.items():
        dtw, frame = reply_errors(r, real, nq)
        rep[k] = {"class": reply_clf.predict(r), "dtw": dtw, "frame": frame}
    return {
        "name": rec.name, "group": rec.group, "label": rec.label, "n_frames": T,
        "observed": _at(lambda n: route.classify(joint, n), T),
        "closed_loop": _at(lambda n: route.classify(cl_joint, n), T),
        "closed_loop_other": _at(lambda n: route.classify(alt_joint, n), T),
        "plain_both": _at(lambda n: plain["both"].predict(both, n), T),
        "plain_person": _at(lambda n: plain["person"].predict(person, n), T),
        "plain_both_floor": _at(lambda n: plain["both_floor"].predict(both, n), T),
        "plain_person_floor": _at(lambda n: plain["person_floor"].predict(person, n), T),
        "replies": rep, "real_reply_class": reply_clf.predict(real),
        "nearest": _at(lambda n: near_labels[-1 if n is None else n - 1], T),
    }


def _both_obs(r: TwoPartyRecording) -> np.ndarray:
    return np.hstack([r.actor_obs(), r.reactor_obs()])


def _by_class(train: Sequence[TwoPartyRecording],
              obs: Callable[[TwoPartyRecording], np.ndarray]) -> dict[str, list[np.ndarray]]:
    return {c: [obs(r) for r in train if r.label == c] for c in sorted({r.label for r in train})}


def _accuracy(rows: Sequence[dict[str, Any]], key: str, frac: str = "1.0") -> float:
    if not rows:
        return float("nan")
    return float(np.mean([r[key][frac] == r["label"] for r in rows]))


def _confusion(rows: Sequence[dict[str, Any]], key: str, labels: Sequence[str]
               ) -> dict[str, Any]:
    idx = {c: i for i, c in enumerate(labels)}
    M = np.zeros((len(labels), len(labels)), dtype=np.int64)
    for r in rows:
        M[idx[r["label"]], idx[r[key]["1.0"]]] += 1
    return {"labels": list(labels), "matrix": M.tolist()}


def _recognition(rows: Sequence[dict[str, Any]], key: str, labels: Sequence[str]
                 ) -> dict[str, Any]:
    return {"accuracy": _accuracy(rows, key),
            "accuracy_at": {str(f): _accuracy(rows, key, str(f)) for f in FRACTIONS},
            "confusion": _confusion(rows, key, labels)}


def _reply_figures(rows: Sequence[dict[str, Any]], method: str, labels: Sequence[str]
                   ) -> dict[str, Any]:
    def figs(rs: Sequence[dict[str, Any]]) -> dict[str, Any]:
        if not rs:
            return {"n": 0}
        rep = [r["replies"][method] for r in rs]
        return {"n": len(rs),
                "reply_accuracy": float(np.mean([p["class"] == r["label"]
                                                 for p, r in zip(rep, rs, strict=True)])),
                "reply_dtw": float(np.mean([p["dtw"] for p in rep])),
                "reply_frame": float(np.mean([p["frame"] for p in rep]))}

    out = figs(rows)
    out["per_class"] = {c: figs([r for r in rows if r["label"] == c]) for c in labels}
    return out


def evaluate_fold(k: int, fold: Fold, settings: RouteSettings,
                  grid: Sequence[Mapping[str, Any]] = DEFAULT_GRID,
                  select_folds: int = SELECT_FOLDS, seed: int = 0) -> dict[str, Any]:
    """One fold of :func:`evaluate_interaction` (the ``k``-th; a task of its own when the
    folds run in parallel): select and train on ``fold``'s training recordings, test on its
    test recordings. Returns ``rows`` (one per test recording of a known class),
    ``unknown`` and the fold's ``per_fold`` entry (:func:`evaluate_interaction` has checked
    that the fold has test recordings).

    Raises:
        ConfigError: fewer than 2 training classes.
    """
    name, train, test = fold
    fst = with_states(settings, train)
    S = int(fst.n_states or 2)
    route, sel = select_route(train, fst, np.random.default_rng([seed, k]), grid=grid,
                              inner_folds=select_folds)
    known = set(route.classes)
    plain = {f"{c}{sfx}": HMMClassifier(_by_class(train, obs), S, settings.n_iter,
                                        rel_var_floor=fl)
             for c, obs in (("both", _both_obs), ("person", TwoPartyRecording.actor_obs))
             for sfx, fl in (("", 0.0), ("_floor", PLAIN_VAR_FLOOR))}
    reply_clf = HMMClassifier(_by_class(train, real_reply), S, settings.n_iter,
                              rel_var_floor=REPLY_VAR_FLOOR)
    cm = ClassMeanReply(train, settings.gen_frames)
    rows, unknown = [], []
    for rec in test:
        if rec.label not in known:
            unknown.append({"name": rec.name, "label": rec.label, "fold": name,
                            "predicted": route.classify(route.observed(rec))})
            continue
        row = _test_one(rec, route, plain, reply_clf, cm, train)
        row["fold"] = name
        rows.append(row)
    entry = {"fold": name, "n_test": len(rows), "accuracy": _accuracy(rows, "observed"),
             "closed_loop": _accuracy(rows, "closed_loop"),
             "plain_both": _accuracy(rows, "plain_both"), **sel}
    return {"rows": rows, "unknown": unknown, "per_fold": entry}


#: ``map_folds(fn, args, on_fold)``: ``[fn(*a) for a in args]`` in order (maybe in parallel),
#: calling ``on_fold(done, total, fold name)`` as folds finish.
FoldMap = Callable[[Callable[..., dict[str, Any]], Sequence[tuple[Any, ...]],
                    Callable[[int, int, str], None] | None], list[dict[str, Any]]]


def serial_folds(fn: Callable[..., dict[str, Any]], args: Sequence[tuple[Any, ...]],
                 on_fold: Callable[[int, int, str], None] | None = None
                 ) -> list[dict[str, Any]]:
    """The default :data:`FoldMap`: one fold after the other in this process."""
    out = []
    for i, a in enumerate(args):
        out.append(fn(*a))
        if on_fold is not None:
            on_fold(i + 1, len(args), a[1][0])
    return out


def evaluate_interaction(
    folds: Sequence[Fold],
    *,
    settings: RouteSettings | None = None,
    grid: Sequence[Mapping[str, Any]] = DEFAULT_GRID,
    select_folds: int = SELECT_FOLDS,
    seed: int = 0,
    cv: str = "sets",
    on_fold: Callable[[int, int, str], None] | None = None,
    map_folds: FoldMap = serial_folds,
) -> dict[str, Any]:
    """Run the evaluation over ``folds`` and return the JSON-ready result (module doc).

    Args:
        folds: ``(name, train, test)`` per fold (:func:`folds_by_group`, or one train/test
            split).
        settings: the route's settings (default :class:`RouteSettings`): the base the
            ``grid`` changes.
        grid: candidate changes of ``settings``, chosen per fold by cross-validation inside
            the training recordings (:func:`~mimetic.evaluation.interaction_select.
            select_route`, ``select_folds`` inner folds); ``({},)``: no selection.
        seed: seed of the triple averaging (meta and robot generation).
        cv: name of the cross-validation, for the report.
        on_fold: called as ``on_fold(done, total, name)`` after each fold (progress).
        map_folds: how the folds (:func:`evaluate_fold`) are run: :func:`serial_folds`, or
            e.g. one Ray task each (``mimetic eval interaction --workers``); the result is
            the same.

    Raises:
        ConfigError: a fold with fewer than 2 training classes or no test recording.
    """
    st = settings or RouteSettings()
    t0 = time.perf_counter()
    for name, _, test in folds:  # before any work
        if not test:
            raise ConfigError(f"fold {name!r} has no test recording", field="--test")
    done = map_folds(evaluate_fold,
                     [(k, tuple(f), st, tuple(grid), select_folds, seed)
                      for k, f in enumerate(folds)], on_fold)
    rows = [r for d in done for r in d["rows"]]
    unknown = [u for d in done for u in d["unknown"]]
    per_fold = [d["per_fold"] for d in done]
    labels = sorted({r["label"] for r in rows} | {c for r in rows for c in (
        r["observed"]["1.0"], r["closed_loop"]["1.0"], r["closed_loop_other"]["1.0"],
        r["plain_both"]["1.0"],
        r["plain_person"]["1.0"], r["plain_both_floor"]["1.0"], r["plain_person_floor"]["1.0"],
        r["nearest"]["1.0"])})
    obs = _recognition(rows, "observed", labels)
    sym = _reply_figures(rows, "symbol", labels)
    other = "point" if st.reply == "symbol" else "symbol"
    real_acc = (float(np.mean([r["real_reply_class"] == r["label"] for r in rows])) if rows
                else float("nan"))
    result: dict[str, Any] = {
        "accuracy": obs["accuracy"], "accuracy_at": obs["accuracy_at"],
        "reply_accuracy": sym.get("reply_accuracy", float("nan")),
        "reply_dtw": sym.get("reply_dtw", float("nan")),
        "reply_frame": sym.get("reply_frame", float("nan")),
        "reply_accuracy_real": real_acc,
        "per_class": {c: {"n": sum(r["label"] == c for r in rows),
                          "accuracy": _accuracy([r for r in rows if r["label"] == c],
                                                "observed"),
                          "closed_loop": _accuracy([r for r in rows if r["label"] == c],
                                                   "closed_loop"),
                          **{k: v for k, v in sym["per_class"][c].items() if k != "n"}}
                      for c in labels if any(r["label"] == c for r in rows)},
        "confusion": obs["confusion"],
        "closed_loop": _recognition(rows, "closed_loop", labels),
        "plain": {k: _recognition(rows, f"plain_{k}", labels)
                  for k in ("both", "person", "both_floor", "person_floor")},
        "plain_var_floor": PLAIN_VAR_FLOOR,
        "baselines": {b: _reply_figures(rows, b, labels) for b in BASELINES},
        "nearest_recognition": _recognition(rows, "nearest", labels),
        "reply_classifier": {"accuracy_on_real": real_acc},
        "reply_other": {"reply": other, "closed_loop": _recognition(rows, "closed_loop_other",
                                                                    labels),
                        **_reply_figures(rows, "symbol_other", labels)},
        "selection": _selection_summary(per_fold, grid, select_folds),
        "unknown": _unknown_summary(unknown),
        "n_sequences": len(rows), "n_folds": len(folds), "cv": cv, "per_fold": per_fold,
        "settings": st.to_dict(), "seed": int(seed),
        "errors": [{"name": r["name"], "true": r["label"], "predicted": r["observed"]["1.0"]}
                   for r in rows if r["observed"]["1.0"] != r["label"]],
        "sequences": rows,
        "timing_s": {"total": time.perf_counter() - t0},
    }
    return result


def _selection_summary(per_fold: Sequence[dict[str, Any]], grid: Sequence[Mapping[str, Any]],
                       inner_folds: int) -> dict[str, Any]:
    """How often each candidate was chosen over the folds: the grid's, then the values
    beyond its edge that some fold chose (``extended``)."""
    chosen: list[dict[str, Any]] = [{"candidate": dict(g), "folds": 0} for g in grid]
    for f in per_fold:
        cand = f["scores"][f["index"]]["candidate"] if f.get("scores") else {}
        row = next((c for c in chosen if c["candidate"] == cand), None)
        if row is None:
            row = {"candidate": dict(cand), "folds": 0, "extended": True}
            chosen.append(row)
        row["folds"] += 1
    return {"grid": [dict(g) for g in grid], "inner_folds": inner_folds,
            "objective": "mean of inner accuracy and accuracy_at 0.5 (meta recognition of "
                         "cross-fitted training points)",
            "extend": {"axes": list(EXTEND_AXES), "steps": EXTEND_STEPS},
            "chosen": chosen}


def _unknown_summary(unknown: Sequence[dict[str, Any]]) -> dict[str, Any]:
    classes: dict[str, dict[str, Any]] = {}
    for u in unknown:
        c = classes.setdefault(u["label"], {"n": 0, "predicted": {}})
        c["n"] += 1
        c["predicted"][u["predicted"]] = c["predicted"].get(u["predicted"], 0) + 1
    return {"n": len(unknown), "classes": classes, "sequences": list(unknown)}
