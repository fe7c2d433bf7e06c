"""A runs folder's plan: another plan is refused, a plan written before a recipe field existed is not, nor one
that adds models to a study."""
from __future__ import annotations

import json

import pytest

from workbench.analysis.studies.plan import check_plan
from workbench.errors import WorkbenchError
from workbench.train.profiles import get_profile


def test_a_plan_from_before_a_recipe_field_existed_is_the_same_plan(tmp_path):
    recipe = get_profile("cpu").recipe.to_dict()
    older = {k: v for k, v in recipe.items() if k != "select"}       # written before `select` existed
    (tmp_path / "plan.json").write_text(json.dumps({"recipe": older, "seed": 0}))
    check_plan(tmp_path, {"recipe": recipe, "seed": 0}, False, [])   # it ran with the default: the same plan
    assert json.loads((tmp_path / "plan.json").read_text())["recipe"] == recipe
    (tmp_path / "plan.json").write_text(json.dumps({"recipe": older, "seed": 0}))
    with pytest.raises(WorkbenchError, match="recipe"):               # but not a value other than the default
        check_plan(tmp_path, {"recipe": recipe | {"select": "last"}, "seed": 0}, False, [])
    with pytest.raises(WorkbenchError, match="seed"):
        check_plan(tmp_path, {"recipe": recipe, "seed": 1}, False, [])


def test_a_plan_from_before_precisions_ran_at_fp32(tmp_path):
    """A runs folder of fp32 tables is not continued at bf16 (its tables would mix precisions), but is at fp32."""
    recipe = get_profile("cpu").recipe.to_dict()
    (tmp_path / "plan.json").write_text(json.dumps({"recipe": recipe, "seed": 0}))
    with pytest.raises(WorkbenchError, match="precision='fp32', this call asks 'bf16'"):
        check_plan(tmp_path, {"recipe": recipe, "precision": "bf16", "seed": 0}, False, [])
    check_plan(tmp_path, {"recipe": recipe, "precision": "fp32", "seed": 0}, False, [])


def test_a_study_may_add_models_at_the_end_but_not_change_them(tmp_path):
    """`grows`: models added after (or left off the end of) those a folder has; another model list is refused."""
    check_plan(tmp_path, {"models": [["a"], ["b"]], "seed": 0}, False, [], grows=("models",))
    check_plan(tmp_path, {"models": [["a"], ["b"], ["c"]], "seed": 0}, False, [], grows=("models",))
    check_plan(tmp_path, {"models": [["a"], ["b"]], "seed": 0}, False, [], grows=("models",))
    for models in ([["a"], ["c"]], [["b"], ["a"]]):
        with pytest.raises(WorkbenchError, match="models"):
            check_plan(tmp_path, {"models": models, "seed": 0}, False, [], grows=("models",))
    with pytest.raises(WorkbenchError, match="models"):                # only the keys named grow
        check_plan(tmp_path, {"models": [["a"], ["b"], ["c"]], "seed": 0}, False, [])


def test_profiles_substitute_a_backbone_only_where_they_say_so():
    """The paper profile's grid trains the paper's backbones; the cpu and smoke profiles train VGG16 with
    BatchNorm in Table III's VGG16 row (the plain one does not train from scratch there) and record it in the plan."""
    assert [get_profile("paper").table_backbone(b) for b in ("vgg16", "darknet53")] == ["vgg16", "darknet53"]
    for name in ("cpu", "smoke"):
        assert get_profile(name).table_backbone("vgg16") == "vgg16_bn"
        assert get_profile(name).table_backbone("inception_v3") == "inception_v3"
