"""`workbench scaling`: one MSRnet per size, trained on the first N slots, scored on one held-out set."""
from __future__ import annotations

import json

import pytest

from tests.helpers import one_line_error, run_cli
from workbench.tasks import PAPER_TASKS
from workbench.train.data import first_slots, select_demos

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


def test_scaling_smoke_study_and_its_refusals(small_dataset, tmp_path):
    data = tmp_path / "scale.hdf5"
    run_cli("collect", "--scenes", "simple", "--demos-per-task", "10", "--seed", "5", "--resolution", "64x48",
            "--workers", "2", "--quiet", "--out", str(data), check=True)
    # the first N slots are a smaller collection: nested, N per task at most
    train = select_demos(data, "train", "simple")
    small, big = first_slots(train, 4), first_slots(train, 8)
    assert set(s.demo for s in small) < set(s.demo for s in big)
    assert max(sum(s.task == t for s in small) for t in PAPER_TASKS) <= 4

    runs = tmp_path / "runs"
    proc = run_cli("scaling", "--dataset", str(data), "--test-dataset", str(small_dataset), "--counts", "4", "8",
                   "--profile", "smoke", "--epochs", "1", "--runs", str(runs), "--quiet", check=True)
    index = json.loads((runs / "scaling.json").read_text())
    rows = index["rows"]
    assert [r["demos_per_task"] for r in rows] == [4, 8]
    assert rows[0]["train_demos"] == len(small) and rows[1]["train_demos"] == len(big)
    for r in rows:
        assert r["pre_rate"]["4.5"]["n"] == 6                          # the whole held-out set, simple scenes
        assert r["floor"]["4.5"]["n"] == 6 and 0 <= r["pre_rate"]["2.25"]["ci95"][0] <= r["pre_rate"]["2.25"]["ci95"][1]
    assert (runs / "scaling.png").stat().st_size > 1000
    assert "Data scaling" in (runs / "scaling.md").read_text() and "| 8 |" in proc.stdout
    # a count the dataset lacks is refused in one line, before anything is trained
    assert "fewer than the asked 50" in one_line_error(
        run_cli("scaling", "--dataset", str(data), "--test-dataset", str(small_dataset), "--counts", "4", "50",
                "--profile", "smoke", "--runs", str(tmp_path / "r2")))
    assert not (tmp_path / "r2" / "msrnet_4").exists()


def test_a_study_trains_at_the_profiles_study_epochs_unless_told(train_dataset, small_dataset, tmp_path, monkeypatch):
    """`reproduce` and its studies train many models on one time budget: they take the profile's study epochs
    (the cpu profile: half of one `train`'s), and --epochs overrides both."""
    from dataclasses import replace

    from workbench.analysis.studies.scaling import run_scaling
    from workbench.train import profiles

    assert profiles.get_profile("cpu").epochs_for_study(None) == profiles.CPU_STUDY_EPOCHS
    assert profiles.CPU_STUDY_EPOCHS < profiles.get_profile("cpu").recipe.epochs
    assert profiles.get_profile("smoke").epochs_for_study(None) is None           # its recipe's own
    smoke = profiles.PROFILES["smoke"]
    monkeypatch.setitem(profiles.PROFILES, "smoke", replace(smoke, recipe=replace(smoke.recipe, epochs=1),
                                                           study_epochs=2))
    for given, expected in ((None, 2), (3, 3)):
        runs = tmp_path / f"runs{given}"
        run_scaling(runs, train_dataset, small_dataset, [2], "smoke", epochs=given, progress=False, log=lambda *a: None)
        lines = (runs / "msrnet_2" / "metrics.jsonl").read_text().splitlines()
        assert len(lines) == expected
        assert json.loads((runs / "plan.json").read_text())["epochs"] == expected
