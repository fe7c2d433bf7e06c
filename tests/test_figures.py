"""The figures: each drawn from a small made-up fixture, in-process (Agg), and read back as matplotlib objects: its
panels, a title that names the model and the data, a legend on no bar, the table's ceiling, the heatmaps' counts
readable (above the markers, clear of the targets, inside their cells), the labels placed clear of the lines."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.transforms import Bbox  # noqa: E402

from workbench.analysis.eval.proxy import cmd_proxy, plot_proxy_kappa, proxy_report  # noqa: E402
from workbench.analysis.eval.results import load_results  # noqa: E402
from workbench.analysis.report.docs_figures import bc_from, robustness_from, scaling_from, tables_from  # noqa: E402
from workbench.analysis.report.heatmap import (  # noqa: E402
    COUNT_GID,
    ZOOM_MARGIN,
    cell_edges,
    data_name,
    heatmap,
    heatmap_panels,
    model_name,
)
from workbench.analysis.report.precision import plot_precision_seeds  # noqa: E402
from workbench.analysis.report.tables import CEILING, FLOOR, plot_tables  # noqa: E402
from workbench.analysis.stats.seeds import pooled  # noqa: E402
from workbench.analysis.studies import bc  # noqa: E402
from workbench.analysis.studies.bc import POLICIES, BCStudy, plot_bc_vs_msrnet, plot_failures, summarise  # noqa: E402
from workbench.analysis.studies.robustness import (  # noqa: E402
    MODEL_COLOURS,
    TEST_SETS,
    model_label,
    plot_drops,
)
from workbench.analysis.studies.scaling import free_y, plot_scaling  # noqa: E402
from workbench.analysis.studies.study import StudyRun  # noqa: E402
from workbench.rates import rate, rate_counts  # noqa: E402

RADII = ("4.5", "2.25")
TASKS = ("pour", "take_spoon", "stir")


@pytest.fixture
def figures(monkeypatch) -> list:
    """Every figure a plotting function closes, kept open to be read (closed at the end of the test); saved at a low
    resolution, for speed (the layout, in inches, and every check are the same at any dpi)."""
    kept: list = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    save = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, fname, **kw: save(self, fname, **(kw | {"dpi": 30})))
    yield kept
    monkeypatch.undo()
    plt.close("all")


def panels(fig) -> list:
    """The figure's plotting axes (not its colorbars')."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def renderer(fig):
    """A renderer to measure the figure with: saving it laid it out (its panels' places are figure fractions, the
    same at any dpi), so nothing is drawn again."""
    for ax in fig.axes:
        ax.apply_aspect()
    return fig.canvas.get_renderer()


def overlaps(a: Bbox, b: Bbox) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def assert_legend_clear(fig) -> None:
    """The figure's legends lie outside every panel's data area: no legend covers a bar or a point."""
    r = renderer(fig)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert legends
    for leg in legends:
        box = leg.get_window_extent(r)
        for ax in panels(fig):
            assert not overlaps(box, ax.get_window_extent(r)), (leg, ax.get_title())


# --- Tables I-III ---------------------------------------------------------------------------------------------------

def table_block(test_set: str, file: str, shift: int, ceiling: bool = True) -> dict:

    cols = ["pre_rate_4.5", "pre_rate_2.25", "rea_rate"]
    rows = [{"label": label, "test_set": file, "n": 30, "paper": dict(zip(cols, paper)),
             "ours": {"pre_rate_4.5": rate_counts(k45 - shift, 30), "pre_rate_2.25": rate_counts(k225, 30),
                      "rea_rate": rate_counts(30, 30)}}
            for label, paper, k45, k225 in (("MSRnet without SSP", [0.767, 0.567, 1.0], 30, 20),
                                            ("MSRnet", [0.833, 0.70, 1.0], 29, 22))]
    refs = [(FLOOR, 3, 1)] + ([(CEILING, 30, 30)] if ceiling else [])
    rows += [{"label": label, "test_set": file, "n": 30, "paper": dict.fromkeys(cols),
              "ours": {"pre_rate_4.5": rate_counts(a, 30), "pre_rate_2.25": rate_counts(b, 30), "rea_rate": None}}
             for label, a, b in refs]
    return {"title": "Multi-task and task-specific model", "columns": cols, "test_set": test_set, "rows": rows}


