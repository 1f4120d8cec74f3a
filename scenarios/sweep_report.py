"""A sweep's outputs from its run records: ``results.csv`` (and ``results.parquet`` when
pyarrow is installed), ``failures.csv``, one PNG per (figure, swept key) under ``plots/``,
``overview.png`` (the main figures against every key on one page) and ``summary.md`` (the
table printed at the end: one row per override set and scenario, mean over seeds).
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from mimetic_scenarios.runner import seed_summary

from mimetic.outputs import atomic_write_text

try:  # optional: Parquet beside the CSV
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError:  # pragma: no cover - pyarrow is an optional extra
    pa = pq = None

__all__ = ["constant_figures", "figure_names", "format_summary", "plot_figures",
           "push_seed_table", "value_text", "write_failures", "write_results"]

#: figures drawn on overview.png and shown in the summary table (when present)
MAIN = ("fell", "min_com_margin_m", "min_cop_margin_m", "max_tilt_deg", "tracking_rmse_rad",
        "push_limit_min_Ns")


def figure_names(records: Sequence[dict[str, Any]]) -> list[str]:
    """Every figure present in the records, in first-seen order."""
    out: dict[str, None] = {}
    for r in records:
        for k in r["figures"]:
            out.setdefault(k, None)
    return list(out)


def _rows(records: Sequence[dict[str, Any]], keys: Sequence[str]) -> tuple[list[str], list[dict]]:
    figs = figure_names(records)
    cols = ["run", *keys, "scenario", "seed", *figs, "failed", "error", "wall_s"]
    rows = []
    for r in sorted(records, key=_order(keys)):
        row = {"run": r["key"], "scenario": r["scenario"], "seed": r["seed"],
               "failed": ";".join(r["failed"]), "error": r["error"] or "",
               "wall_s": round(r["wall_s"], 3)}
        row.update({k: r["overrides"].get(k) for k in keys})
        row.update({f: r["figures"].get(f) for f in figs})
        rows.append(row)
    return cols, rows


def _order(keys: Sequence[str]) -> Any:
    def key(r: dict[str, Any]) -> tuple:
        return (*(repr(r["overrides"].get(k)) for k in keys), r["scenario"], r["seed"])
    return key


def _write_csv(path: Path, cols: list[str], rows: list[dict]) -> None:
    lines: list[str] = []

    class _Sink:
        def write(self, s: str) -> None:
            lines.append(s)

    w = csv.DictWriter(_Sink(), fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, "".join(lines))


def write_results(out: Path, records: Sequence[dict[str, Any]], keys: Sequence[str]) -> list[Path]:
    """``results.csv`` (one row per run: run key, swept keys, scenario, seed, figures,
    failure reasons, error, wall time [s]) and ``results.parquet`` if pyarrow is installed."""
    cols, rows = _rows(records, keys)
    _write_csv(out / "results.csv", cols, rows)
    written = [out / "results.csv"]
    if pq is not None:
        table = pa.Table.from_pylist([{c: _parquet_value(row[c]) for c in cols} for row in rows])
        pq.write_table(table, out / "results.parquet")
        written.append(out / "results.parquet")
    return written


def _parquet_value(v: Any) -> Any:
    return repr(v) if isinstance(v, list | dict) else v


def write_failures(out: Path, records: Sequence[dict[str, Any]], keys: Sequence[str]) -> list[dict]:
    """``failures.csv``: the runs that fell, broke a counter or an expectation, or raised
    (swept keys, scenario, seed, reasons, error); returns those rows."""
    bad = [r for r in sorted(records, key=_order(keys)) if r["failed"]]
    cols = ["run", *keys, "scenario", "seed", "failed", "error"]
    rows = [{"run": r["key"], **{k: r["overrides"].get(k) for k in keys},
             "scenario": r["scenario"], "seed": r["seed"], "failed": ";".join(r["failed"]),
             "error": r["error"] or ""} for r in bad]
    _write_csv(out / "failures.csv", cols, rows)
    return rows


def _label(r: dict[str, Any]) -> str:
    """A scenario's short name for plots and the summary (its YAML ``name``)."""
    return str(r.get("scenario_name") or Path(r["scenario"]).stem)


def _numeric(v: Any) -> float | None:
    if v is None or isinstance(v, str):
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def _axis(values: list[Any]) -> tuple[list[float], list[str] | None]:
    """x positions of the key values: the numbers, or category indices for bools/strings."""
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return [float(v) for v in values], None
    cats = sorted({repr(v) for v in values})
    return [float(cats.index(repr(v))) for v in values], cats


