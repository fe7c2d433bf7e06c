"""`workbench tables`: Tables I-III with our rates and 95% intervals beside the paper's numbers, and a
figure per table (grouped bars, ours against the paper, with error bars)."""
from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from analysis.evaluate import load_results
from workbench.errors import WorkbenchError

COLUMNS = {"pre_rate_4.5": ("Pre-rate(4.5)", "4.5"), "pre_rate_2.25": ("Pre-rate(2.25)", "2.25"),
           "rea_rate": ("Rea-rate", None)}


def paper_tables() -> dict:
    return json.loads((Path(str(resources.files("analysis"))) / "paper_tables.json").read_text())


def collect_rows(runs: Path) -> dict:
    """table -> list of {label, ours: {col: rate dict or None}, paper: {col: number or None}, n}."""
    index_path = runs / "reproduce.json"
    if not index_path.exists():
        raise WorkbenchError(f"{runs}: no reproduce.json (run `workbench reproduce --runs {runs}` first)")
    index = json.loads(index_path.read_text())
    paper = paper_tables()
    out = {}
    for table, rows in index["tables"].items():
        ptab = paper[table]
        out[table] = {"title": ptab["title"], "columns": ptab["columns"], "rows": []}
        for label, rel in rows.items():
            res = load_results(runs / rel)
            ours = {}
            for col in ptab["columns"]:
                name, radius = COLUMNS[col]
                ours[col] = res["overall"]["rea_rate"] if radius is None else res["overall"]["pre_rate"].get(radius)
            pvals = dict(zip(ptab["columns"], ptab["rows"].get(label, [None] * len(ptab["columns"]))))
            out[table]["rows"].append({"label": label, "n": res["overall"]["n"], "ours": ours, "paper": pvals})
    return out


def _cell(r: dict | None) -> str:
    return "-" if r is None or r.get("rate") is None else f"{r['rate']:.3f} [{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]"


def _paper(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def format_tables(tables: dict, fmt: str = "md") -> str:
    blocks = []
    for key, t in tables.items():
        cols = t["columns"]
        head = ["", "n"] + [f"{COLUMNS[c][0]} ours" for c in cols] + [f"{COLUMNS[c][0]} paper" for c in cols]
        body = [[r["label"], str(r["n"])] + [_cell(r["ours"][c]) for c in cols] + [_paper(r["paper"][c]) for c in cols]
                for r in t["rows"]]
        title = f"{key.replace('_', ' ').title()}: {t['title']}"
        if fmt == "md":
            lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            lines += ["| " + " | ".join(row) + " |" for row in body]
        elif fmt == "csv":
            lines = [f"# {title}", ",".join(head)] + [",".join(f'"{c}"' for c in row) for row in body]
        elif fmt == "tex":
            lines = [f"% {title}", "\\begin{tabular}{l" + "r" * (len(head) - 1) + "}", " & ".join(head) + " \\\\",
                     "\\hline"] + [" & ".join(row).replace("%", "\\%") + " \\\\" for row in body] + ["\\end{tabular}"]
        else:
            raise WorkbenchError(f"unknown format {fmt!r} (md, csv, tex)")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def plot_tables(tables: dict, out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    paths = []
    for key, t in tables.items():
        cols = [c for c in t["columns"] if c != "rea_rate"]
        labels = [r["label"] for r in t["rows"]]
        fig, axes = plt.subplots(1, len(cols), figsize=(5.5 * len(cols), 3.8), squeeze=False)
        for ax, col in zip(axes[0], cols):
            x = np.arange(len(labels))
            ours = [r["ours"][col]["rate"] if r["ours"][col] else np.nan for r in t["rows"]]
            err = np.clip(np.array([[o - r["ours"][col]["ci95"][0], r["ours"][col]["ci95"][1] - o]
                                    if r["ours"][col] else [0, 0] for o, r in zip(ours, t["rows"])]).T, 0, None)
            paper = [r["paper"][col] if r["paper"][col] is not None else np.nan for r in t["rows"]]
            ax.bar(x - 0.2, paper, 0.4, label="paper", color="#b0b0b0")
            ax.bar(x + 0.2, ours, 0.4, yerr=err, capsize=3, label="ours (95% Wilson)", color="#d9730d")
            ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
            ax.set_ylim(0, 1.05)
            ax.set_title(COLUMNS[col][0])
            ax.grid(axis="y", alpha=0.3)
        axes[0][0].legend(fontsize=8, loc="upper left")
        fig.suptitle(f"{key.replace('_', ' ').title()}: {t['title']}", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