def hline_levels(ax) -> list[float]:
    """The y of every horizontal line drawn in an axes: hlines' segments and axhlines."""
    ys = [float(seg[0][1]) for c in ax.collections for seg in c.get_segments()
          if len(seg) == 2 and seg[0][1] == seg[1][1]] if ax.collections else []
    return ys + [float(line.get_ydata()[0]) for line in ax.lines if len(set(line.get_ydata())) == 1]


def test_a_table_figure_names_its_table_and_data_draws_the_ceiling_and_keeps_the_legend_off_the_bars(tmp_path, figures):

    tables = {"table_1/heldout": table_block("held-out test set", "test.hdf5 all/simple", 0),
              "table_1/cm": table_block("the collection's own test split", "cm.hdf5 test/simple", 1)}
    [path] = plot_tables(tables, tmp_path)
    assert path == tmp_path / "table_1.png" and path.stat().st_size > 2_000
    fig = figures[-1]
    assert len(panels(fig)) == 2                                   # Pre-rate(4.5), Pre-rate(2.25): no Rea-rate panel
    title = fig._suptitle.get_text()
    assert "Table 1" in title and "test.hdf5 all/simple" in title and "cm.hdf5 test/simple" in title
    for ax in panels(fig):
        levels = hline_levels(ax)
        assert 100.0 in levels                                     # the ceiling
        assert any(0 < y < 15 for y in levels)                     # and the floor, kept
        assert ax.get_ylim()[1] > 100                              # the ceiling line is inside the frame
    assert {"ceiling (labels, closed loop)", "paper (its 30 test demos)"} <= {t.get_text() for t in fig.legends[0].texts}
    assert_legend_clear(fig)


def test_a_table_without_a_ceiling_run_still_draws_100_percent(tmp_path, figures):

    plot_tables({"table_1/heldout": table_block("held-out test set", "test.hdf5 all/simple", 0, ceiling=False)},
                tmp_path)
    assert all(100.0 in hline_levels(ax) for ax in panels(figures[-1]))


# --- heatmaps -------------------------------------------------------------------------------------------------------

def centre_targets(cells: int = 5, per_cell: int = 2) -> list[list[float]]:
    """Targets at the centre of the grid's first few cells, so a count in the cell's corner is clear of them."""
    xe, ye = cell_edges(cells)
    return [[(xe[i] + xe[i + 1]) / 2, (ye[j] + ye[j + 1]) / 2, 0.08]
            for i in range(2) for j in range(3) for _ in range(per_cell)]


def results_file(tmp_path: Path, name: str = "results.json", closed_loop: bool = False) -> Path:
    """A small, valid results.json: 12 samples at cell centres, misses by 3 cm on every third."""
    samples = []
    for i, t in enumerate(centre_targets()):
        miss = i % 3 == 0
        pred = [t[0] + (0.03 if miss else 0.01), t[1], 0.15]
        s = {"demo": f"demo_{i}", "task": TASKS[i % 3], "scene": "simple", "target_xyz": t, "pred_tcp_xyz": pred,
             "distance_xy": 0.03 if miss else 0.01, "success": {"4.5": True, "2.25": not miss}, "height_ref": 0.08,
             "pred_task": TASKS[i % 3]}
        if closed_loop:
            s["closed_loop"] = {"outcome": {"success": not miss}}
        samples.append(s)
    overall = {"n": len(samples), "pre_rate": {r: rate([s["success"][r] for s in samples]) for r in RADII},
               "rea_rate": rate([True] * len(samples))}
    res = {"format": "workbench-results", "version": 1, "checkpoint": "runs/cpu300/best.pt",
           "dataset": "data/test-cpu.hdf5", "split": "all", "scenes": "simple", "radii_cm": [4.5, 2.25],
           "model": {"variant": "msrnet", "backbone": "inception_v3", "cameras": ["agentview"], "depth": False},
           "cameras": [{"name": "agentview", "eye": [0.52, -0.3, 0.48], "target": [0.1, 0.04, 0.06]}],
           "samples": samples, "overall": overall, "per_task": {}}
    path = tmp_path / name
    path.write_text(json.dumps(res))
    return path


