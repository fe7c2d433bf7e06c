"""The docs figures whose runs are not kept, redrawn from their numbers: docs/figures.json holds each one's counts
(k of n, read off docs/results.md; each block names its section and line), and the same plotting functions the
studies call draw them, so a change to a figure's code reaches the docs without rerunning hours of training.

    python -m workbench.analysis.report.docs_figures docs/figures.json docs/

The heatmaps need every demo's result, which these numbers do not hold: they are drawn from a results.json
(`workbench heatmap`).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from workbench.analysis.report.precision import plot_precision_seeds
from workbench.analysis.report.tables import TEST_SETS, paper_tables, plot_tables
from workbench.analysis.studies.bc import plot_bc_vs_msrnet
from workbench.analysis.studies.robustness import CLEAN, plot_drops
from workbench.analysis.studies.scaling import plot_scaling
from workbench.rates import rate_counts
from workbench.tasks import PAPER_RADIUS_KEYS


def tables_from(numbers: dict) -> dict:
    """`collect_rows`' shape (table/test set -> block) from figures.json's tables, with the paper's numbers."""
    paper = paper_tables()
    out = {}
    for key, block in numbers["tables"].items():
        table, test_set = key.split("/")
        cols = paper[table]["columns"]
        rows = []
        for r in block["rows"]:
            pvals = paper[table]["rows"].get(r.get("paper_row", r["label"]), [None] * len(cols))
            rows.append({"label": r["label"], "test_set": r["test_set"], "n": r["n"],
                         "ours": {c: rate_counts(r[c], r["n"]) if c in r else None for c in cols},
                         "paper": dict(zip(cols, pvals))})
        out[key] = {"title": paper[table]["title"], "columns": cols,
                    "test_set": TEST_SETS.get(test_set, test_set), "rows": rows}
    return out


def scaling_from(numbers: dict) -> dict:
    """plot_scaling's index from figures.json's scaling block."""
    s, n = numbers["scaling"], numbers["scaling"]["n"]
    rows = [{"demos_per_task": r["demos_per_task"],
             "pre_rate": {k: rate_counts(v, n) for k, v in r["pre_rate"].items()},
             "floor": {k: rate_counts(v, n) for k, v in r["floor"].items()}} for r in s["rows"]]
    return {"profile": s["profile"], "test_dataset": s["test_dataset"], "rows": rows}


def _robustness_rows(name: str, model: dict, sets: list[str], n: int) -> list[dict]:
    """One model's rows: its rate on each set, and on each perturbed one its drop (clean minus it: paired on the
    same demos, so exactly the difference of the counts) with the interval where the docs give one."""
    k, cis = model["pre_rate"], model.get("drop_ci95", {})
    rows = []
    for s in sets:
        row = {"model": name, "test_set": s, "n": n, "pre_rate": {r: rate_counts(v, n) for r, v in k[s].items()}}
        if s != CLEAN:
            row["drop"] = {r: {"diff": (k[CLEAN][r] - v) / n, "ci95": cis.get(s, {}).get(r)}
                           for r, v in k[s].items() if r in k[CLEAN]}
        rows.append(row)
    return rows


def robustness_from(numbers: dict) -> dict:
    """plot_drops' index, every model of the robustness runs in one, from figures.json's robustness block."""
    b, n = numbers["robustness"], numbers["robustness"]["n"]
    rows = [row for name, model in b["models"].items() for row in _robustness_rows(name, model, b["test_sets"], n)]
    return {"profile": b["profile"], "radii": list(PAPER_RADIUS_KEYS), "rows": rows,
            "floor": {r: rate_counts(v, n) for r, v in b["floor"].items()}}


def bc_from(numbers: dict) -> dict:
    """plot_bc_vs_msrnet's index from figures.json's bc block."""
    b = numbers["bc"]
    rows = [{"policy": r["policy"], "scene": r["scene"], "demos_per_task": r["demos_per_task"],
             "success": rate_counts(r["success"], b["n"])} for r in b["rows"]]
    return {"profile": b["profile"], "scenes": b["scenes"], "counts": b["counts"], "rows": rows}


def build(numbers_path: Path, out_dir: Path) -> list[Path]:
    """Every figure figures.json has numbers for, into out_dir under the names the docs link."""
    numbers = json.loads(Path(numbers_path).read_text())
    out_dir = Path(out_dir)
    paths = plot_tables(tables_from(numbers), out_dir)
    paths.append(plot_scaling(scaling_from(numbers), out_dir / "scaling.png"))
    rb = numbers["robustness"]
    paths.append(plot_drops(robustness_from(numbers), out_dir / "robustness.png", data=rb["data"], note=rb.get("note")))
    paths.append(plot_bc_vs_msrnet(bc_from(numbers), out_dir / "bc_vs_msrnet.png", data=numbers["bc"]["data"]))
    pr = numbers["precision"]
    paths.append(plot_precision_seeds([tuple(r) for r in pr["rows"]], out_dir / "precision_seeds.png", data=pr["data"]))
    return paths


def main(argv: list[str]) -> int:
    numbers = Path(argv[0]) if argv else Path("docs/figures.json")
    out_dir = Path(argv[1]) if len(argv) > 1 else Path("docs")
    for p in build(numbers, out_dir):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
