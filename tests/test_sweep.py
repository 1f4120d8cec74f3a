"""``mimetic sweep``: a tiny grid on a local Ray end to end (table against the runs, failing
runs listed with their seeds, resume), bad keys and values refused before anything runs, random
points, and a tiny Ray Tune + Optuna search."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from mimetic_control.config import load_config
from mimetic_robot.model import JOINT_NAMES
from mimetic_scenarios.runner import push_sweep, run_scenario
from mimetic_scenarios.schema import load_scenario
from mimetic_scenarios.sweep_jobs import make_jobs
from mimetic_scenarios.sweep_report import push_seed_table
from mimetic_scenarios.sweep_spec import apply_overrides, load_sweep, points

from mimetic.cli import main as cli_main
from mimetic.errors import ConfigError

SWEEPS = Path(__file__).resolve().parents[1] / "scenarios" / "sweeps"
TINY = SWEEPS / "tiny.yaml"
FIGS = ("min_com_margin_m", "min_cop_margin_m", "max_tilt_deg", "tracking_rmse_rad",
        "self_contacts", "fall_time_s")


def _need_ray() -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        msg = "Ray is not installed (pip install -e '.[cluster]')"
        if os.environ.get("CI"):
            pytest.fail(msg + " -- required when CI is set")
        pytest.skip(msg)


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli_main(list(argv))
    return rc, out.getvalue(), err.getvalue()


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    """The tiny sweep through the CLI, which starts (and stops) its own local Ray."""
    _need_ray()
    import ray

    assert not ray.is_initialized()
    out = tmp_path_factory.mktemp("sweep") / "tiny"
    rc, stdout, _ = _cli("sweep", str(TINY), "--out", str(out), "--workers", "2")
    assert not ray.is_initialized()
    return out, rc, stdout


@pytest.fixture(scope="module")
def shared_ray(tiny: tuple[Path, int, str]) -> Iterator[None]:
    """One local Ray (2 CPUs) for the later sweeps of this module: a sweep uses a Ray already
    started in its process (and leaves it running), which saves a start-up per sweep."""
    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             logging_level=logging.WARNING)
    yield
    ray.shutdown()


def test_tiny_sweep_table_matches_the_runs(tiny: tuple[Path, int, str]) -> None:
    out, rc, stdout = tiny
    assert rc == 0, stdout
    rows = _rows(out / "results.csv")
    assert sorted((r["balance.com_kp"], Path(r["scenario"]).stem, r["seed"]) for r in rows) == \
        sorted([(v, s, seed) for v in ("0.0", "0.6") for s in ("tiny_push", "tiny_big_push")
                for seed in ("0", "1")] + [(v, "tiny_push_limit", "0") for v in ("0.0", "0.6")])
    assert len(list((out / "runs").glob("*.json"))) == len(rows) == 10
    for r in rows:  # every row is the run written under runs/
        rec = json.loads((out / "runs" / f"{r['run']}.json").read_text())
        assert rec["overrides"] == {"balance.com_kp": float(r["balance.com_kp"])}
        for f in FIGS if "limit" not in r["scenario"] else ("push_limit_forward_Ns",):
            want = rec["figures"][f]
            assert (r[f] == "" if want is None else float(r[f]) == want), f
    # the override reaches the run: the same run in this process gives the same figures...
    spec = load_scenario(SWEEPS / "scenarios" / "tiny_push.yaml")
    m = run_scenario(spec, 1, cfg=apply_overrides(load_config(),
                                                  {"balance.com_kp": 0.6})).metrics
    by = {(r["balance.com_kp"], Path(r["scenario"]).stem, r["seed"]): r for r in rows}
    row = by["0.6", "tiny_push", "1"]
    for f in ("min_com_margin_m", "max_tilt_deg", "tracking_rmse_rad"):
        assert float(row[f]) == pytest.approx(m[f], rel=1e-9, abs=1e-12), f
    # ... and another gain or another seed gives other figures
    assert float(by["0.0", "tiny_push", "1"]["tracking_rmse_rad"]) != float(
        row["tracking_rmse_rad"])
    assert float(by["0.6", "tiny_push", "0"]["tracking_rmse_rad"]) != float(
        row["tracking_rmse_rad"])
    # the push bisection: its limit as push_sweep() gives it in this process
    lim = load_scenario(SWEEPS / "scenarios" / "tiny_push_limit.yaml").push_sweep
    want = push_sweep(apply_overrides(load_config(), {"balance.com_kp": 0.0}), lim)["forward"]
    assert float(by["0.0", "tiny_push_limit", "0"]["push_limit_forward_Ns"]) == want
    assert 0.0 < want < lim.max_impulse  # found by bisection, not the bounds
    for f in ("fell", "min_com_margin_m", "max_tilt_deg"):
        assert (out / "plots" / f"{f}__balance.com_kp.png").stat().st_size > 1000
    assert (out / "overview.png").exists() and (out / "summary.md").exists()
    if (out / "results.parquet").exists():
        pq = pytest.importorskip("pyarrow.parquet")
        assert pq.read_table(out / "results.parquet").num_rows == len(rows)


def test_failing_runs_are_listed_with_their_seeds(tiny: tuple[Path, int, str]) -> None:
    out, _, stdout = tiny
    fails = _rows(out / "failures.csv")
    # the first reason is the fall (a falling robot may also break counters on the way down)
    got = sorted((r["balance.com_kp"], Path(r["scenario"]).stem, r["seed"],
                  r["failed"].split(";")[0]) for r in fails)
    assert got == sorted((v, "tiny_big_push", s, "fell") for v in ("0.0", "0.6")
                         for s in ("0", "1"))
    for v in ("0.0", "0.6"):
        for s in ("0", "1"):
            line = f"balance.com_kp={v} scenarios/tiny_big_push.yaml seed {s}: fell"
            assert line in stdout, stdout
    assert "4 failing, 0 errors" in stdout


def test_rerun_skips_finished_runs(tiny: tuple[Path, int, str], shared_ray: None) -> None:
    out, _, _ = tiny
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert len(before) == 10
    rc, stdout, _ = _cli("sweep", str(TINY), "--out", str(out), "--workers", "2")
    assert rc == 0
    assert "10 finished runs skipped, 0 to run" in stdout
    assert "Ray:" not in stdout  # nothing to run: Ray is not even asked
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before
    # a lost run is the only one run again, with the same figures
    lost = sorted(before)[0]
    old = json.loads((out / "runs" / lost).read_text())
    (out / "runs" / lost).unlink()
    rc, stdout, _ = _cli("sweep", str(TINY), "--out", str(out), "--workers", "2")
    assert rc == 0 and "9 finished runs skipped, 1 to run" in stdout
    assert json.loads((out / "runs" / lost).read_text())["figures"] == old["figures"]
    assert len(_rows(out / "results.csv")) == 10


BAD = [
    ("grid:\n  balance.com_kpp: [0.1, 0.2]\n", "balance.com_kpp", 7, "com_kp"),
    ("grid:\n  balanse.com_kp: [0.1]\n", "balanse.com_kp", 7, "valid keys there"),
    ("grid:\n  balance: [0.1]\n", "balance", 7, "is a section"),
    ("grid:\n  balance.com_kp: [0.1, 9.0]\n", "balance.com_kp", 7, "out of range"),
    ("grid:\n  balance.com_kp: [0.1, true]\n", "balance.com_kp", 7, "expected a number"),
    ("random:\n  samples: 3\n  ranges:\n    self_collision.enabled: [0, 1]\n",
     "self_collision.enabled", 9, "a range needs a number"),
    ("tune:\n  metric: push_limit_up_Ns\n  mode: max\n  samples: 2\n"
     "  ranges: {balance.com_kp: [0, 1]}\n", "push_limit_up_Ns", 7, "unknown figure"),
    ("grid:\n  balance.com_kp: [0.1]\nfoo: 1\n", "foo", 8, "unknown key"),
]


@pytest.mark.parametrize(("search", "name", "line", "words"), BAD)
def test_bad_keys_and_values_are_refused_before_anything_runs(
        tmp_path: Path, search: str, name: str, line: int, words: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nscenarios: [stand]\nseeds: [0]\n\n\n" + search, encoding="utf-8")
    out = tmp_path / "out"
    rc, _, err = _cli("sweep", str(p), "--out", str(out))
    assert rc == 2
    assert err.startswith("mimetic: error: ") and name in err and words in err, err
    assert f"{p}:{line}" in err, err
    assert not out.exists()  # refused before any output or run


def test_random_points_are_seeded_and_in_range(tmp_path: Path) -> None:
    p = tmp_path / "r.yaml"
    p.write_text("name: r\nscenarios: [stand]\nrandom:\n  samples: 6\n  seed: 3\n  ranges:\n"
                 "    balance.com_kp: [0.1, 0.9]\n    failsafe.max_consecutive_failures: [2, 4]\n",
                 encoding="utf-8")
    a, b = points(load_sweep(p)), points(load_sweep(p))
    assert a == b and len(a) == 6
    assert all(0.1 <= x["balance.com_kp"] <= 0.9 for x in a)
    assert {x["failsafe.max_consecutive_failures"] for x in a} <= {2, 3, 4}
    assert all(type(x["failsafe.max_consecutive_failures"]) is int for x in a)
    assert len({x["balance.com_kp"] for x in a}) == 6


def test_override_of_one_joint_and_refusals() -> None:
    base = load_config()
    j = JOINT_NAMES[3]
    cfg = apply_overrides(base, {f"smoothing.max_velocity.{j}": 1.5, "balance.com_kp": 0.7})
    mv = cfg.smoothing.max_velocity.as_dict()
    assert mv[j] == 1.5 and cfg.balance.com_kp == 0.7
    assert {k: v for k, v in mv.items() if k != j} == {
        k: v for k, v in base.smoothing.max_velocity.as_dict().items() if k != j}
    with pytest.raises(ConfigError, match="not a joint"):
        apply_overrides(base, {"smoothing.max_velocity.elbow9": 1.0})
    with pytest.raises(ConfigError, match="self_collision.trigger_m"):  # cross-field check
        apply_overrides(base, {"self_collision.trigger_m": 0.0})


def test_tune_finds_the_best_of_its_trials(tmp_path: Path, shared_ray: None) -> None:
    p = tmp_path / "t.yaml"
    tiny_push = SWEEPS / "scenarios" / "tiny_push.yaml"
    p.write_text(f"name: t\nscenarios: [{tiny_push}]\nseeds: [0]\nduration_s: 0.8\ntune:\n"
                 "  metric: tracking_rmse_rad\n  mode: min\n  samples: 3\n"
                 "  ranges: {balance.com_kp: [0.0, 1.0]}\n", encoding="utf-8")
    out = tmp_path / "out"
    rc, stdout, _ = _cli("sweep", str(p), "--out", str(out), "--workers", "2")
    assert rc == 0, stdout
    rows = _rows(out / "results.csv")
    assert len(rows) == 3 == len(list((out / "runs").glob("*.json")))
    best = json.loads((out / "best.json").read_text())
    low = min(rows, key=lambda r: float(r["tracking_rmse_rad"]))
    assert best["value"] == pytest.approx(float(low["tracking_rmse_rad"]))
    assert best["overrides"]["balance.com_kp"] == pytest.approx(float(low["balance.com_kp"]))
    assert "best (min mean tracking_rmse_rad" in stdout


def test_a_seeded_push_sweep_is_one_job_per_seed_and_summarised_over_them() -> None:
    path = Path(__file__).resolve().parents[1] / "scenarios" / "push_sweep_seeds.yaml"
    spec = load_scenario(path)
    assert spec.push_sweep is not None and spec.push_sweep.seeds == tuple(range(10))
    jobs = make_jobs({"stepping.enabled": False}, [("p", spec, load_config())], [0], None)
    assert [j.seed for j in jobs] == list(range(10)) and len({j.key for j in jobs}) == 10
    assert all(not j.cfg.stepping.enabled for j in jobs)
    # min / median / max over the seeds of every pushed key, one column per override set
    recs = [{"key": f"{v}{s}", "overrides": {"stepping.enabled": v}, "scenario": "p.yaml",
             "scenario_name": "p", "seed": s, "failed": [], "error": None, "wall_s": 1.0,
             "figures": {"push_limit_forward_Ns": lim + s, "push_limit_min_Ns": lim + s}}
            for v, lim in ((True, 2.0), (False, 1.0)) for s in (0, 1, 2)]
    text = push_seed_table(recs, ["stepping.enabled"])
    rows = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert rows[0] == ("| push [N s] | stepping.enabled=False, p (3 seeds) | "
                       "stepping.enabled=True, p (3 seeds) |")
    assert rows[2] == "| forward | 1.00 / 2.00 / 3.00 | 2.00 / 3.00 / 4.00 |"
    assert push_seed_table(recs[:1] + recs[3:4], ["stepping.enabled"]) == ""  # one seed each