def assert_counts_readable(fig, cells: int = 5) -> None:
    """Count texts exist, lie above the markers on an opaque box, fit their cells, overlap no other count and no
    target marker (the fixture's targets stand at the cells' centres)."""
    r = renderer(fig)
    xe, ye = cell_edges(cells)
    for ax in panels(fig):
        counts = [t for t in ax.texts if t.get_gid() == COUNT_GID]
        assert counts, ax.get_title()
        boxes = [t.get_window_extent(r) for t in counts]
        (x0, y0), (x1, y1) = ax.transData.transform([(ye[0], xe[0]), (ye[1], xe[1])])
        for t, box in zip(counts, boxes):
            assert t.get_zorder() > max(c.get_zorder() for c in ax.collections[1:])      # above every marker
            assert t.get_bbox_patch().get_alpha() >= 0.85
            assert box.width <= abs(x1 - x0) and box.height <= abs(y1 - y0)
        assert not any(overlaps(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
        for c in ax.collections[1:]:                                   # the scatters (the first is the cells' mesh)
            for p in c.get_offset_transform().transform(c.get_offsets()):
                assert not any(b.contains(*p) for b in boxes), p


def test_the_heatmap_names_model_and_data_keeps_counts_clear_of_markers_and_draws_visible_arrows(tmp_path, figures):

    out = heatmap(results_file(tmp_path), tmp_path / "h.png", label="the cpu300 MSRnet", data="the held-out set")
    assert out.stat().st_size > 2_000
    fig = figures[-1]
    assert len(panels(fig)) == 2 and len(fig.axes) == 3                 # a panel a radius, one colorbar
    title = fig._suptitle.get_text()
    for words in ("the cpu300 MSRnet", "runs/cpu300", "msrnet / inception_v3", "the held-out set", "test-cpu",
                  "all split", "simple scenes", "n=12"):
        assert words in title, words
    assert_counts_readable(fig)
    for ax in panels(fig):
        arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None and a.get_text() == ""]
        errors = [a for a in arrows if a.arrow_patch.get_linewidth() >= 1.0 and a.arrowprops.get("shrinkA") == 0]
        assert len(errors) == 12                                      # one an error, drawn to its tip, not hairlines


def test_a_heatmap_without_words_of_its_own_still_names_the_model_and_the_data(tmp_path):
    res = load_results(results_file(tmp_path))
    assert model_name(res) == "runs/cpu300 (msrnet / inception_v3, agentview)"
    assert data_name(res) == "test-cpu (all split, simple scenes, n=12)"
    assert data_name(pooled([res, res])).endswith("n=12 x 2 runs)")


def test_the_panels_wrap_into_rows_and_their_counts_fit_their_cells(tmp_path, figures):

    res = json.loads(results_file(tmp_path).read_text())
    heatmap_panels([pooled([res, res])] * 4, [f"model {i}" for i in range(4)], tmp_path / "v.png", radii=("2.25",))
    fig = figures[-1]
    shown = panels(fig)
    assert len(shown) == 4                                              # 4 models on rows of 3
    assert [ax.get_subplotspec().rowspan.start for ax in shown] == [0, 0, 0, 1]
    assert "test-cpu (all split, simple scenes, n=12 x 2 runs)" in fig._suptitle.get_text()
    counts = [t for ax in shown for t in ax.texts if t.get_gid() == COUNT_GID]
    assert counts and all(t.get_text() in {"2/4", "4/4", "0/4"} for t in counts)
    assert [bool(ax.get_ylabel()) for ax in shown] == [True, False, False, True]       # the first column's only
    assert_counts_readable(fig)


# --- the BC study ---------------------------------------------------------------------------------------------------

def bc_info(successes: list[bool]) -> dict:
    targets = centre_targets(per_cell=1)
    eps = [{"demo": f"demo_{i}", "task": TASKS[i % 3], "success": ok, "steps": 10, "target_xyz": targets[i % 6]}
           for i, ok in enumerate(successes)]
    return {"per_episode": eps, "per_task": {t: {"successes": [e["success"] for e in eps if e["task"] == t]}
                                             for t in TASKS}, "overall": {"policy_steps_per_s": 50.0}}


def bc_rollouts() -> dict:

    out = {}
    for scene in ("simple", "complex"):
        out[(bc.CEILING, scene, None)] = bc_info([True] * 6)
        for n in (2, 4):
            out[("msrnet", scene, n)] = bc_info([True, False] * 3)
            out[("bc", scene, n)] = bc_info([True] * 5 + [False])
            out[("bc-told", scene, n)] = bc_info([True] * 4 + [False] * 2)
    return out


def test_the_bc_heatmaps_are_sized_to_their_grid_with_labels_on_the_outer_panels(tmp_path, figures):
    plot_failures(bc_rollouts(), ("complex",), 4, tmp_path / "bc.png", data="cxtest150.hdf5")
    fig = figures[-1]
    grid = panels(fig)
    assert len(grid) == 4 and "cxtest150.hdf5" in fig._suptitle.get_text()       # a panel a policy and the expert
    xe, ye = cell_edges(5)
    for k, ax in enumerate(grid):
        assert ax.get_xlim() == pytest.approx((ye[-1] + ZOOM_MARGIN, ye[0] - ZOOM_MARGIN))   # the cells fill it
        assert ax.get_ylim() == pytest.approx((xe[0] - ZOOM_MARGIN, xe[-1] + ZOOM_MARGIN))
        assert bool(ax.get_ylabel()) == (k == 0) and ax.get_xlabel()                 # y: the first column only
    r = renderer(fig)
    boxes = [ax.get_tightbbox(r) for ax in grid]                       # labels, ticks and titles included
    assert not any(overlaps(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    assert_counts_readable(fig)


def test_bc_against_msrnet_draws_every_policy_with_its_interval_by_demos_and_scene(tmp_path, figures):

    index = summarise(bc_rollouts(), ("simple", "complex"), (2, 4), {}, "smoke")
    out = plot_bc_vs_msrnet(index, tmp_path / "bc_vs_msrnet.png", data="test150.hdf5")
    assert out.stat().st_size > 2_000
    fig = figures[-1]
    assert [ax.get_title().split(" ")[0] for ax in panels(fig)] == ["simple", "complex"]
    title = fig._suptitle.get_text()
    assert "Behaviour cloning against MSRnet" in title and "smoke profile" in title and "test150.hdf5" in title
    for ax in panels(fig):
        bars = [c for c in ax.containers if c.has_yerr]
        assert len(bars) == len(POLICIES)
        assert 100.0 in hline_levels(ax)                               # the expert's ceiling
        assert ax.get_xlabel() and [t.get_text() for t in ax.get_xticklabels()] == ["2", "4"]
    assert panels(fig)[0].get_ylabel()
    assert_legend_clear(fig)


def test_the_bc_study_writes_both_figures(tmp_path, monkeypatch, figures):

    drawn = []                     # the heatmaps are tested above: here only that the study asks for them, and where
    monkeypatch.setattr(bc, "plot_failures", lambda rollouts, scenes, count, out, data="": drawn.append(data) or
                        (out.write_bytes(b"png" * 4000), out)[1])

    ctx = StudyRun(tmp_path, "smoke", 0, None, tmp_path / "cm.hdf5", tmp_path / "test150.hdf5")
    study = BCStudy(ctx, ("simple", "complex"), (2, 4))
    study.rollouts = bc_rollouts                                       # what the rollouts' files would hold
    index = study.report({})
    assert [Path(p).name for p in index["wrote"]] == ["bc_heatmaps.png", "bc_vs_msrnet.png"]
    assert all(Path(p).stat().st_size > 2_000 for p in index["wrote"]) and drawn == ["the held-out scenes of test150.hdf5"]


# --- scaling --------------------------------------------------------------------------------------------------------

def scaling_index() -> dict:
    rows = [{"demos_per_task": n, "pre_rate": {"4.5": rate_counts(a, 300), "2.25": rate_counts(b, 300)},
             "floor": {"4.5": rate_counts(32, 300), "2.25": rate_counts(6, 300)}}
            for n, a, b in ((100, 204, 83), (300, 276, 215), (1000, 298, 222))]
    return {"profile": "cpu", "test_dataset": "data/test.hdf5", "rows": rows}


def test_the_scaling_label_sits_clear_of_every_line_and_the_legend_of_the_data(tmp_path, figures):

    plot_scaling(scaling_index(), tmp_path / "s.png")
    fig = figures[-1]
    [ax] = panels(fig)
    assert "test.hdf5" in ax.get_title() and "n = 300" in ax.get_title() and "MSRnet" in ax.get_title()
    r = renderer(fig)
    [label] = [t for t in ax.texts if t.get_gid() == "paper-size"]
    box = label.get_window_extent(r)
    for line in ax.lines:                                              # floors, curves: sampled along their path
        xy = line.get_xydata()
        if len(xy) < 2:
            continue
        for (xa, ya), (xb, yb) in zip(xy[:-1], xy[1:]):
            for f in np.linspace(0, 1, 50):
                x = np.exp(np.log(xa) + f * (np.log(xb) - np.log(xa))) if xa > 0 and xb > 0 else xa
                p = ax.transData.transform((x, ya + f * (yb - ya)))
                assert not box.contains(*p), (line.get_label(), p)
    assert_legend_clear(fig)


def test_free_y_picks_the_widest_gap():

    assert free_y([(0, 15), (22, 33), (62, 73)], 0, 100) == pytest.approx(47.5)
    assert free_y([(0, 15), (22, 60), (62, 73)], 0, 100) == pytest.approx(86.5)
    assert free_y([(10, 30), (0, 12), (28, 100)], 0, 100) == pytest.approx(50)      # no gap at all: the middle
    assert free_y([], 0, 100) == 50


# --- robustness -----------------------------------------------------------------------------------------------------

def robustness_index(models: dict[str, tuple[int, int]]) -> dict:
    """Each model: (its clean k, its k on every perturbed set) of 30, at both radii."""

    rows = []
    for m, (clean, other) in models.items():
        for key in TEST_SETS:
            k = clean if key == "clean" else other
            row = {"model": m, "test_set": key, "n": 30, "pre_rate": {r: rate_counts(k, 30) for r in RADII}}
            if key != "clean":
                d = (clean - other) / 30
                row["drop"] = {r: {"diff": d, "ci95": [d - 0.1, d + 0.1]} for r in RADII}
            rows.append(row)
    return {"profile": "smoke", "radii": list(RADII), "rows": rows, "tests": {"clean": "runs/rb/test.hdf5"},
            "floor": {r: rate_counts(3, 30) for r in RADII}, "randomise": [["light", 1.0]]}


def merge_studies(studies: dict[str, dict]) -> dict:
    """Several robustness studies of the same test sets as one index for the figure: the first one's plain model
    and floor, and each study's randomised model under its own label (the `studies` key)."""
    first = next(iter(studies.values()))
    rows = [r for r in first["rows"] if r["model"] == "plain"]
    rows += [r | {"model": label} for label, index in studies.items() for r in index["rows"] if r["model"] == "randomised"]
    return first | {"rows": rows}


def test_the_robustness_figure_shows_both_radii_every_model_and_its_clean_level(tmp_path, figures):

    plain = robustness_index({"plain": (27, 12), "randomised": (5, 4)})
    every = robustness_index({"plain": (27, 12), "randomised": (4, 4)})
    index = merge_studies({"randomised: light": plain, "randomised: every factor": every})
    assert [m for m in dict.fromkeys(r["model"] for r in index["rows"])] == ["plain", "randomised: light",
                                                                            "randomised: every factor"]
    plot_drops(index, tmp_path / "r.png")
    fig = figures[-1]
    grid = panels(fig)
    assert len(grid) == 4                                              # (rates, drops) at 4.5 and at 2.25
    assert "4.5" in grid[0].get_ylabel() and "2.25" in grid[2].get_ylabel()
    assert "MSRnet (smoke profile)" in fig._suptitle.get_text() and "test.hdf5" in fig._suptitle.get_text()
    legend = {t.get_text() for t in fig.legends[0].texts}
    assert {"plain (trained clean)", "randomised: light", "randomised: every factor"} <= legend
    for left in (grid[0], grid[2]):
        dashed = {(round(line.get_ydata()[0], 1), line.get_color()) for line in left.lines
                  if line.get_linestyle() == "--" and len(line.get_ydata())}
        for k, colour in ((27, MODEL_COLOURS[0]), (5, MODEL_COLOURS[1]), (4, MODEL_COLOURS[2])):
            assert (round(100 * k / 30, 1), colour) in dashed          # each model's clean level, in its colour
        assert 10.0 in hline_levels(left)                              # the floor: the model at 4/30 sits on it
    assert_legend_clear(fig)


def test_the_study_labels_its_randomised_model_by_what_it_drew():

    assert model_label({"randomise": [["light", 1.0], ["table", 0.5]]}, "randomised") == "randomised: light, table=0.5"
    assert model_label({}, "randomised") == "randomised: every factor"


# --- the proxy ------------------------------------------------------------------------------------------------------

def test_the_kappa_figure_draws_a_line_a_task_and_the_proxy_command_writes_it(tmp_path, figures):

    results = results_file(tmp_path, closed_loop=True)
    rep = proxy_report(load_results(results), sweep_cm=(0.5, 1.0, 2.0, 2.25, 3.0, 4.5, 6.0))
    plot_proxy_kappa(rep, tmp_path / "k.png")
    fig = figures[-1]
    [ax] = panels(fig)
    curves = [line for line in ax.lines if len(line.get_xdata()) > 1 and line.get_label() in
              {lab for lab in ax.get_legend_handles_labels()[1]}]
    assert len(curves) == len(rep["per_task"]) == 3
    assert "runs/cpu300/best.pt" in ax.get_title() and "test-cpu.hdf5" in ax.get_title()
    assert ax.get_xlabel().startswith("radius") and "kappa" in ax.get_ylabel()
    assert_legend_clear(fig)
    cmd_proxy(argparse.Namespace(results=results, out=tmp_path / "proxy.md"))
    assert (tmp_path / "proxy.png").stat().st_size > 2_000 and (tmp_path / "proxy.json").exists()


# --- precision seeds ------------------------------------------------------------------------------------------------

def test_the_precision_figure_draws_each_seed_with_its_interval(tmp_path, figures):

    rows = [(label, p, s, k, 300) for label, base in (("Pre-rate(4.5)", 280), ("Pre-rate(2.25)", 220))
            for p in ("fp32", "bf16") for s, k in ((0, base), (1, base + 9))]
    out = plot_precision_seeds(rows, tmp_path / "p.png", data="cpu profile, test-cpu.hdf5")
    assert out.stat().st_size > 2_000
    fig = figures[-1]
    grid = panels(fig)
    assert [ax.get_title() for ax in grid] == ["Pre-rate(4.5)", "Pre-rate(2.25)"]
    assert "fp32 against bf16" in fig._suptitle.get_text() and "test-cpu.hdf5" in fig._suptitle.get_text()
    for ax in grid:
        assert len([c for c in ax.containers if c.has_yerr]) == 4       # 2 precisions x 2 seeds
        assert [t.get_text() for t in ax.get_xticklabels()] == ["fp32", "bf16"]


# --- the docs' numbers ----------------------------------------------------------------------------------------------

def test_the_docs_numbers_give_the_rates_docs_results_prints():

    numbers = json.loads((Path(__file__).parents[1] / "docs" / "figures.json").read_text())
    tables = tables_from(numbers)
    msrnet = next(r for r in tables["table_1/heldout"]["rows"] if r["label"] == "MSRnet")
    assert round(100 * msrnet["ours"]["pre_rate_4.5"]["rate"], 1) == 92.0 and msrnet["paper"]["pre_rate_4.5"] == 0.833
    vgg = tables["table_3/heldout"]["rows"][0]
    assert vgg["label"].startswith("Vgg16") and vgg["paper"]["pre_rate_4.5"] == 0.533
    assert [round(100 * r["pre_rate"]["4.5"]["rate"], 1) for r in scaling_from(numbers)["rows"]] == [68.0, 92.0, 99.3]
    rb = robustness_from(numbers)
    plain_light = next(r for r in rb["rows"] if r["model"] == "plain" and r["test_set"] == "light")
    assert round(100 * plain_light["drop"]["4.5"]["diff"], 1) == 26.3 and plain_light["drop"]["4.5"]["ci95"]
    bc = next(r for r in bc_from(numbers)["rows"] if r["policy"] == "bc" and r["scene"] == "complex"
              and r["demos_per_task"] == 100)
    assert round(100 * bc["success"]["rate"], 1) == 64.7
