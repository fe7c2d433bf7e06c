"""A runs folder's plan: another plan is refused, a plan written before a recipe field existed is not."""
from __future__ import annotations

import json

import pytest

from workbench.analysis.plan import check_plan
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