#: at most this many combinations of the other keys get a line each (a grid); more (a random
#: search) and the line is the mean over all runs at each value
_MAX_LINES = 5


def _groups(records: Sequence[dict[str, Any]], key: str, keys: Sequence[str]
            ) -> list[tuple[str, str, list[dict[str, Any]]]]:
    """(scenario, other keys' values, runs): one line of a plot of ``key`` each."""
    others = [k for k in keys if k != key]
    combos = {tuple(repr(r["overrides"].get(k)) for k in others) for r in records}
    split = bool(others) and len(combos) <= _MAX_LINES
    out: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        rest = ", ".join(f"{k.rsplit('.', 1)[-1]}={r['overrides'].get(k)}" for k in others)
        out[_label(r), rest if split else ""].append(r)
    return [(scn, rest, rs) for (scn, rest), rs in sorted(out.items())]


def _draw(ax: Any, records: Sequence[dict[str, Any]], key: str, keys: Sequence[str],
          fig: str, scenarios: Sequence[str]) -> None:
    """Every run as a point, the mean over seeds per key value as a line: one line per
    scenario (line style) and combination of the other keys (colour)."""
    have = [r for r in records if _numeric(r["figures"].get(fig)) is not None]
    styles = ("-", "--", ":", "-.")
    colours: dict[str, str] = {}
    for scn, rest, rs in _groups(have, key, keys):
        xs, cats = _axis([r["overrides"][key] for r in rs])
        ys = [_numeric(r["figures"][fig]) for r in rs]
        colour = colours.setdefault(rest, f"C{len(colours) % 10}")
        style = styles[scenarios.index(scn) % len(styles)] if scn in scenarios else "-"
        ax.scatter(xs, ys, s=12, alpha=0.45, color=colour)
        means: dict[float, list[float]] = defaultdict(list)
        for x, y in zip(xs, ys, strict=True):
            means[x].append(y)
        mx = sorted(means)
        ax.plot(mx, [sum(means[x]) / len(means[x]) for x in mx], style, marker="o", ms=3,
                color=colour, label=" ".join(x for x in (scn, rest) if x))
        if cats:
            ax.set_xticks(range(len(cats)), cats)
    ax.set_xlabel(key)
    ax.set_ylabel("fell (fraction of runs)" if fig == "fell" else fig)
    ax.grid(alpha=0.3)


