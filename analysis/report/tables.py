"""`workbench tables`: Tables I-III with our rates and 95% intervals beside the paper's numbers, a figure
per table, the paired comparisons of the paper's claims and, where it was run, the data-scaling study.

Rates are printed as the paper prints them, in percent. Every table is given on each test set its index
names (the held-out set and the dataset's own CM test split), each with its floor (the per-task-mean
predictor: a row not clearly above it has not learnt *where*) and its ceiling (the labels in closed loop).
"""
from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from workbench.analysis.eval.results import load_results
from workbench.analysis.report.markdown import md_table
from workbench.analysis.report.style import PALETTE, percent_bars
from workbench.analysis.stats.compare import format_comparisons
from workbench.errors import WorkbenchError
from workbench.tasks import PAPER_RADIUS_KEYS

# the paper's columns (paper_tables.json's names) -> (heading, radius key; None: Rea-rate)
COLUMNS: dict[str, tuple[str, str | None]] = {**{f"pre_rate_{r}": (f"Pre-rate({r})", r) for r in PAPER_RADIUS_KEYS},
                                              "rea_rate": ("Rea-rate", None)}
TEST_SETS = {"heldout": "held-out test set", "cm": "the collection's own test split (80/10/10, as the paper's CM)"}
FLOOR, CEILING = "per-task mean (floor)", "labels, closed loop (ceiling)"
# a row trained on another backbone than the paper's (a profile's substitute) says so beside the paper's label
SUBSTITUTE_LABELS = {"vgg16_bn": "BatchNorm, pooled"}


def row_label(label: str, res: dict) -> str:
    """The paper's row label, with what the row's model substitutes for the paper's backbone, if anything."""
    backbone = (res.get("model") or {}).get("backbone")
    sub = SUBSTITUTE_LABELS.get(backbone) if backbone is not None else None
    return f"{label} ({sub})" if sub else label


def paper_tables() -> dict:
    return json.loads((Path(str(resources.files("workbench.analysis.report"))) / "paper_tables.json").read_text())


def _load_index(runs: Path) -> dict:
    path = runs / "reproduce.json"
    if not path.exists():
        raise WorkbenchError(f"{runs}: no reproduce.json (run `workbench reproduce --runs {runs}` first)")
    try:
        index = json.loads(path.read_text())
        index["tables"].items()
        if not all(isinstance(rows, dict) and rows for rows in index["tables"].values()):
            raise KeyError("tables")
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, AttributeError):
        raise WorkbenchError(f"{path}: not a reproduce index (corrupt or hand-edited?)") from None
    return index


def _ours(res: dict, columns: list[str]) -> dict:
    out = {}
    for col in columns:
        _, radius = COLUMNS[col]
        out[col] = res["overall"].get("rea_rate") if radius is None else res["overall"]["pre_rate"].get(radius)
    return out


def _test_set(res: dict) -> str:
    return f"{Path(res['dataset']).name} {res['split']}/{res['scenes']}"


def collect_rows(runs: Path) -> dict:
    """(table, test set) -> {title, columns, rows: [{label, test_set, n, ours: {col: rate}, paper: {col: number}}]}."""
    index = _load_index(runs)
    paper = paper_tables()
    out = {}
    for table, rows in index["tables"].items():
        ptab = paper[table]
        cols = ptab["columns"]
        for key in rows[next(iter(rows))] if isinstance(rows[next(iter(rows))], dict) else ["cm"]:
            block = {"title": ptab["title"], "columns": cols, "test_set": TEST_SETS.get(key, key), "rows": []}
            scenes_seen = []
            for label, rel in rows.items():
                rel = rel[key] if isinstance(rel, dict) else rel
                res = load_results(runs / rel)
                scenes_seen.append(res["scenes"])
                pvals = dict(zip(cols, ptab["rows"].get(label, [None] * len(cols))))
                block["rows"].append({"label": row_label(label, res), "test_set": _test_set(res), "n": res["overall"]["n"],
                                      "ours": _ours(res, cols), "paper": pvals,
                                      "task_done": res["overall"].get("task_done")})
            for name, label in (("floor", FLOOR), ("ceiling", CEILING)):
                for scenes in dict.fromkeys(scenes_seen):
                    rel = index.get(name, {}).get(key, {}).get(scenes)
                    if rel is None:
                        continue
                    res = load_results(runs / rel)
                    tag = f"{label}, {scenes}" if len(set(scenes_seen)) > 1 else label
                    block["rows"].append({"label": tag, "test_set": _test_set(res), "n": res["overall"]["n"],
                                          "ours": _ours(res, cols), "paper": dict.fromkeys(cols),
                                          "task_done": res["overall"].get("task_done")})
            out[f"{table}/{key}"] = block
    return out


