"""The seeded sampler: same seed, same scene; no overlaps; objects where the task wants them."""
from __future__ import annotations

import math

import pytest

from workbench.arm import PlanarIK, load_arm
from workbench.scenes.catalogue import load_catalogue
from workbench.scenes.sampler import overlaps
from workbench.tasks import TASKS

CAT = load_catalogue()
IK = PlanarIK(load_arm())
ROLES = {"pour": ["target_cup"], "take_spoon": ["spoon", "interference_cup"], "stir": ["stir_cup"],
         "add_sugar": ["sugar_cup"], "stow_spoon": ["stow_cup"], "place_cup": ["saucer"]}
HELD = {"pour": ("cup", "water"), "take_spoon": None, "stir": ("spoon", None), "add_sugar": ("sugar", None),
        "stow_spoon": ("spoon", None), "place_cup": ("cup", "water")}


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_scene(task):
    a = TASKS[task].sample(1234, "complex", CAT, IK)
    b = TASKS[task].sample(1234, "complex", CAT, IK)
    c = TASKS[task].sample(1235, "complex", CAT, IK)
    assert a == b
    assert a != c


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("scene", ["simple", "complex"])
def test_scenes_do_not_overlap_and_follow_fig2(task, scene):
    seen_variants = set()
    for seed in range(60):
        spec = TASKS[task].sample(seed, scene, CAT, IK)
        assert not overlaps(list(spec.objects), CAT.placement.clearance)
        roles = [o.role for o in spec.objects]
        assert roles[:len(ROLES[task])] == ROLES[task]
        n_distractors = roles.count("distractor")
        assert (n_distractors == 0) if scene == "simple" else (1 <= n_distractors <= 3)
        kinds = [o.variant for o in spec.objects if o.role == "distractor"]
        assert len(kinds) == len(set(kinds))
        for o in spec.objects:
            region = CAT.regions[{"target_cup": "pour_target", "spoon": "spoon", "interference_cup": "interference_cup",
                                  "stir_cup": "stir_cup", "distractor": "distractor", "sugar_cup": "sugar_cup",
                                  "stow_cup": "stow_cup", "saucer": "saucer"}[o.role]]
            r = math.hypot(o.xyz[0], o.xyz[1])
            bearing = math.degrees(math.atan2(o.xyz[1], o.xyz[0]))
            assert region.radius[0] - 1e-9 <= r <= region.radius[1] + 1e-9
            assert region.bearing[0] - 1e-9 <= bearing <= region.bearing[1] + 1e-9
        held = HELD[task]
        if held is None:
            assert spec.held is None
        else:
            assert (spec.held.kind, spec.held.content) == held
        seen_variants.add(spec.objects[0].variant)
    kinds = {"take_spoon": CAT.spoons, "place_cup": CAT.saucers}
    assert len(seen_variants) == len(kinds.get(task, CAT.cups))


def test_catalogue_as_paper():
    rims = sorted(c.rim_diameter for c in CAT.cups)
    assert len(CAT.cups) == 5 and rims[0] == pytest.approx(0.09) and rims[-1] == pytest.approx(0.13)
    assert len({c.height for c in CAT.cups}) == 5 and len({c.rgba for c in CAT.cups}) == 5
    assert len(CAT.spoons) == 2 and CAT.spoons[0].rgba != CAT.spoons[1].rgba
    assert set(CAT.distractors) == {"phone", "key", "pen"}
