"""Held-out means held out: demos seen in training are refused or labelled, never scored as held-out in
silence; outputs and checkpoints are checked before the work; bad results, images and outputs are one line."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from tests.helpers import copy_run, one_line_error, one_line_here, run_cli
from workbench.analysis.eval.evaluate import check_finite_predictions, evaluate, require_held_out, seen_flags
from workbench.analysis.eval.results import write_results
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import mask_names
from workbench.train.data import Sample

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

UNWRITABLE = Path("/proc")         # Linux: no file can be made there, not even by root (os.access says it can)


@pytest.fixture(scope="module")
def run(smoke_run, tmp_path_factory) -> Path:
    """A smoke model trained on `train_dataset` (collected with --seed 11)."""
    return copy_run(smoke_run, tmp_path_factory.mktemp("r2") / "run")


@pytest.fixture(scope="module")
def ck(run) -> Path:
    return run / "best.pt"


@pytest.fixture(scope="module")
def results(ck, tmp_path_factory) -> Path:
    """A good results.json of `ck` on its test split."""
    folder = tmp_path_factory.mktemp("r2ev") / "ev"
    return write_results(evaluate(ck), folder)[0]


def edited_checkpoint(ck: Path, out: Path, edit) -> Path:
    """`ck` loaded, changed by `edit(ck_dict)` in place, saved to `out`."""
    d = torch.load(ck, weights_only=True)
    edit(d)
    torch.save(d, out)
    return out


def cli_error(*args: str) -> str:
    """The one line a bad input gives at the CLI (exit 2, no traceback), run in this interpreter (the CLI's own
    process is the first test's and test_cli_fuzz's: here the refusal is what is tested, not the start-up)."""
    return one_line_here(*args)


def split_names(path: Path, *splits: str) -> set[str]:
    with h5py.File(path, "r") as f:
        return {n for s in splits for n in mask_names(f, s)}


# --- seen in training -----------------------------------------------------------------------------------------------

def test_the_checkpoint_records_what_it_saw(ck, train_dataset):
    """The record evaluation relies on (the training side's): every train and valid demo, no test demo."""
    seen = torch.load(ck, weights_only=True)["seen"]
    res = evaluate(ck, train_dataset, "all", allow_seen=True)
    flagged = {s["demo"] for s in res["samples"] if s["seen"]}
    assert flagged == split_names(train_dataset, "train", "valid")
    assert res["seen_in_training"] == len(flagged) == len(seen["digests"])


def test_the_whole_training_file_is_refused_in_one_line_and_nothing_is_written(ck, train_dataset, tmp_path):
    n_seen, n_all = len(split_names(train_dataset, "train", "valid")), len(split_names(train_dataset, "train", "valid", "test"))
    line = one_line_error(run_cli("evaluate", "--checkpoint", str(ck), "--split", "all", "--out", str(tmp_path / "ev")))
    assert f"{n_seen} of {n_all} demos" in line and "seen in training" in line and "own training file" in line
    assert "--split test" in line and "--seed" in line and "--allow-seen" in line
    assert not (tmp_path / "ev").exists()


def test_a_held_out_file_collected_with_the_training_seed_is_caught(ck, train_dataset, tmp_path):
    """The same seed at another resolution: no digest matches, every scene does (its seed, task and scene)."""
    same = tmp_path / "same_seed.hdf5"
    run_cli("collect", "--simple", "4", "--complex", "3", "--seed", "11", "--workers", "2", "--out", str(same),
            "--resolution", "64x48", "--quiet", check=True)
    line = cli_error("evaluate", "--checkpoint", str(ck), "--dataset", str(same), "--split", "all",
                     "--out", str(tmp_path / "ev"))
    n_seen = len(split_names(train_dataset, "train", "valid"))
    assert f"{n_seen} of 21 demos" in line and "collected with the training data's --seed 11" in line
    # and a byte-identical copy under another name (digests match) is caught as well
    copy = tmp_path / "copy.hdf5"
    shutil.copy(train_dataset, copy)
    with pytest.raises(WorkbenchError, match="seen in training"):
        evaluate(ck, copy, "all")


def test_seen_is_told_by_digest_or_by_key_and_never_by_an_empty_one():
    ck = {"seen": {"fingerprint": "f", "seed": 1, "digests": ["d1", ""], "keys": ["", "7/pour/simple"]}}

    def sample(digest: str, key: str) -> Sample:
        return Sample("demo_0", "pour", "simple", (0.3, 0.0, 0.1), 0.1, 0, digest, key)

    flags = seen_flags(ck, [sample("d1", "9/pour/simple"), sample("d9", "7/pour/simple"), sample("", ""),
                            sample("d9", "8/pour/simple")])
    assert flags == [True, True, False, False]
    assert seen_flags({}, [sample("d1", "")]) is None                 # a checkpoint from before the record


def test_allow_seen_scores_them_labelled_in_results_and_table(ck, train_dataset, tmp_path):
    proc = run_cli("evaluate", "--checkpoint", str(ck), "--split", "all", "--allow-seen", "--out", str(tmp_path / "ev"),
                   check=True)
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    seen = split_names(train_dataset, "train", "valid")
    assert res["seen_in_training"] == len(seen) and res["overall"]["n"] == 21
    assert {s["demo"] for s in res["samples"] if s["seen"] is True} == seen
    assert all(s["seen"] is False for s in res["samples"] if s["demo"] not in seen)
    assert f"{len(seen)} of 21 demos seen in training" in proc.stdout
    header = (tmp_path / "ev" / "samples.csv").read_text().splitlines()[0]
    assert header.endswith(",seen_in_training")


def test_the_test_split_and_a_held_out_file_are_unaffected(ck, train_dataset, small_dataset):
    res = evaluate(ck)                                                         # --split test of the training file
    assert res["seen_in_training"] == 0 and "notes" not in res
    assert {s["demo"] for s in res["samples"]} == split_names(train_dataset, "test")
    held = evaluate(ck, small_dataset, "all")                                  # collected with --seed 7
    assert held["seen_in_training"] == 0 and held["overall"]["n"] == 12


def test_the_valid_split_is_labelled_not_refused(ck, train_dataset):
    """Asked for by name, the valid split is what the model was selected on: scored, and said so."""
    res = evaluate(ck, split="valid")
    assert res["seen_in_training"] == res["overall"]["n"] == len(split_names(train_dataset, "valid"))


def test_an_old_checkpoint_is_evaluated_as_before_with_a_note(ck, tmp_path):
    old = edited_checkpoint(ck, tmp_path / "old.pt", lambda d: d.pop("seen"))
    proc = run_cli("evaluate", "--checkpoint", str(old), "--out", str(tmp_path / "ev"), check=True)
    assert "note: this checkpoint predates the record of its training demos" in proc.stdout
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    assert res["seen_in_training"] is None and not any("seen" in s for s in res["samples"])
    new = evaluate(ck)
    assert [s["pred_joints"] for s in res["samples"]] == [s["pred_joints"] for s in new["samples"]]


# --- outputs, checked before the work -------------------------------------------------------------------------------

@pytest.mark.parametrize("where", ["file", "under_file", "unwritable", "results_is_folder"])
def test_a_bad_out_is_refused_before_any_prediction(ck, tmp_path, monkeypatch, where):
    (tmp_path / "f").write_text("keep me")
    out = {"file": tmp_path / "f", "under_file": tmp_path / "f" / "ev", "unwritable": UNWRITABLE / "ev",
           "results_is_folder": tmp_path / "ev"}[where]
    if where == "results_is_folder":
        (out / "results.json").mkdir(parents=True)

    def no_work(*a, **k):
        raise AssertionError("the evaluation began before its output was checked")

    monkeypatch.setattr("workbench.analysis.eval.evaluate.predict", no_work)
    with pytest.raises(WorkbenchError) as e:
        evaluate(ck, closed_loop=True, out=out)
    assert str(out) in str(e.value) and "\n" not in str(e.value)
    assert (tmp_path / "f").read_text() == "keep me"


def test_a_bad_out_is_one_line_at_the_cli(ck, results, tmp_path):
    before = results.read_bytes()
    assert "not a folder" in cli_error("evaluate", "--checkpoint", str(ck), "--out", str(results))
    assert "cannot write" in cli_error("evaluate", "--checkpoint", str(ck), "--closed-loop", "--out", str(UNWRITABLE / "ev"))
    (tmp_path / "ev").mkdir()
    (tmp_path / "ev" / "floor").write_text("")
    assert "floor" in cli_error("evaluate", "--checkpoint", str(ck), "--floor", "--out", str(tmp_path / "ev"))
    assert not (tmp_path / "ev" / "results.json").exists() and results.read_bytes() == before


def test_heatmap_and_show_on_an_unwritable_out(results, train_dataset, tmp_path):
    assert str(UNWRITABLE) in cli_error("heatmap", "--results", str(results), "--out", str(UNWRITABLE / "h.png"))
    assert str(UNWRITABLE) in cli_error("show", str(train_dataset), "--out", str(UNWRITABLE / "s.png"))
    sheet = tmp_path / "s.png"
    assert str(UNWRITABLE) in cli_error("show", str(train_dataset), "--out", str(sheet), "--gif", str(UNWRITABLE / "g.gif"))
    assert sheet.stat().st_size > 1000                                         # what was written before is kept


# --- checkpoints ----------------------------------------------------------------------------------------------------

def _poison(value: float):
    def edit(d):
        name = next(k for k, v in d["model"].items() if v.is_floating_point())
        d["model"] = dict(d["model"], **{name: torch.full_like(d["model"][name], value)})
    return edit


def test_a_checkpoint_with_non_finite_weights_is_one_line(ck, tmp_path):
    bad = edited_checkpoint(ck, tmp_path / "nan.pt", _poison(float("nan")))
    line = cli_error("evaluate", "--checkpoint", str(bad), "--out", str(tmp_path / "ev"))
    assert "NaN or infinity" in line and "feature_branch" in line
    assert not (tmp_path / "ev").exists()
    with pytest.raises(WorkbenchError, match="NaN or infinity"):
        evaluate(edited_checkpoint(ck, tmp_path / "inf.pt", _poison(float("inf"))))


def test_non_finite_predictions_are_one_line():
    samples = [Sample(f"demo_{i}", "pour", "simple", (0.3, 0.0, 0.1), 0.1) for i in range(3)]
    q = np.zeros((3, 6))
    check_finite_predictions(q, samples, Path("ck.pt"))
    q[1, 2] = np.inf
    with pytest.raises(WorkbenchError, match="1 of 3 demos .first demo_1"):
        check_finite_predictions(q, samples, Path("ck.pt"))


def _input_size(size, profile_too: bool = False):
    def edit(d):
        d["config"] = dict(d["config"], model=dict(d["config"]["model"], input_size=size))
        if profile_too:
            d["config"]["profile"] = dict(d["config"]["profile"], input_size=size)
    return edit


@pytest.mark.parametrize("size, profile_too, words", [
    ([64, 48], False, "its profile 'smoke' trained at"),       # runs, but on frames the model never saw
    ([96], False, "width and height"),
    (7, False, "width and height"),
    ([0, 80], False, "width and height"),
    ([100000, 100000], False, "width and height"),
    ([32, 32], True, "cannot take"),                           # the backbone's stem needs more than 32 pixels
])
def test_an_edited_input_size_is_one_line(ck, tmp_path, size, profile_too, words):
    bad = edited_checkpoint(ck, tmp_path / "bad.pt", _input_size(size, profile_too))
    with pytest.raises(WorkbenchError, match=words) as e:
        evaluate(bad)
    assert "\n" not in str(e.value)


def test_an_edited_input_size_is_one_line_at_the_cli(ck, tmp_path):
    bad = edited_checkpoint(ck, tmp_path / "bad.pt", _input_size([64, 48]))
    assert "input_size [64, 48]" in cli_error("evaluate", "--checkpoint", str(bad), "--out", str(tmp_path / "ev"))


# --- results files --------------------------------------------------------------------------------------------------

def _edited_results(results: Path, out: Path, edit) -> Path:
    d = json.loads(results.read_text())
    edit(d)
    out.write_text(json.dumps(d))          # json writes NaN and Infinity, as a hand edit could
    return out


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(version=2), "version 2"),
    (lambda d: d["samples"][0].update(target_xyz=[float("nan")] * 3), "samples[0].target_xyz"),
    (lambda d: d["samples"][1].update(pred_tcp_xyz=[0.1, float("inf"), 0.0]), "samples[1].pred_tcp_xyz"),
    (lambda d: d["samples"][0].update(target_xyz=[0.1, 0.2]), "three finite numbers"),
    (lambda d: d["samples"][0].update(distance_xy=float("nan")), "distance_xy"),
    (lambda d: d["samples"][0].update(success={"4.5": True}), "success"),
    (lambda d: d.update(radii_cm=["4.5"]), "radii_cm"),
    (lambda d: d.update(samples=[]), "no samples"),
])
def test_heatmap_on_a_bad_results_file_is_one_line(results, tmp_path, edit, words):
    from workbench.analysis.report.heatmap import heatmap

    bad = _edited_results(results, tmp_path / "bad.json", edit)
    with pytest.raises(WorkbenchError) as e:
        heatmap(bad, tmp_path / "h.png")
    assert words in str(e.value) and "\n" not in str(e.value)
    assert not (tmp_path / "h.png").exists()


