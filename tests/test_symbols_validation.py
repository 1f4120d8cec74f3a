"""Bad input at the boundary -> DataFormatError naming the field and what was expected."""

from __future__ import annotations

import numpy as np
import pytest

from mimetic.errors import DataFormatError
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank
from mimetic.symbols.mds import classical_mds
from mimetic.symbols.recognition import StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace


def good(T: int = 12, D: int = 3, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0, 1, (T, D))


def test_nan_names_sequence_and_frame():
    seqs = [good(seed=i) for i in range(5)]
    seqs[3][12 - 1, 1] = np.nan
    with pytest.raises(DataFormatError) as ei:
        LeftRightHMM(4).fit(seqs)
    msg = str(ei.value)
    assert "sequences[3]" in msg and "NaN at frame 11" in msg and "finite" in msg
    assert ei.value.field == "sequences[3]"


def test_inf_named():
    seqs = [good(), good()]
    seqs[1][0, 0] = np.inf
    with pytest.raises(DataFormatError, match=r"sequences\[1\].*inf at frame 0"):
        LeftRightHMM(4).fit(seqs)


def test_wrong_dimension_named():
    with pytest.raises(DataFormatError, match=r"sequences\[1\].*2 features.*expected 3"):
        LeftRightHMM(4).fit([good(D=3), good(D=2)])
    m = LeftRightHMM(3).fit([good()])
    with pytest.raises(DataFormatError, match="expected 3"):
        m.score(good(D=4))
    with pytest.raises(DataFormatError, match="window"):
        HMMBank([m]).score(good(D=4))
    with pytest.raises(DataFormatError, match="2-D"):
        m.score(np.zeros(5))


def test_ragged_rows_named():
    ragged = [[0.0, 1.0, 2.0], [1.0, 2.0]]
    with pytest.raises(DataFormatError, match=r"sequences\[0\].*ragged"):
        LeftRightHMM(2).fit([ragged])


def test_empty_inputs_named():
    with pytest.raises(DataFormatError, match="sequences.*empty"):
        LeftRightHMM(2).fit([])
    with pytest.raises(DataFormatError, match=r"sequences\[1\].*empty"):
        LeftRightHMM(2).fit([good(), np.zeros((0, 3))])
    with pytest.raises(DataFormatError, match="sequences_by_name"):
        ProtoSymbolSpace.fit({}, dt=0.03)
    with pytest.raises(DataFormatError, match=r"sequences_by_name\['b'\]"):
        ProtoSymbolSpace.fit({"a": [good()], "b": []}, dt=0.03, n_states=2)
    with pytest.raises(DataFormatError, match="dt"):
        ProtoSymbolSpace.fit({"a": [good()]}, dt=0.0)


def test_space_field_names_and_too_short_stream():
    sp = ProtoSymbolSpace.fit({"a": [good(seed=1)], "b": [good(seed=2) + 3]}, dt=0.03,
                              n_states=3, n_dims=2, n_iter=3)
    bad = good()
    bad[4, 2] = np.nan
    with pytest.raises(DataFormatError, match=r"\['a'\]\[1\].*NaN at frame 4"):
        ProtoSymbolSpace.fit({"a": [good(), bad]}, dt=0.03, n_states=3)
    rec = StepwiseRecogniser(sp, span=0.18, step=0.03)
    with pytest.raises(DataFormatError, match="stream.*5 frames.*at least 6"):
        rec.run(good(T=5))
    with pytest.raises(DataFormatError, match="stream.*NaN"):
        rec.run(np.full((10, 3), np.nan))
    with pytest.raises(DataFormatError, match="span"):
        StepwiseRecogniser(sp, span=0.001)
    with pytest.raises(DataFormatError, match="seq"):
        sp.classify(good(D=5))


def test_bad_hyper_parameters_and_mds_input():
    with pytest.raises(DataFormatError, match="n_states"):
        LeftRightHMM(0).fit([good()])
    with pytest.raises(DataFormatError, match="min_var"):
        LeftRightHMM(2, min_var=0.0).fit([good()])
    with pytest.raises(DataFormatError, match="distance"):
        classical_mds(np.ones((2, 3)))
    with pytest.raises(DataFormatError, match="distance"):
        classical_mds(np.array([[0, np.nan], [np.nan, 0]]))
