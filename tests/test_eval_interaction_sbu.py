"""Regression guard of the SBU interaction figures (issue 12): the route with the packaged
grid, on four fixed leave-one-set-out folds of the whole SBU data, against stored hit counts.

The folds were picked as folds where the route's settings matter (the 6-candidate grid of
an earlier release scores 39 whole / 38 first-half hits on them). The baseline is what
:func:`evaluate_interaction` printed on this release (``mimetic eval interaction --data
../shared/data/sbu_kinect_interaction --cv sets`` reports the same folds in
``per_fold``); the tolerance allows 2 recordings for numerical differences between
machines.
"""

from __future__ import annotations

from mimetic_robot.interaction_data import find_pair_lists, load_recordings

from mimetic.evaluation.interaction import evaluate_interaction, folds_by_group

#: Held-out sets of the guard (46 test recordings).
FOLDS = ("s01s03", "s03s02", "s05s03", "s07s03")
#: Hits on them: whole recordings and their first half (meta recognition, observed).
BASELINE = {"whole": 43, "half": 43}
#: Allowed shortfall [recordings].
TOLERANCE = 2


def test_the_route_keeps_its_sbu_recognition_on_four_folds(dataset) -> None:
    recs = load_recordings(find_pair_lists(dataset("sbu_kinect_interaction")))
    folds = [f for f in folds_by_group(recs) if f[0] in FOLDS]
    assert [f[0] for f in folds] == sorted(FOLDS)
    r = evaluate_interaction(folds)
    seqs = r["sequences"]
    assert len(seqs) == 46
    hits = {"whole": sum(s["observed"]["1.0"] == s["label"] for s in seqs),
            "half": sum(s["observed"]["0.5"] == s["label"] for s in seqs)}
    for key, want in BASELINE.items():
        assert hits[key] >= want - TOLERANCE, (key, hits, BASELINE)
    # the route beats the plain classifier it is built from on the same folds
    plain = sum(s["plain_both"]["1.0"] == s["label"] for s in seqs)
    assert hits["whole"] > plain, (hits, plain)
