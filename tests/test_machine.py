"""The machine record (workbench/machine.py): its fields, its one line, and that every writer of results.json,
eval_info.json, a training run's config and a study's plan.json puts it there without a resume comparing it."""
from __future__ import annotations

import json
import os

import pytest
import torch

from workbench import machine
from workbench.machine import machine_line, machine_record

ELSEWHERE = {"cpu": "Other CPU", "logical_cores": 96, "avx512": True, "avx512_bf16": True, "amx": True,
             "torch": "0.0", "cuda_device": "Some GPU", "precision": "bf16"}


def test_the_record_says_this_machine():
    from workbench.train.precision import native_bf16

    r = machine_record("cpu", "fp32")
    assert set(r) == {"cpu", "logical_cores", "avx512", "avx512_bf16", "amx", "torch", "cuda_device", "precision"}
    assert isinstance(r["cpu"], str) and r["cpu"].strip() and r["logical_cores"] == os.cpu_count()
    assert all(isinstance(r[k], bool) for k in ("avx512", "avx512_bf16", "amx"))
    assert (r["avx512_bf16"] or r["amx"]) == native_bf16(torch.device("cpu"))     # what `auto` precision goes by
    assert r["torch"] == torch.__version__ and r["cuda_device"] is None and r["precision"] == "fp32"
    assert machine_record()["precision"] is None and json.loads(json.dumps(r)) == r


def test_the_cpu_is_read_from_cpuinfo_and_without_one_from_platform(tmp_path, monkeypatch):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Fake CPU 9000\nflags\t\t: fpu avx2 avx512f amx_tile\n\n"
                    "processor\t: 1\nmodel name\t: Second\nflags\t\t: fpu\n")
    monkeypatch.setattr(machine, "CPUINFO", info)
    for _, _, _, check in machine.UNITS:                        # torch without its checks: the flags say
        monkeypatch.delattr(torch.cpu, check, raising=False)
    r = machine_record()
    assert r["cpu"] == "Fake CPU 9000" and (r["avx512"], r["avx512_bf16"], r["amx"]) == (True, False, True)
    monkeypatch.setattr(machine, "CPUINFO", tmp_path / "none")
    r = machine_record()
    assert r["cpu"] and not (r["avx512"] or r["avx512_bf16"] or r["amx"])


def test_the_one_line_form():
    r = {"cpu": "AMD EPYC", "logical_cores": 2, "avx512": False, "avx512_bf16": False, "amx": False,
         "torch": "2.13.0+cpu", "cuda_device": None, "precision": "fp32"}
    assert machine_line(r) == "AMD EPYC, 2 cores, AVX-512 no, AVX512-BF16 no, AMX no, torch 2.13.0+cpu, fp32"
    assert machine_line(ELSEWHERE) == ("Other CPU, 96 cores, AVX-512 yes, AVX512-BF16 yes, AMX yes, torch 0.0, "
                                       "Some GPU, bf16")
    assert machine_line() == machine_line(machine_record())


def tiny_results() -> dict:
    from workbench.analysis.eval.results import RESULTS_FORMAT, RESULTS_VERSION
    from workbench.analysis.eval.scoring import aggregate

    rows = [{"demo": "demo_0", "task": "pour", "scene": "simple", "pred_task": None, "target_xyz": [0.0, 0.0, 0.0],
             "pred_tcp_xyz": [0.01, 0.0, 0.0], "distance_xy": 0.01, "success": {"4.5": True, "2.25": True}}]
    return {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "checkpoint": "ck.pt", "dataset": "d.hdf5",
            "dataset_fingerprint": "f", "split": "test", "scenes": "all", "radii_cm": [4.5, 2.25], "model": {},
            "samples": rows, "overall": aggregate(rows, [4.5, 2.25]), "per_task": {}}


def test_results_json_records_the_machine_and_overwriting_ignores_it(tmp_path):
    from workbench.analysis.eval.results import check_overwrite, load_results, write_results

    path, _ = write_results(tiny_results(), tmp_path / "a")
    assert load_results(path)["machine"] == machine_record()
    made = tiny_results() | {"machine": ELSEWHERE}                    # evaluate's own record (its GPU) is kept
    path, _ = write_results(made, tmp_path / "b")
    assert load_results(path)["machine"] == ELSEWHERE
    check_overwrite(path, tiny_results(), overwrite=False)           # the same provenance on this machine: no refusal


def test_eval_info_records_the_machine(tmp_path):
    from workbench.envs.eval_info import EVAL_INFO, summarise, write_eval_info

    eps = [{"episode_ix": 0, "task": "pour", "success": True, "sum_reward": 1.0, "max_reward": 1.0, "steps": 3}]
    info = summarise(eps, 1.0, ("pour",), "workbench/Pour-v0", {}) | {"policy": "expert", "env": "workbench/Pour-v0"}
    write_eval_info(tmp_path, info, "cpu")
    written = json.loads((tmp_path / EVAL_INFO).read_text())
    assert written["machine"] == machine_record("cpu") == info["machine"]
    assert written["overall"]["n_success"] == 1


def test_a_runs_config_records_the_machine_and_a_resume_elsewhere_goes_on(monkeypatch):
    from workbench.train import trainer
    from workbench.train.config import TrainConfig
    from workbench.train.profiles import get_profile

    class Model:
        def to_dict(self) -> dict:
            return {"variant": "msrnet"}

    for reader in ("data_resolution", "data_renderer"):              # what the record reads of the dataset
        monkeypatch.setattr(trainer, reader, lambda path: None, raising=False)
    cfg = TrainConfig(dataset="d.hdf5", profile="smoke")
    mine = trainer.run_config(cfg, Model(), get_profile("smoke").recipe, cfg.dataset, "fp32", False, 1,
                              torch.device("cpu"))
    assert mine["machine"] == machine_record("cpu", "fp32")
    assert trainer.resume_refusal(mine, mine | {"machine": ELSEWHERE}) is None
    other = mine | {"train": mine["train"] | {"seed": 1}, "machine": ELSEWHERE}
    assert "train seed=1" in trainer.resume_refusal(mine, other)


def test_plan_json_records_the_machine_and_a_study_resumed_elsewhere_goes_on(tmp_path):
    from workbench.analysis.studies.plan import PLAN, check_plan
    from workbench.errors import WorkbenchError

    check_plan(tmp_path, {"seed": 0}, False, [])
    plan = json.loads((tmp_path / PLAN).read_text())
    assert plan == {"seed": 0, "machine": machine_record()}
    (tmp_path / PLAN).write_text(json.dumps(plan | {"machine": ELSEWHERE}))
    check_plan(tmp_path, {"seed": 0}, False, [])                      # made on another machine: the same plan
    assert json.loads((tmp_path / PLAN).read_text())["machine"] == machine_record()
    with pytest.raises(WorkbenchError, match="seed"):
        check_plan(tmp_path, {"seed": 1}, False, [])