def test_heatmap_on_nan_positions_is_one_line_at_the_cli(results, tmp_path):
    bad = _edited_results(results, tmp_path / "bad.json", lambda d: d["samples"][2].update(target_xyz=[float("nan")] * 3))
    assert "samples[2].target_xyz" in cli_error("heatmap", "--results", str(bad), "--out", str(tmp_path / "h.png"))
    empty = _edited_results(results, tmp_path / "empty.json", lambda d: d.update(samples=[]))
    assert "no samples" in cli_error("heatmap", "--results", str(empty), "--out", str(tmp_path / "h.png"))
    assert not (tmp_path / "h.png").exists()


def test_compare_names_the_version_too(results, tmp_path):
    bad = _edited_results(results, tmp_path / "v2.json", lambda d: d.update(version=2))
    line = cli_error("compare", str(results), str(bad))
    assert "version 2" in line and "reads version 1" in line


def test_a_good_results_file_still_draws(results, tmp_path):
    run_cli("heatmap", "--results", str(results), "--out", str(tmp_path / "h.png"), check=True)
    assert (tmp_path / "h.png").stat().st_size > 10_000


# --- show on images that are not 8-bit RGB --------------------------------------------------------------------------

@pytest.mark.parametrize("kind, convert", [          # the shared datasets' frames are 96x72 (tests.helpers.SMALL)
    ("float32", lambda a: a.astype(np.float32)),
    ("72, 96, 1)", lambda a: a[..., :1]),
    ("72, 96)", lambda a: a[..., 0]),
])
def test_show_on_images_that_are_not_rgb8_is_one_line(train_dataset, tmp_path, kind, convert):
    bad = tmp_path / "bad.hdf5"
    shutil.copy(train_dataset, bad)
    with h5py.File(bad, "a") as f:
        for name in f["data"]:
            obs = f["data"][name]["obs"]
            frames = obs["agentview_image"][()]
            del obs["agentview_image"]
            obs["agentview_image"] = convert(frames)
    from workbench.recorders.sheet import contact_sheet, demo_gif

    for draw, out in ((contact_sheet, tmp_path / "s.png"), (demo_gif, tmp_path / "g.gif")):
        with pytest.raises(WorkbenchError) as e:
            draw(bad, out)
        assert kind in str(e.value) and "8-bit RGB" in str(e.value) and "demo_0" in str(e.value)
        assert "\n" not in str(e.value) and not out.exists()
    if kind == "float32":                                                     # and once through the CLI
        assert "8-bit RGB" in cli_error("show", str(bad), "--out", str(tmp_path / "s.png"))


