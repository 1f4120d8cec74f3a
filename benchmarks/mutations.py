"""Mutation check: does the quick stability check notice a broken controller?

    python -m mimetic_benchmarks.mutations [--only NAME ...] [--json OUT] [--keep DIR]

Each mutation is applied to a *copy* of the project's source tree (the five packages laid out
under their import names in a temporary folder: ``mimetic``, ``mimetic_robot`` (robot/),
``mimetic_control`` (control/), ``mimetic_scenarios`` (scenarios/), ``mimetic_benchmarks``);
``mimetic check --quick --json`` then runs in a subprocess with that folder first on
``PYTHONPATH``, ahead of the editable install, so the repository's own files are never
modified. A configuration mutation edits the copy's ``control/configs/default.yaml`` (the
controller every quick-check scenario uses); a code mutation edits one source file of the
copy by an exact text replacement, and stops with an error when the text is not found (the
code moved on: update the mutation rather than report a silent pass).

The unmutated copy runs first and must pass; every mutation must make at least one check
fail (``caught``). Printed: the table mutation | failed checks | caught; ``--json`` writes it.
Exit status 0 when the unmutated run passes and every mutation is caught, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mimetic.errors import MimeticError
from mimetic.outputs import write_json

ROOT = Path(__file__).resolve().parents[1]
#: import name -> folder of the repository
PACKAGES = {"mimetic": "mimetic", "mimetic_robot": "robot", "mimetic_control": "control",
            "mimetic_scenarios": "scenarios", "mimetic_benchmarks": "benchmarks"}
CONFIG_FILE = "mimetic_control/configs/default.yaml"


class MutationError(MimeticError):
    """A mutation could not be applied (its target text is not in the source any more)."""


@dataclass(frozen=True)
class Mutation:
    """One deliberate break: ``edit`` maps the text of ``file`` (path inside the copied tree,
    under the import names) to the mutated text."""

    name: str
    what: str
    file: str
    edit: Callable[[str], str]


def _yaml_edit(change: Callable[[dict[str, Any]], None]) -> Callable[[str], str]:
    def edit(text: str) -> str:
        data = yaml.safe_load(text)
        change(data)
        return "# MUTATED by mimetic_benchmarks.mutations\n" + yaml.safe_dump(data,
                                                                             sort_keys=False)
    return edit


def _replace(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        n = text.count(old)
        if n != 1:
            raise MutationError(f"expected the text {old.strip()!r} exactly once, found it "
                                f"{n} times: update the mutation to the current code")
        return text.replace(old, new)
    return edit


def _no_self_collision(c: dict[str, Any]) -> None:
    c["self_collision"]["enabled"] = False


def _no_stepping(c: dict[str, Any]) -> None:
    c["stepping"]["enabled"] = False


def _zero_balance(c: dict[str, Any]) -> None:
    gains = [k for k in c["balance"] if k.endswith("_kp")]
    if not gains:
        raise MutationError("the controller YAML's balance section has no *_kp gain")
    for k in gains:
        c["balance"][k] = 0.0


MUTATIONS: tuple[Mutation, ...] = (
    Mutation("self_collision_off", "self_collision.enabled: false (controller YAML)",
             CONFIG_FILE, _yaml_edit(_no_self_collision)),
    Mutation("stepping_off", "stepping.enabled: false (controller YAML; issue 11)",
             CONFIG_FILE, _yaml_edit(_no_stepping)),
    Mutation("balance_gains_zero", "every balance.*_kp gain 0 (trunk_kp, com_kp, capture_kp "
             "...; controller YAML)", CONFIG_FILE, _yaml_edit(_zero_balance)),
    Mutation("ruckig_bypassed", "RuckigSmoother.update returns the raw reference "
             "(control/smoothing.py)", "mimetic_control/smoothing.py",
             _replace("        q_target = np.asarray(q_target, dtype=float)\n",
                      "        q_target = np.asarray(q_target, dtype=float)\n"
                      "        self.position = q_target.copy()  # MUTATION: pass-through\n"
                      "        return q_target.copy()\n")),
    Mutation("com_support_constraint_removed", "the CoM-in-support-polygon constraint "
             "lets the CoM 10 m outside the polygon: no constraint left (control/wbc.py)",
             "mimetic_control/wbc.py",
             _replace("add_com_polygon_constraint([np.zeros(2)], cfg.support.com_margin_m)",
                      "add_com_polygon_constraint([np.zeros(2)], -10.0)  # MUTATION")),
    Mutation("joint_limits_widened", "the QP's joint limits widened by 0.5 rad beyond the "
             "model's (control/wbc.py)", "mimetic_control/wbc.py",
             _replace("robot.set_joint_limits(name, float(a + m), float(b - m))",
                      "robot.set_joint_limits(name, float(a + m) - 0.5, "
                      "float(b - m) + 0.5)  # MUTATION")),
)


def copy_tree(dest: Path, root: Path = ROOT) -> Path:
    """Copy the five packages of ``root`` into ``dest`` under their import names."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")
    for name, folder in PACKAGES.items():
        shutil.copytree(root / folder, dest / name, ignore=ignore)
    return dest