def _cell(r: dict | None) -> str:
    if r is None or r.get("rate") is None:
        return "-"
    return f"{100 * r['rate']:.1f} [{100 * r['ci95'][0]:.1f}, {100 * r['ci95'][1]:.1f}]"


def _paper(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def _title(key: str, t: dict) -> str:
    table = key.split("/")[0]
    return f"{table.replace('_', ' ').title()}: {t['title']} — {t['test_set']}"


def format_tables(tables: dict, fmt: str = "md") -> str:
    blocks = []
    for key, t in tables.items():
        cols = t["columns"]
        physics = any(r.get("task_done") for r in t["rows"])      # where the closed loop was run
        head = ["", "test set", "n"] + [f"{COLUMNS[c][0]} % ours" for c in cols] + \
               [f"{COLUMNS[c][0]} % paper" for c in cols] + (["task done (physics) %"] if physics else [])
        body = [[r["label"], r["test_set"], str(r["n"])] + [_cell(r["ours"][c]) for c in cols]
                + [_paper(r["paper"][c]) for c in cols] + ([_cell(r.get("task_done"))] if physics else [])
                for r in t["rows"]]
        title = _title(key, t)
        if fmt == "md":
            lines = [f"### {title}", "", md_table(head, body)]
        elif fmt == "csv":
            lines = [f"# {title}", ",".join(head)] + [",".join(f'"{c}"' for c in row) for row in body]
        elif fmt == "tex":
            lines = [f"% {title}", "\\begin{tabular}{ll" + "r" * (len(head) - 2) + "}",
                     " & ".join(head).replace("%", "\\%").replace("_", "\\_") + " \\\\", "\\hline"]
            lines += [" & ".join(row).replace("%", "\\%").replace("_", "\\_") + " \\\\" for row in body]
            lines += ["\\end{tabular}"]
        else:
            raise WorkbenchError(f"unknown format {fmt!r} (md, csv, tex)")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def format_report(runs: Path, fmt: str = "md") -> str:
    """The tables, then (markdown) the paired comparisons and the scaling study where the index has them."""
    text = format_tables(collect_rows(runs), fmt)
    if fmt != "md":
        return text
    index = _load_index(runs)
    if index.get("comparisons"):
        text += ("\n### The paper's claims, paired on the held-out test set\n\n"
                 "Difference A - B in points with its 95% interval (Newcombe's method 10 for paired data) and "
                 "the exact McNemar p on the discordant demos (b: only A succeeds, c: only B).\n\n"
                 + format_comparisons(index["comparisons"]) + "\n")
    if index.get("scaling") and (runs / index["scaling"]).exists():
        from workbench.analysis.studies.scaling import format_scaling

        text += "\n" + format_scaling(json.loads((runs / index["scaling"]).read_text()))
    return text


TEST_SET_COLOURS = (PALETTE[1], PALETTE[0], PALETTE[2])      # the held-out set orange


def _is_reference(label: str) -> bool:
    """A floor or ceiling row (its label starts with FLOOR or CEILING, with a scene type after it)."""
    return label.startswith((FLOOR, CEILING))


def reference_levels(t: dict, prefix: str, col: str) -> dict[str, float]:
    """Test set (file split/scenes) -> the floor's or the ceiling's rate in % (`prefix`: FLOOR or CEILING) in one
    block, so each model row is drawn against the reference of its own scenes."""
    return {r["test_set"]: 100 * r["ours"][col]["rate"] for r in t["rows"]
            if r["label"].startswith(prefix) and r["ours"].get(col) and r["ours"][col].get("rate") is not None}


def _data_line(blocks: list[tuple[str, dict]]) -> str:
    """Which data each block's bars are, a line a block: its test set, the files and splits its rows were scored
    on, their n."""
    parts = []
    for _, t in blocks:
        rows = [r for r in t["rows"] if not _is_reference(r["label"])]
        files = ", ".join(dict.fromkeys(r["test_set"] for r in rows))
        ns = sorted({r["n"] for r in rows})
        n = f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}-{ns[-1]} a row"
        parts.append(f"ours, {t['test_set']}: {files}, {n}")
    return "\n".join(parts)


