"""Shared test fixtures.

Tests that need the external motion data (``$MIMETIC_DATA``, default ``../shared/data``) use the
``dataset`` fixture factory: it *fails* when ``CI`` is set and the data is missing, and skips with
a clear reason otherwise.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from mimetic_scenarios.fight.clips import CROSS_DATASET
from mimetic_scenarios.fight.real import RealFightConfig, load_strikes, train_real_model
from mimetic_scenarios.fight.training import FightTrainingConfig

from mimetic.interaction.model import InteractionModel
from mimetic.paths import data_root


def _require_dataset(name: str) -> Path:
    path = data_root() / name
    if not path.is_dir():
        msg = f"external dataset {name!r} not found at {path} (set MIMETIC_DATA)"
        if os.environ.get("CI"):
            pytest.fail(msg + " -- required when CI is set")
        pytest.skip(msg)
    return path


@pytest.fixture
def dataset() -> Callable[[str], Path]:
    """Return a function ``dataset(name) -> Path`` that skips/fails when the data is missing."""
    return _require_dataset


@pytest.fixture(scope="session")
def cross_dataset_model(tmp_path_factory: pytest.TempPathFactory) -> InteractionModel:
    """A light fight model trained on PRECOG Seq1/Seq2 strikes 2-7 with the cross-dataset
    settings (:data:`~mimetic_scenarios.fight.clips.CROSS_DATASET`): for Bandai clips and the
    live stream (trained once per test session)."""
    csv = _require_dataset("precog") / "Dataset" / "CSV"
    folder = tmp_path_factory.mktemp("seq12")
    for name in (f"Seq{k}_{n}.csv" for k in (1, 2) for n in range(2, 8)):
        (folder / name).symlink_to(csv / name)
    strikes, idles, _ = load_strikes(folder)
    cfg = RealFightConfig(training=FightTrainingConfig(n_iter=10, n_robot_demos=4),
                          **CROSS_DATASET)  # type: ignore[arg-type]
    return train_real_model(strikes, idles, cfg)
