"""Perturbation factors and the robustness study: a perturbed set holds its clean twin's scenes demo for demo, a
factor changes pixels and nothing else, level 0 is the clean scene, randomisation keeps away from the held-out
colours, and the study's drops are paired differences."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.helpers import h5_contents, one_line_in_process, run_cli
from workbench.errors import WorkbenchError
from workbench.perturb import FACTORS, Perturbation, draw, looks, parse_factors, sensor

COLLECT = ["collect", "--simple", "2", "--complex", "1", "--seed", "5", "--water", "none", "--resolution", "80x60",
           "--quiet", "--workers", "2"]
IMAGE = "obs/agentview_image"


@pytest.fixture(scope="module")
def twins(tmp_path_factory) -> dict[str, Path]:
    """One small clean collection and its twins under the light alone, under every factor, and at level 0."""
    folder = tmp_path_factory.mktemp("twins")
    out = {}
    for key, extra in (("clean", []), ("light", ["--perturb", "light"]), ("all", ["--perturb", "all"]),
                       ("zero", ["--perturb", "all=0"])):
        out[key] = folder / f"{key}.hdf5"
        run_cli(*COLLECT, "--out", str(out[key]), *extra, check=True)
    return out


def _metas(path: Path) -> dict[str, dict]:
    with h5py.File(path, "r") as f:
        return {name: json.loads(f["data"][name].attrs["ep_meta"]) for name in f["data"]}


@pytest.mark.parametrize("factor", ["light", "all"])
def test_a_perturbed_set_holds_its_clean_twins_scenes_and_changes_only_pixels(twins, factor):
    clean, other = h5_contents(twins["clean"]), h5_contents(twins[factor])
    assert sorted(clean) == sorted(other)
    differ = {k for k in clean if not np.array_equal(np.asarray(clean[k]), np.asarray(other[k]))}
    # the frames differ (and so each demo's checksum), the records of what was drawn, and the job that says so;
    # states, actions, rewards, labels, outcomes and masks do not
    allowed = lambda k: k.endswith(IMAGE) or k.endswith(("@ep_meta", "@sha256", "@labels_sha256")) or k == "data@job"
    assert all(allowed(k) for k in differ), sorted(k for k in differ if not allowed(k))[:5]
    assert any(k.endswith("/actions") for k in clean) and any(k.endswith("/states") for k in clean)
    firsts = [k for k in clean if k.endswith(IMAGE)]
    assert firsts and all(k in differ for k in firsts)             # every demo looks different
    a, b = _metas(twins["clean"]), _metas(twins[factor])
    for name in a:
        drawn = b[name].pop("perturb")
        assert b[name] == a[name]                                  # the same objects, poses, labels, outcome
        assert list(drawn["factors"]) == (list(FACTORS) if factor == "all" else ["light"])
        assert "perturb" not in a[name]                            # a clean demo's record is as before


def test_level_zero_is_the_clean_scene_to_the_byte(twins):
    with h5py.File(twins["clean"], "r") as a, h5py.File(twins["zero"], "r") as b:
        for name in a["data"]:
            assert np.array_equal(a["data"][name][IMAGE][()], b["data"][name][IMAGE][()]), name


def _scene(seed: int = 11, scene: str = "complex"):
    from workbench.arm import PlanarIK, load_arm
    from workbench.scenes.catalogue import load_catalogue
    from workbench.tasks import TASKS

    cat = load_catalogue()
    return cat, TASKS["pour"].sample(seed, scene, cat, PlanarIK(load_arm()))


def test_clean_frames_are_the_renderers_own_and_a_light_does_not_stick():
    """TinyRenderer keeps a light once given; the world passes the nominal one every frame, which is the renderer's
    default (so clean data are the frames of before), and a perturbed demo does not light the next one."""
    import pybullet as p

    from workbench.world import World

    cat, spec = _scene()
    world = World(cat, (80, 60))
    try:
        world.build(spec)
        view, proj = world.matrices["agentview"]
        _, _, raw, _, _ = world.bc.getCameraImage(80, 60, view, proj, renderer=p.ER_TINY_RENDERER,
                                                  flags=p.ER_NO_SEGMENTATION_MASK, shadow=0)
        default = np.asarray(raw, dtype=np.uint8).reshape(60, 80, 4)[:, :, :3]
        clean = world.render()["obs/agentview_image"].copy()
        assert np.array_equal(clean, default)
        world.build(spec, draw(spec.seed, {"light": ("test", 1.0)}, cat, spec))
        lit = world.render()["obs/agentview_image"].copy()
        state_lit = world.state()
        assert (lit != clean).any(-1).mean() > 0.2                 # the light changed much of the picture ...
        world.build(spec)
        assert np.array_equal(world.render()["obs/agentview_image"], clean)   # ... and not the next build's
        assert np.array_equal(world.state(), state_lit)            # nor anything physics holds
    finally:
        world.close()


def test_each_factor_is_drawn_from_its_own_stream():
    cat, spec = _scene()
    alone = draw(7, {"light": ("test", 1.0)}, cat, spec)
    together = draw(7, looks((("light", 1.0), ("camera", 1.0)), ()), cat, spec)
    assert together.get("light") == alone.get("light")            # a factor draws the same with others beside it
    assert draw(8, {"light": ("test", 1.0)}, cat, spec).get("light") != alone.get("light")
    assert Perturbation.from_meta(json.loads(json.dumps(together.meta()))) == together
    assert draw(7, {}, cat, spec) is None


def test_training_colours_keep_away_from_the_held_out_palette():
    cat, spec = _scene(scene="simple")
    r = cat.perturb["objects"]
    palette = np.asarray(r["test_palette"])[:, :3]
    for seed in range(60):
        for mode in ("train", "test"):
            for item in draw(seed, {"objects": (mode, 1.0)}, cat, spec).get("objects")["recoloured"]:
                gap = np.linalg.norm(palette - np.asarray(item["rgba"][:3]), axis=1).min()
                assert (gap >= r["holdout_distance"]) if mode == "train" else gap < 1e-9


def test_a_moved_camera_is_recorded_per_demo(twins):
    from workbench.cameras import camera_records, project

    with h5py.File(twins["all"], "r") as f:
        env = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        name = sorted(f["data"])[0]
        meta = json.loads(f["data"][name].attrs["ep_meta"])
    nominal = camera_records(env)["agentview"]
    moved = meta["perturb"]["cameras"][0]
    drawn = meta["perturb"]["factors"]["camera"]["agentview"]
    assert moved["eye"] == pytest.approx(drawn["eye"]) and moved["fov"] == pytest.approx(drawn["fov"])
    assert moved["eye"] != pytest.approx(nominal["eye"])
    # the record describes the moved camera: its own target projects to the image centre
    uv, depth = project(np.asarray([drawn["target"]]), moved)
    assert uv[0] == pytest.approx([40.0, 30.0], abs=1e-3) and depth[0] > 0


def test_sensor_noise_is_seeded_and_fresh_each_frame():
    img = np.full((12, 16, 3), 120, np.uint8)
    v = {"noise_std": 8.0, "blur_sigma": 0.8}
    assert np.array_equal(sensor(img, v, 3, 0), sensor(img, v, 3, 0))
    assert not np.array_equal(sensor(img, v, 3, 0), sensor(img, v, 3, 1))
    assert np.array_equal(sensor(img, {"noise_std": 0.0, "blur_sigma": 0.0}, 3, 0), img)
    edge = np.zeros((9, 9, 3), np.uint8)
    edge[:, 5:] = 200
    blurred = sensor(edge, {"noise_std": 0.0, "blur_sigma": 1.0}, 0, 0)
    assert 0 < blurred[4, 4, 0] < 200 and blurred[4, 0, 0] == 0


def test_factors_parse_and_bad_ones_are_refused():
    assert parse_factors(["camera", "light=0.5"]) == (("light", 0.5), ("camera", 1.0))
    assert [n for n, _ in parse_factors(["all=0.3"])] == list(FACTORS)
    for bad in (["bogus"], ["light=2"], ["light=x"], ["light", "light=0.5"], ["all", "sensor"]):
        with pytest.raises(WorkbenchError):
            parse_factors(bad)
    with pytest.raises(WorkbenchError):
        looks((("light", 1.0),), (("light", 1.0),))


@pytest.mark.parametrize("extra", [["--perturb", "bogus"], ["--perturb", "light=1.5"],
                                   ["--perturb", "light", "--randomise", "all"]])
def test_bad_factors_are_one_line_on_the_command_line(tmp_path, extra, capsys):
    line = one_line_in_process(capsys, "collect", "--simple", "1", "--complex", "0", "--out", str(tmp_path / "x.hdf5"),
                                  *extra)
    assert "factor" in line or "level" in line
    assert not (tmp_path / "x.hdf5").exists()


def test_resume_and_remake_keep_the_factors(twins):
    from workbench.collect import config_from_header, remake_command

    with h5py.File(twins["light"], "r") as f:
        head = dict(f["data"].attrs)
    assert config_from_header(head).perturb == (("light", 1.0),)
    assert "--perturb light=1" in remake_command(head, twins["light"])
    with h5py.File(twins["clean"], "r") as f:
        assert "perturb" not in json.loads(f["data"].attrs["job"])     # a clean job's header is as before


def test_twins_are_checked_before_a_drop_is_computed(twins, tmp_path):
    from workbench.analysis.studies.robustness import check_twins

    check_twins(twins["clean"], twins["all"])
    other = tmp_path / "other.hdf5"
    run_cli(*[a if a != "5" else "6" for a in COLLECT], "--out", str(other), "--perturb", "light", check=True)
    with pytest.raises(WorkbenchError, match="not a twin"):
        check_twins(twins["clean"], other)


def _results(path: str, outcomes: dict[str, tuple[bool, bool]]) -> dict:
    samples = [{"demo": d, "task": "pour", "success": {"4.5": a, "2.25": b}} for d, (a, b) in outcomes.items()]
    rate = lambda k: {"rate": np.mean([s["success"][k] for s in samples]), "ci95": [0.0, 1.0], "n": len(samples)}
    return {"dataset": path, "dataset_fingerprint": path, "split": "all", "scenes": "simple", "radii_cm": [4.5, 2.25],
            "samples": samples, "overall": {"pre_rate": {"4.5": rate("4.5"), "2.25": rate("2.25")}}}


def test_drops_are_paired_differences_and_the_targets_read_them():
    from workbench.analysis.studies.robustness import MODELS, TEST_SETS, format_robustness, summarise

    demos = [f"demo_{i}" for i in range(10)]
    right = {d: (True, True) for d in demos}
    # plain loses 6 of 10 under every factor; randomised loses 1; both right on clean
    results = {"plain": {k: _results(k, right if k == "clean" else {d: (i >= 6, False) for i, d in enumerate(demos)})
                         for k in TEST_SETS},
               "randomised": {k: _results(k, right if k == "clean" else {d: (i >= 1, i >= 1) for i, d in enumerate(demos)})
                              for k in TEST_SETS}}
    index = summarise(results, results["plain"]["clean"], "smoke", {k: Path(k) for k in TEST_SETS}, Path("r"))
    rows = {(r["model"], r["test_set"]): r for r in index["rows"]}
    assert rows["plain", "light"]["drop"]["4.5"]["diff"] == pytest.approx(0.6)
    assert rows["plain", "light"]["drop"]["4.5"]["b_only_a"] == 6           # 6 demos right clean, wrong perturbed
    assert rows["randomised", "all"]["drop"]["4.5"]["diff"] == pytest.approx(0.1)
    assert all(t["met"] and t["share"] == pytest.approx(1 / 6) for t in index["targets"])
    assert index["clean_gap"]["met"] and len(index["rows"]) == len(MODELS) * len(TEST_SETS)
    text = format_robustness(index)
    assert "+60.0" in text and "not met" not in text
    # a randomised model that learnt nothing drops nothing: its small drops do not meet the target
    results["randomised"] = {k: _results(k, {d: (False, False) for d in demos}) for k in TEST_SETS}
    index = summarise(results, results["plain"]["clean"], "smoke", {k: Path(k) for k in TEST_SETS}, Path("r"))
    assert not index["clean_gap"]["met"] and not any(t["met"] for t in index["targets"])
    assert all(t["small_drop"] for t in index["targets"])
    assert "does not hold on clean scenes" in format_robustness(index)


@pytest.mark.slow
def test_the_robustness_study_runs_and_resumes(tmp_path):
    runs = tmp_path / "rs"
    proc = run_cli("reproduce", "--study", "robustness", "--profile", "smoke", "--epochs", "1", "--runs", str(runs),
                   "--quiet", "--workers", "2", check=True, timeout=900)
    index = json.loads((runs / "robustness.json").read_text())
    from workbench.analysis.studies.robustness import MODELS, TEST_SETS

    assert {(r["model"], r["test_set"]) for r in index["rows"]} == {(m, k) for m in MODELS for k in TEST_SETS}
    assert all(r["n"] == 3 for r in index["rows"])                         # 1 a task, the same scenes in every set
    for name in ("robustness.md", "robustness.png", "robustness_sheet.png", "cm-randomised.hdf5", "test-all.hdf5"):
        assert (runs / name).exists(), name
    assert "drop from clean" in proc.stdout
    made = {p: p.stat().st_mtime_ns for p in [runs / "plain" / "best.pt", runs / "randomised" / "best.pt",
                                              runs / "test-light.hdf5", runs / "plain" / "eval_all" / "results.json"]}
    run_cli("reproduce", "--study", "robustness", "--profile", "smoke", "--epochs", "1", "--runs", str(runs),
            "--workers", "2", "--quiet", check=True)
    assert {p: p.stat().st_mtime_ns for p in made} == made       # a second call collects, trains and scores nothing


@pytest.mark.parametrize("args", [["--randomise", "light"], ["--study", "robustness", "--randomise", "fog"],
                                  ["--study", "robustness", "--train-seeds", "2"]])
def test_bad_robustness_options_are_one_line(tmp_path, args, capsys):
    one_line_in_process(capsys, "reproduce", "--runs", str(tmp_path / "r"), *args)
    assert not (tmp_path / "r").exists()


def _pour(perturb: list[str]) -> tuple:
    """An expert's pour in Pour-v0 (seed 7, 32x24): its joint path, final state, outcome and frames."""
    import gymnasium as gym

    import workbench.envs  # noqa: F401
    from workbench.policies.expert import ExpertPolicy

    env = gym.make("workbench/Pour-v0", resolution=(32, 24), perturb=perturb)
    policy = ExpertPolicy(env)
    obs, _ = env.reset(seed=7)
    policy.reset()
    joints, frames, done = [obs["agent_pos"]], [obs["pixels"]["agentview"]], False
    while not done:
        obs, _, term, trunc, info = env.step(policy.act(obs))
        joints.append(obs["agent_pos"])
        frames.append(obs["pixels"]["agentview"])
        done = term or trunc
    out = (np.array(joints), env.unwrapped.world.state(), info["outcome"], np.array(frames))
    env.close()
    return out


@pytest.fixture(scope="module")
def clean_pour() -> tuple:
    return _pour([])


@pytest.mark.parametrize("factor", FACTORS)
def test_a_perturbed_pour_in_the_environment_is_its_clean_twins_physics(clean_pour, factor):
    """With the water in it (whose contacts amplify any difference in what the solver is given): every factor
    changes the frames and nothing that physics computes, step by step, to the bit."""
    (q0, s0, o0, f0), (q1, s1, o1, f1) = clean_pour, _pour([factor])
    assert o0["poured"] > 0 and o0 == o1
    np.testing.assert_array_equal(q0, q1)
    np.testing.assert_array_equal(s0, s1)
    assert not np.array_equal(f0, f1)                                # the factor is seen