def constant_figures(records: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Figures with one and the same value in every run that has them ({figure: value}),
    e.g. a counter that stayed 0: they are not plotted."""
    vals: dict[str, set[float]] = defaultdict(set)
    for r in records:
        if not r["error"]:
            for f, v in r["figures"].items():
                if (x := _numeric(v)) is not None:
                    vals[f].add(x)
    return {f: next(iter(v)) for f, v in vals.items() if len(v) == 1}


def plot_figures(out: Path, records: Sequence[dict[str, Any]], keys: Sequence[str],
                 title: str) -> list[Path]:
    """One PNG per (figure, key) under ``plots/`` (figures that vary, see
    :func:`constant_figures`): every run as a point (each seed and each value of the other
    keys) and the mean per key value, one colour per scenario; and ``overview.png`` with the
    main figures. Returns the files written."""
    good = [r for r in records if not r["error"]]
    same = constant_figures(good)
    figs = [f for f in figure_names(good) if f not in same
            if any(_numeric(r["figures"].get(f)) is not None for r in good)]
    (out / "plots").mkdir(parents=True, exist_ok=True)
    written = []
    scenarios = sorted({_label(r) for r in good})
    for fig in figs:
        for key in keys:
            f = Figure(figsize=(5.5, 3.8))
            ax = f.subplots()
            _draw(ax, good, key, keys, fig, scenarios)
            ax.set_title(f"{title}: {fig} vs {key}\npoints: runs, lines: mean over seeds",
                         fontsize=8)
            ax.legend(fontsize=6)
            f.subplots_adjust(left=0.17, right=0.97, bottom=0.14, top=0.88)  # no tight_layout:
            # it draws the figure once more (~40 % of the plotting time)
            path = out / "plots" / f"{fig}__{key}.png"
            f.savefig(path, dpi=90)
            written.append(path)
    main = [f for f in MAIN if f in figs] or figs[:4]
    if main and keys:
        f = Figure(figsize=(max(6.0, 4.2 * len(keys)), 2.5 * len(main) + 0.8))
        axes = f.subplots(len(main), len(keys), squeeze=False)
        for j, key in enumerate(keys):  # one legend per column: its colours are its own
            legend: dict[str, Any] = {}
            for i, fig in enumerate(main):
                _draw(axes[i][j], good, key, keys, fig, scenarios)
                for h, lab in zip(*axes[i][j].get_legend_handles_labels(), strict=True):
                    legend.setdefault(lab, h)
            axes[0][j].legend(list(legend.values()), list(legend), fontsize=6)
        f.suptitle(f"sweep {title}: points = runs, lines = mean over seeds", fontsize=9)
        f.subplots_adjust(left=0.09 + 0.05 / len(keys), right=0.98, bottom=0.04, top=0.96,
                          hspace=0.45, wspace=0.32)
        f.savefig(out / "overview.png", dpi=80)
        written.append(out / "overview.png")
    return written


def _fmt(v: float | None, fig: str) -> str:
    if v is None:
        return "-"
    if fig.endswith("_m"):
        return f"{100 * v:.2f}"
    return f"{v:.3g}"


def value_text(v: Any) -> str:
    """A swept value for the console and the summary (a long float to 4 significant digits;
    the CSV keeps every digit)."""
    return f"{v:.4g}" if isinstance(v, float) and len(repr(v)) > 7 else str(v)


def _head(fig: str) -> str:
    return fig[:-2] + "_cm" if fig.endswith("_m") else fig


def format_summary(records: Sequence[dict[str, Any]], keys: Sequence[str]) -> str:
    """Markdown table, one row per override set: per scenario the runs that fell and the
    runs failing (of all its runs) and the mean over its seeds of the main figures that it
    has (margins in cm; a push bisection has its push limit, a closed-loop run the rest)."""
    scenarios = sorted({_label(r) for r in records})
    cols: list[tuple[str, str]] = []  # (scenario, figure or a count)
    for scn in scenarios:
        rs = [r for r in records if _label(r) == scn]
        if any("fell" in r["figures"] for r in rs):
            cols.append((scn, "fell"))
        cols.append((scn, "failing"))
        cols += [(scn, f) for f in MAIN if f != "fell" and any(
            _numeric(r["figures"].get(f)) is not None for r in rs)]
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in sorted(records, key=_order(keys)):
        groups[tuple(r["overrides"].get(k) for k in keys)].append(r)
    many = len(scenarios) > 1
    head = [*keys, *(f"{s}: {_head(f)}" if many else _head(f) for s, f in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, rs in groups.items():
        cells = [value_text(v) for v in g]
        for scn, fig in cols:
            mine = [r for r in rs if _label(r) == scn]
            if fig in ("fell", "failing"):
                n = sum(bool(r["figures"].get("fell") if fig == "fell" else r["failed"])
                        for r in mine)
                cells.append(f"{n}/{len(mine)}")
                continue
            vals = [x for r in mine if (x := _numeric(r["figures"].get(fig))) is not None]
            cells.append(_fmt(sum(vals) / len(vals) if vals else None, fig))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def push_seed_table(records: Sequence[dict[str, Any]], keys: Sequence[str]) -> str:
    """Markdown table of the push limits over seeds (empty when no push bisection ran on
    more than one seed): one row per pushed key (``push_limit_<key>_Ns``), one column per
    override set and scenario, each cell ``min / median / max`` [N s] over its seeds."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in sorted(records, key=_order(keys)):
        if any(f.startswith("push_limit_") for f in r["figures"]):
            groups[(*(r["overrides"].get(k) for k in keys), _label(r))].append(r)
    if not any(len(rs) > 1 for rs in groups.values()):
        return ""
    figs = [f for f in figure_names([r for rs in groups.values() for r in rs])
            if f.startswith("push_limit_") and f != "push_limit_min_Ns"]
    head = ["push [N s]"] + [
        ", ".join([*(f"{k}={value_text(v)}" for k, v in zip(keys, g[:-1], strict=True)),
                   f"{g[-1]} ({len(groups[g])} seeds)"]) for g in groups]
    stats = [seed_summary({r["seed"]: {f: float(r["figures"][f]) for f in figs
                                       if _numeric(r["figures"].get(f)) is not None}
                           for r in rs}) for rs in groups.values()]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in figs:
        cells = [f[len("push_limit_"):-len("_Ns")]]
        for st in stats:
            cells.append(f"{st['min'][f]:.2f} / {st['median'][f]:.2f} / {st['max'][f]:.2f}"
                         if f in st["min"] else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return ("\npush limits over seeds (min / median / max):\n\n" + "\n".join(lines) + "\n")