def _draw_levels(ax, x: np.ndarray, t: dict, labels: list[str], col: str, colour: str, legend: bool) -> bool:
    """The floor (dotted, the block's colour) and the ceiling (dashed, black) over each model's group of bars, at
    the level of that row's own test set; True if a ceiling was drawn."""
    rows = {r["label"]: r for r in t["rows"]}
    floors, ceilings = reference_levels(t, FLOOR, col), reference_levels(t, CEILING, col)
    drawn: set[str] = set()
    for i, lab in enumerate(labels):
        where = rows[lab]["test_set"] if lab in rows else None
        for kind, levels, style in (("floor", floors, dict(color=colour, ls=":", lw=1.4)),
                                    ("ceiling", ceilings, dict(color="k", ls="--", lw=1.1))):
            if where in levels:
                name = f"floor (per-task mean): {t['test_set']}" if kind == "floor" else "ceiling (labels, closed loop)"
                ax.hlines(levels[where], x[i] - 0.45, x[i] + 0.45, label=name if legend and kind not in drawn else None,
                          **style)
                drawn.add(kind)
    return "ceiling" in drawn


def _table_panel(ax, blocks: list[tuple[str, dict]], model_rows: list[dict], col: str, legend: bool) -> None:
    """One radius of one table: the paper's bar and ours on each test set per row, floors and the ceiling."""
    labels = [r["label"] for r in model_rows]
    x = np.arange(len(labels), dtype=float)
    width = 0.8 / (1 + len(blocks))
    paper = [100 * r["paper"][col] if r["paper"][col] is not None else np.nan for r in model_rows]
    ax.bar(x - 0.4 + width / 2, paper, width, label="paper (its 30 test demos)", color="#b0b0b0")
    ceiling = False
    for i, (_, t) in enumerate(blocks):
        rows = {r["label"]: r for r in t["rows"]}
        y, below, above = percent_bars([rows[lab]["ours"][col] if lab in rows else None for lab in labels])
        colour = TEST_SET_COLOURS[i % len(TEST_SET_COLOURS)]
        ax.bar(x - 0.4 + width * (i + 1.5), y, width, yerr=[below, above], capsize=2, color=colour,
               label=f"ours: {t['test_set']}")
        ceiling |= _draw_levels(ax, x, t, labels, col, colour, legend)
    if not ceiling:                  # no ceiling run in the index: the criterion's own ceiling, 100%
        ax.axhline(100, color="k", ls="--", lw=1.1, label="ceiling (100%)" if legend else None)
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
    ax.set_ylim(0, 110)
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel("% of test demos, 95% Wilson interval")
    ax.set_title(COLUMNS[col][0])
    ax.grid(axis="y", alpha=0.3)


def plot_tables(tables: dict, out_dir: Path) -> list[Path]:
    """One figure per table: the paper's bars beside ours on each test set, each row's floor and ceiling as lines
    over its bars, the legend below the panels (never on a bar), the title naming the table and its data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_table: dict[str, list[tuple[str, dict]]] = {}
    for key, t in tables.items():
        by_table.setdefault(key.split("/")[0], []).append((key, t))
    paths = []
    for table, blocks in by_table.items():
        first = blocks[0][1]
        cols = [c for c in first["columns"] if c != "rea_rate"]
        model_rows = [r for r in first["rows"] if not _is_reference(r["label"])]
        fig, axes = plt.subplots(1, len(cols), figsize=(5.8 * len(cols), 5.0), squeeze=False, layout="constrained")
        for j, (ax, col) in enumerate(zip(axes[0], cols)):
            _table_panel(ax, blocks, model_rows, col, legend=j == 0)
        entries = dict(zip(*reversed(axes[0][0].get_legend_handles_labels())))     # label -> handle, each once
        fig.legend(entries.values(), entries.keys(), loc="outside lower center", ncol=min(3, len(entries)), fontsize=7)
        fig.suptitle(f"{table.replace('_', ' ').title()}: {first['title']}\n{_data_line(blocks)}", fontsize=9)
        path = out_dir / f"{table}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
