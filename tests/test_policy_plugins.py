"""Policies as plug-ins: the registry's rules, and a policy from outside the package (tests/plugin_policy: a module
and the dist-info an install leaves) trained, evaluated and rolled out with no change to the workbench."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch

from tests.helpers import ROOT, installed_plugin, one_line_error, run_cli, with_path
from workbench.errors import WorkbenchError
from workbench.policies import POLICIES, PolicySpec
from workbench.policies.registry import PolicyRegistry

PLUGIN = ROOT / "tests" / "plugin_policy"


def test_the_builtin_policies_and_the_variants_they_train():
    assert list(POLICIES)[:4] == ["expert", "replay", "msrnet", "bc"]
    variants = POLICIES.variants()
    assert [v for v in variants if variants[v].name == "msrnet"] == ["msrnet", "msrnet-nossp", "task-specific"]
    assert [v for v in variants if variants[v].name == "bc"] == ["bc", "bc-told"]
    assert POLICIES.owner({"variant": "msrnet"}).name == "msrnet"          # MSRnet's checkpoints name no policy
    assert POLICIES.owner({"policy": "bc"}).name == "bc"
    with pytest.raises(WorkbenchError, match="policy 'nope', which is not installed"):
        POLICIES.owner({"policy": "nope"})
    with pytest.raises(WorkbenchError, match="unknown variant 'x'"):
        POLICIES.for_variant("x")


def test_registry_refuses_what_it_cannot_keep():
    reg = PolicyRegistry()
    reg._loaded = True                               # this registry reads no built-ins and no entry points
    a = PolicySpec(name="a", title="A", about="", make_ref="m:f", variants=("a1",))
    reg.register(a)
    assert reg.register(a) is a                      # the same spec again is no conflict
    with pytest.raises(WorkbenchError, match="registered twice"):
        reg.register(PolicySpec(name="a", title="A again", about="", make_ref="m:g"))
    with pytest.raises(WorkbenchError, match="variant 'a1' is policy 'a'"):
        reg.register(PolicySpec(name="b", title="B", about="", make_ref="m:f", variants=("a1",)))
    with pytest.raises(WorkbenchError, match="lower-case"):
        reg.register(PolicySpec(name="Big Name", title="", about="", make_ref="m:f"))
    with pytest.raises(WorkbenchError, match="takes a PolicySpec"):
        reg.register("a")                            # type: ignore[arg-type]


def test_a_broken_policy_or_command_plugin_breaks_only_itself(tmp_path):
    env = installed_plugin(tmp_path / "p", "broken-policy", "workbench.policies", "broken = no_such_module:POLICY")
    cmd = installed_plugin(tmp_path / "c", "broken-command", "workbench.commands", "broken = no_such_module:register")
    env["PYTHONPATH"] = os.pathsep.join([env["PYTHONPATH"].split(os.pathsep)[0], cmd["PYTHONPATH"]])
    helped = run_cli("--help", env=env)
    assert helped.returncode == 0 and "evaluate" in helped.stdout                 # the analysis commands still there
    warned = [ln for ln in helped.stderr.splitlines() if "PluginWarning" in ln]
    assert any("command plugin 'broken'" in w and "broken-command" in w for w in warned), helped.stderr
    proc = run_cli("rollout", "--policy", "broken", "--out", str(tmp_path / "o"), env=env)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_a_policy_from_outside_trains_evaluates_and_rolls_out(train_dataset, tmp_path):
    env = with_path(PLUGIN)
    assert "tiny-goal" in run_cli("train", "--help", env=env).stdout
    run = tmp_path / "run"
    run_cli("train", "--dataset", str(train_dataset), "--variant", "tiny-goal", "--profile", "smoke", "--epochs", "2",
            "--out", str(run), "--quiet", check=True, env=env)
    ck = torch.load(run / "best.pt", map_location="cpu", weights_only=True)
    assert ck["config"]["model"]["policy"] == "tiny_goal" and "body.0.weight" in ck["model"]

    run_cli("evaluate", "--checkpoint", str(run / "best.pt"), "--split", "all", "--allow-seen",
            "--out", str(tmp_path / "ev"), check=True, env=env)
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    assert res["model"]["policy"] == "tiny_goal" and res["overall"]["n"] == len(res["samples"]) > 0
    assert res["overall"]["rea_rate"] is not None                  # its task head is the reasoning branch's kind

    run_cli("rollout", "--env", "workbench/TakeSpoon-v0", "--policy", "tiny_goal", "--checkpoint", str(run / "best.pt"),
            "--episodes", "1", "--videos", "0", "--out", str(tmp_path / "roll"), "--quiet", check=True, env=env)
    info = json.loads((tmp_path / "roll" / "eval_info.json").read_text())
    assert info["policy"] == "tiny_goal" and info["overall"]["n_episodes"] == 1
    assert info["per_episode"][0]["pred_task"] in ("pour", "take_spoon", "stir")

    # without the plug-in installed its checkpoint is refused in one line, naming the policy
    line = one_line_error(run_cli("evaluate", "--checkpoint", str(run / "best.pt"), "--out", str(tmp_path / "ev2")))
    assert "tiny_goal" in line and "not installed" in line


def test_the_plugin_is_one_file_and_one_registration():
    """What adding a policy takes: its module and the entry point that names its PolicySpec, nothing in the workbench."""
    files = sorted(p.relative_to(PLUGIN).as_posix() for p in PLUGIN.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    assert files == ["tiny_goal_policy-0.1.dist-info/METADATA", "tiny_goal_policy-0.1.dist-info/entry_points.txt",
                     "tiny_goal_policy.py"]
    assert "tiny_goal_policy" not in " ".join(p.read_text() for p in Path(ROOT, "workbench").rglob("*.py"))
