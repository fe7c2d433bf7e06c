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

from workbench.analysis.eval.results import load_results
from workbench.analysis.report.markdown import md_table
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


def plot_tables(tables: dict, out_dir: Path) -> list[Path]:
    """One figure per table: the paper's bars beside ours on each test set, floor and ceiling as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    by_table: dict[str, list[tuple[str, dict]]] = {}
    for key, t in tables.items():
        by_table.setdefault(key.split("/")[0], []).append((key, t))
    paths = []
    colours = ["#d9730d", "#2c6fbb", "#4a9d5b"]
    for table, blocks in by_table.items():
        first = blocks[0][1]
        cols = [c for c in first["columns"] if c != "rea_rate"]
        model_rows = [r for r in first["rows"] if r["label"] not in (FLOOR, CEILING)
                      and not r["label"].startswith((FLOOR, CEILING))]
        labels = [r["label"] for r in model_rows]
        fig, axes = plt.subplots(1, len(cols), figsize=(5.8 * len(cols), 4.0), squeeze=False)
        width = 0.8 / (1 + len(blocks))
        for ax, col in zip(axes[0], cols):
            x = np.arange(len(labels))
            paper = [100 * r["paper"][col] if r["paper"][col] is not None else np.nan for r in model_rows]
            ax.bar(x - 0.4 + width / 2, paper, width, label="paper", color="#b0b0b0")
            for i, (key, t) in enumerate(blocks):
                rows = {r["label"]: r for r in t["rows"]}
                vals = [rows[lab]["ours"][col] for lab in labels]
                y = np.array([100 * v["rate"] if v and v["rate"] is not None else np.nan for v in vals])
                err = np.array([[100 * (v["rate"] - v["ci95"][0]), 100 * (v["ci95"][1] - v["rate"])]
                                if v and v["rate"] is not None else [0, 0] for v in vals]).T
                ax.bar(x - 0.4 + width * (i + 1.5), y, width, yerr=np.clip(err, 0, None), capsize=2,
                       color=colours[i % 3], label=f"ours: {t['test_set']}")
                floor = [r for r in t["rows"] if r["label"].startswith(FLOOR)]
                if len(floor) == 1 and floor[0]["ours"][col]:          # one scene type: one floor line
                    ax.axhline(100 * floor[0]["ours"][col]["rate"], color=colours[i % 3], ls=":", lw=1,
                               label=f"floor: {t['test_set']}" if col == cols[0] else None)
            ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
            ax.set_ylim(0, 105)
            ax.set_ylabel("%")
            ax.set_title(COLUMNS[col][0])
            ax.grid(axis="y", alpha=0.3)
        axes[0][0].legend(fontsize=6, loc="upper left")
        fig.suptitle(f"{table.replace('_', ' ').title()}: {first['title']} (95% Wilson intervals)", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"{table}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
