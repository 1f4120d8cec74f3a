"""``mimetic demo`` end to end into a tmp folder, and the PNG figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from mimetic.plotting.space import (
    _new_figure,
    _place_labels,
    ellipse_params,
    plot_space,
    plot_timeline,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_ellipse_params() -> None:
    w, h, ang = ellipse_params(np.diag([4.0, 1.0]))
    assert (w, h) == pytest.approx((8.0, 4.0)) and ang % 180 == pytest.approx(0.0)
    w, h, ang = ellipse_params(np.array([[1.0, 0.0], [0.0, 9.0]]), n_sigma=1.0)
    assert (w, h) == pytest.approx((6.0, 2.0)) and ang % 180 == pytest.approx(90.0)


def test_demo_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mimetic_robot.motions import PATTERN_NAMES
    from mimetic_scenarios.demo import main

    from mimetic.symbols.space import ProtoSymbolSpace

    out = tmp_path / "run"
    assert main(argparse.Namespace(out=str(out), seed=3)) == 0
    for name in ("metrics.json", "config.json", "space.png", "timeline.png", "space.npz"):
        assert (out / name).is_file(), name
    for png in ("space.png", "timeline.png"):
        assert (out / png).read_bytes()[:8] == PNG_MAGIC
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_symbols"] == len(PATTERN_NAMES) and m["symbols"] == list(PATTERN_NAMES)
    assert m["classification_accuracy"] >= 0.9
    # the stream mixes 9 patterns that share the guard pose: well above chance (1/9)
    assert 0.5 < m["window_accuracy"] <= 1.0 and m["n_windows"] > 100
    assert np.isfinite(m["stress"]) and len(m["eigenvalues"]) == len(PATTERN_NAMES)
    assert set(m["timing_s"]) >= {"fit", "recognition_per_window_ms", "total"}
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["seed"] == 3 and cfg["n_train"] == 8
    space = ProtoSymbolSpace.load(out / "space.npz")
    assert space.names == tuple(PATTERN_NAMES)
    text = capsys.readouterr().out
    assert "window accuracy" in text and str(out.resolve()) in text


def test_plot_space_and_timeline(tmp_path: Path) -> None:
    from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
    from mimetic.symbols.space import ProtoSymbolSpace

    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 30)[:, None]
    data = {f"s{k}": [np.sin(2 * np.pi * (k + 1) * t + np.arange(3)) + 0.05 *
                      rng.standard_normal((30, 3)) for _ in range(3)] for k in range(4)}
    space = ProtoSymbolSpace.fit(data, dt=0.03, n_states=4, rng=rng)
    stream = np.concatenate([v[0] for v in data.values()])
    trace = StepwiseRecogniser(space).run(stream)
    comp = SparsenessCompensation.from_trace(space, trace)
    for dims in (2, 3):
        p = plot_space(space, tmp_path / f"s{dims}.png", trace=trace, compensation=comp,
                       dims=dims, title="test")
        assert p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 10_000
    p = plot_timeline(trace.times, np.zeros(len(trace.times), dtype=int), trace.best,
                      space.names, tmp_path / "tl.png", weights=trace.weights)
    assert p.read_bytes()[:8] == PNG_MAGIC


def test_plot_cli_trains_on_data(tmp_path: Path) -> None:
    from mimetic.cli.commands import plot_space_main as main

    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 25)[:, None]
    for k in range(3):
        (tmp_path / "d" / f"c{k}").mkdir(parents=True)
        for i in range(3):
            q = np.cos(2 * np.pi * (k + 1) * t + np.arange(4)) + 0.05 * rng.standard_normal(
                (25, 4))
            np.savez(tmp_path / "d" / f"c{k}" / f"m{i}.npz", q=q, dt=np.float64(0.03))
    out = tmp_path / "space.png"
    args = argparse.Namespace(space=None, data=str(tmp_path / "d"), stream=None, out=str(out),
                              seed=0)
    assert main(args) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_cli_from_saved_space_without_stream(tmp_path: Path) -> None:
    from mimetic.cli.commands import plot_space_main as main
    from mimetic.symbols.space import ProtoSymbolSpace

    rng = np.random.default_rng(2)
    data = {f"s{k}": [rng.normal(size=(20, 3)) + k for _ in range(3)] for k in range(3)}
    ProtoSymbolSpace.fit(data, dt=0.03, n_states=3).save(tmp_path / "sp.npz")
    out = tmp_path / "sp.png"
    args = argparse.Namespace(space=str(tmp_path / "sp.npz"), data=None, stream=None,
                              out=str(out), seed=0)
    assert main(args) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_space_labels_do_not_overlap() -> None:
    """Symbols crowded together (guard / idle_sway / step_back in the robot's space) get
    labels whose boxes overlap neither each other nor the other symbols' markers."""
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    xy = np.array([[0.0, 0.0], [0.3, 0.1], [0.1, -0.2], [5.0, 5.0], [5.2, 5.1], [-4, 3]])
    ax.scatter(xy[:, 0], xy[:, 1], s=90)
    names = ["guard", "idle_sway", "step_back", "kick_left", "leg_guard", "duck"]
    boxes = _place_labels(fig, ax, xy, names)
    assert len(boxes) == len(names)
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (names[i], names[j])