def mutate(tree: Path, mutation: Mutation) -> None:
    """Apply ``mutation`` to the copied tree in place."""
    p = tree / mutation.file
    p.write_text(mutation.edit(p.read_text(encoding="utf-8")), encoding="utf-8")


def run_in_tree(tree: Path, argv: list[str], *, timeout_s: float = 1800.0
                ) -> subprocess.CompletedProcess:
    """Run ``python ARGV`` with ``tree`` first on PYTHONPATH (cwd: the tree's parent)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree) + (os.pathsep + env["PYTHONPATH"]
                                     if env.get("PYTHONPATH") else "")
    return subprocess.run([sys.executable, *argv], cwd=tree.parent, env=env,
                          capture_output=True, text=True, timeout=timeout_s, check=False)


def check_tree(tree: Path, out_json: Path) -> dict[str, Any]:
    """``mimetic check --quick --json`` in ``tree``: exit status, failed checks (``entry:
    message``), wall time [s]; ``error`` (the end of stderr) when no results were written."""
    t0 = time.perf_counter()
    cp = run_in_tree(tree, ["-m", "mimetic.cli", "check", "--quick", "--json", str(out_json)])
    rec: dict[str, Any] = {"exit": cp.returncode, "wall_s": time.perf_counter() - t0}
    if not out_json.exists():
        rec.update(failed=[], error=cp.stderr.strip().splitlines()[-1:] or ["(no output)"])
        return rec
    res = json.loads(out_json.read_text(encoding="utf-8"))
    rec["failed"] = [f"{e['name']}: {m}" for e in res["entries"] for m in e["failed"]]
    rec["sim_s"] = res.get("sim_s")
    return rec


def run_mutations(names: list[str] | None = None, keep: Path | None = None
                  ) -> dict[str, Any]:
    """The unmutated copy, then each mutation (all, or ``names``), each checked in its own
    copied tree. Returns the table as a dict (see :func:`main`)."""
    chosen = [m for m in MUTATIONS if names is None or m.name in names]
    unknown = set(names or ()) - {m.name for m in MUTATIONS}
    if unknown:
        raise MutationError(f"unknown mutation {', '.join(sorted(unknown))}; mutations: "
                            f"{', '.join(m.name for m in MUTATIONS)}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="mimetic-mutations-") as tmp:
        base = keep if keep is not None else Path(tmp)
        for mut in [None, *chosen]:
            name = "unmutated" if mut is None else mut.name
            tree = copy_tree(base / name / "tree")
            if mut is not None:
                mutate(tree, mut)
            rec = check_tree(tree, base / name / "check.json")
            rec.update(mutation=name, what="" if mut is None else mut.what)
            rec["caught"] = bool(rec["failed"] or rec.get("error"))
            rows.append(rec)
            print(f"{name}: exit {rec['exit']}, {len(rec['failed'])} failed checks "
                  f"({rec['wall_s']:.0f} s)", file=sys.stderr, flush=True)
    unmutated, muts = rows[0], rows[1:]
    return {"unmutated_passed": unmutated["exit"] == 0 and not unmutated["caught"],
            "all_caught": all(r["caught"] for r in muts), "unmutated": unmutated,
            "mutations": muts}


def table_text(result: dict[str, Any], width: int = 70) -> str:
    """The table mutation | failed checks | caught (markdown)."""
    lines = ["| mutation | failed checks | caught |", "|---|---|---|"]
    for r in [result["unmutated"], *result["mutations"]]:
        if r.get("error"):
            failed = f"check crashed: {r['error'][0][:width]}"
        elif r["failed"]:  # "entry: figure: baseline ..." -> "entry figure"
            short = [" ".join(f.split(": ")[:2]).split(" (")[0].split(" = ")[0]
                     for f in r["failed"]]
            shown = ", ".join(short[:4])
            more = f" (+{len(short) - 4} more)" if len(short) > 4 else ""
            failed = f"{len(short)}: {shown}{more}"
        else:
            failed = "none"
        caught = ("passes" if not r["caught"] else "FAILS") if r["mutation"] == "unmutated" \
            else ("yes" if r["caught"] else "NO")
        lines.append(f"| {r['mutation']} | {failed} | {caught} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m mimetic_benchmarks.mutations`` (see the module doc)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME",
                    help=f"only these mutations ({', '.join(m.name for m in MUTATIONS)})")
    ap.add_argument("--json", dest="json_out", default=None, help="write the table as JSON")
    ap.add_argument("--keep", default=None, help="keep the copied trees in this folder")
    args = ap.parse_args(argv)
    keep = None if args.keep is None else Path(args.keep)
    if keep is not None and keep.exists() and any(keep.iterdir()):
        ap.error(f"--keep {keep}: the folder exists and is not empty")
    result = run_mutations(args.only, keep)
    print(table_text(result))
    if args.json_out:
        write_json(args.json_out, result)
    ok = result["unmutated_passed"] and result["all_caught"]
    print(f"unmutated passes: {'yes' if result['unmutated_passed'] else 'NO'}; "
          f"every mutation caught: {'yes' if result['all_caught'] else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