def test_show_still_draws_a_good_file(train_dataset, tmp_path):
    run_cli("show", str(train_dataset), "--out", str(tmp_path / "s.png"), "--gif", str(tmp_path / "g.gif"), check=True)
    assert (tmp_path / "s.png").stat().st_size > 1000 and (tmp_path / "g.gif").stat().st_size > 1000


def test_a_study_refuses_a_held_out_set_that_is_not_before_any_training(train_dataset, small_dataset, tmp_path):
    """reproduce, scaling and the views study check their held-out set first: the training file itself, or a file
    collected with its --seed, is refused in one line before a model is trained."""
    same_seed = tmp_path / "same_seed.hdf5"
    run_cli("collect", "--simple", "1", "--complex", "0", "--seed", "11", "--workers", "1", "--out", str(same_seed),
            "--resolution", "64x48", "--quiet", check=True)
    for test_set, words in ((train_dataset, "is the training collection itself"), (same_seed, "--seed 11")):
        for study in (("reproduce", "--profile", "smoke"), ("reproduce", "--study", "views", "--profile", "smoke"),
                      ("scaling", "--counts", "2", "--profile", "smoke")):
            runs = tmp_path / f"runs_{study[-1]}_{len(study)}_{test_set.stem}"
            line = cli_error(*study, "--dataset", str(train_dataset), "--test-dataset", str(test_set),
                             "--runs", str(runs))
            assert words in line, (study, line)
            assert not any(runs.rglob("*.pt")), study
    require_held_out(train_dataset, small_dataset)           # another --seed: a held-out set
