"""Several cameras and depth: what a dataset says about its cameras reproduces what they rendered, multi-view
and RGB-D models round-trip and evaluate, a checkpoint from before multi-view still loads and computes the
same, and bad camera requests are one line."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from tests.helpers import REFERENCE, one_line_in_process, run_cli
from workbench.analysis.eval.results import load_results
from workbench.arm import PlanarIK, load_arm
from workbench.cameras import back_project, camera_records, parse_cameras, project, recorded_views
from workbench.collect import CollectConfig
from workbench.errors import WorkbenchError
from workbench.policies.msrnet.config import ModelConfig
from workbench.policies.msrnet.model import MSRnet
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

CAT = load_catalogue()
ALL = ("agentview", "sideview", "topview")
RES = (160, 120)


@pytest.fixture(scope="module")
def views_dataset(tmp_path_factory) -> Path:
    """3 simple demos per task, every camera with depth, at 96x72."""
    out = tmp_path_factory.mktemp("views") / "views.hdf5"
    run_cli("collect", "--simple", "3", "--complex", "0", "--seed", "5", "--cameras", ",".join(ALL), "--depth",
            "--resolution", "96x72", "--workers", "2", "--quiet", "--out", str(out), check=True)
    return out


@pytest.fixture(scope="module")
def views_heldout(tmp_path_factory) -> Path:
    """The same kind of file collected with another seed: a held-out set for the study (its own training file
    is refused as one)."""
    out = tmp_path_factory.mktemp("views_heldout") / "views-test.hdf5"
    run_cli("collect", "--simple", "3", "--complex", "0", "--seed", "1005", "--cameras", ",".join(ALL), "--depth",
            "--resolution", "96x72", "--workers", "2", "--quiet", "--out", str(out), check=True)
    return out


def _complex_scene():
    """A complex scene whose phone is in view of every camera, built and rendered at RES with depth."""
    from workbench.world import World

    task, ik = TASKS["take_spoon"], PlanarIK(load_arm())
    world = World(CAT, RES, depth=True, cameras=ALL)
    for seed in range(200):
        spec = task.sample(seed, "complex", CAT, ik)
        phones = [o for o in spec.objects if o.kind == "distractor" and o.variant == "phone"]
        if phones:
            world.build(spec)
            return world, phones[0], world.render()
    raise AssertionError("no complex scene with a phone in 200 seeds")


def test_env_args_cameras_back_project_the_rendered_depth():
    """The K and world_from_camera a dataset records, applied to its depth, put a pixel of the phone's top face
    back on that face (within 3 mm), and every camera's table pixels at z = 0."""
    records = camera_records(CollectConfig(resolution=RES, depth=True, cameras=ALL).env_args(CAT)["env_kwargs"])
    assert list(records) == list(ALL)
    world, phone, frames = _complex_scene()
    try:
        size = CAT.distractors["phone"].size
        top = np.array([phone.xyz[0], phone.xyz[1], size[2]])     # the top face's centre (origin: footprint centre)
        for name, rec in records.items():
            depth = frames[f"obs/{name}_depth"][..., 0]
            uv, _ = project(top, rec)
            u, v = uv[0]
            col, row = int(np.floor(u)), int(np.floor(v))
            assert 0 <= col < RES[0] and 0 <= row < RES[1], (name, u, v)
            back = back_project([col], [row], [depth[row, col]], rec)[0]
            # the pixel's centre is within half a pixel of the projected point: its back-projection lies on the
            # same face, a few mm away at most along it, and at the face's height
            assert abs(back[2] - size[2]) < 0.003, (name, back)
            assert np.linalg.norm(back[:2] - top[:2]) < 0.01, (name, back, top)
            rows, cols = np.nonzero(depth < 0.99 * rec["far"])
            pts = back_project(cols, rows, depth[rows, cols], rec)
            assert np.mean(np.abs(pts[:, 2]) < 0.003) > 0.5, name        # most of what each camera sees is table
            assert pts[:, 2].min() > -0.003, name                        # nothing below the table top
    finally:
        world.close()


def test_intrinsics_are_the_vertical_fov_pinhole():
    """K, read off the renderer's projection, is the pinhole of the catalogue's vertical fov with square pixels
    (an independent derivation: PyBullet's fov is vertical, its aspect is W / H)."""
    import math

    from workbench.cameras import intrinsics

    for name, cam in CAT.cameras.items():
        k = intrinsics(cam, *RES)
        f = (RES[1] / 2) / math.tan(math.radians(cam.fov) / 2)
        assert np.allclose(k, [[f, 0, RES[0] / 2], [0, f, RES[1] / 2], [0, 0, 1]], rtol=1e-5), name


def test_a_multi_view_dataset_records_every_camera(views_dataset):
    with h5py.File(views_dataset) as f:
        env = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        assert recorded_views(env) == (ALL, True)
        g = f["data/demo_0"]
        n = int(g.attrs["num_samples"])
        for cam in ALL:
            assert g[f"obs/{cam}_image"].shape == (n, 72, 96, 3)
            assert g[f"obs/{cam}_depth"].shape == (n, 72, 96, 1) and g[f"obs/{cam}_depth"].dtype == np.float32
        # each camera sees its own picture
        assert not np.array_equal(g["obs/agentview_image"][0], g["obs/sideview_image"][0])
    assert "OK" in run_cli("verify", str(views_dataset), check=True).stdout


def test_an_older_dataset_is_agentview_alone():
    assert recorded_views({"camera": {"name": "agentview"}, "depth": False}) == (("agentview",), False)
    assert list(camera_records({"camera": {"name": "agentview", "eye": [0, 0, 1]}})) == ["agentview"]


def test_parse_cameras():
    assert parse_cameras("agentview, sideview", CAT) == ("agentview", "sideview")
    for bad, words in [("agentview,frontview", "unknown camera 'frontview'"), ("sideview", "must begin with agentview"),
                       ("agentview,agentview", "twice"), ("", "at least one")]:
        with pytest.raises(WorkbenchError, match=words):
            parse_cameras(bad, CAT)


def _model(cameras=("agentview",), depth=False, variant="msrnet", init_std=0.01, fusion="concat") -> MSRnet:
    arm = load_arm()
    return MSRnet(ModelConfig(variant=variant, width=0.0625, input_size=(96, 80), joints=arm.names,
                              joint_low=tuple(arm.lower.tolist()), joint_high=tuple(arm.upper.tolist()),
                              control_hidden=(32,), cameras=cameras, depth=depth, init_std=init_std, fusion=fusion))


def test_one_view_rgb_model_is_the_papers():
    """Same parameter names and shapes as a model whose config has no cameras (a checkpoint from before)."""
    old = {k: v for k, v in _model().cfg.to_dict().items() if k not in ("cameras", "depth")}
    a, b = _model().state_dict(), MSRnet(ModelConfig.from_dict(old)).state_dict()
    assert {k: v.shape for k, v in a.items()} == {k: v.shape for k, v in b.items()}


def test_fusion_joins_the_views_and_depth_is_a_fourth_channel():
    one, three = _model().state_dict(), _model(ALL, depth=True).state_dict()
    assert set(one) == set(three)
    assert three["control.0.weight"].shape[1] - 3 == 3 * (one["control.0.weight"].shape[1] - 3)
    assert three["feature_branch.Conv2d_1a_3x3.conv.weight"].shape[1] == 4
    torch.manual_seed(0)
    # train mode: at init, eval-mode BatchNorm statistics shrink a narrow Inception's features to ~0
    m = _model(("agentview", "sideview"), variant="msrnet-nossp", init_std=0.5).train()
    x = torch.randn(2, 2, 3, 80, 96)
    with torch.no_grad():
        out = m(x)
        assert out["joints"].shape == (2, 6) and out["task_logits"].shape == (2, 3)
        # the reasoning branch reads agentview only; the joints depend on the second view too
        y = x.clone()
        y[:, 1] = torch.randn(2, 3, 80, 96)
        again = m(y)
    assert torch.equal(out["task_logits"], again["task_logits"])
    assert (out["joints"] - again["joints"]).abs().max() > 1e-3
    with pytest.raises(WorkbenchError, match="fuses 2 views"):
        m(torch.randn(2, 3, 80, 96))


def test_attention_fusion_starts_as_the_concatenation_model_of_its_seed():
    """At a seed, an attention model has the concatenation model's weights and outputs (its gate is zero at
    first, its layer drawn aside from the global generator), and the generator is left where concatenation
    leaves it; once its gate opens the views mix, never beyond their own range. One view has nothing to fuse."""
    two = ("agentview", "sideview")
    made = {}
    for fusion in ("concat", "attention"):
        torch.manual_seed(0)
        made[fusion] = (_model(two, variant="msrnet-nossp", init_std=0.5, fusion=fusion).train(), torch.rand(3))
    (cat, after_cat), (att, after_att) = made["concat"], made["attention"]
    assert torch.equal(after_cat, after_att)
    extra = {k for k in att.state_dict() if k not in cat.state_dict()}
    assert extra and all(k.startswith("fusion.") for k in extra)
    assert all(torch.equal(v, att.state_dict()[k]) for k, v in cat.state_dict().items())
    x = torch.randn(2, 2, 3, 80, 96)
    with torch.no_grad():
        assert torch.equal(cat(x)["joints"], att(x)["joints"])
        att.fusion.gate.fill_(0.5)
        mixed = att(x)["joints"]
        assert (mixed - cat(x)["joints"]).abs().max() > 1e-4
        # attention lets the first view's token take in the second: changing sideview alone moves the output
        # of a control module that reads only agentview's part of the fused vector
        y = x.clone()
        y[:, 1] = torch.randn(2, 3, 80, 96)
        fa = att.fusion(att.feature_branch.body(att.feature_branch.stem(x.flatten(0, 1)))[0].reshape(2, 2, -1))
        fb = att.fusion(att.feature_branch.body(att.feature_branch.stem(y.flatten(0, 1)))[0].reshape(2, 2, -1))
    width = fa.shape[1] // 2
    assert (fa[:, :width] - fb[:, :width]).abs().max() > 1e-4
    # however large its weights grow, the fused vector stays within the views' own embeddings (a convex mix):
    # the first, additive attention layer outgrew them 8x and collapsed its training
    from workbench.models.fusion import ViewAttention

    layer = ViewAttention(16, 3, heads=4)
    tokens = torch.randn(5, 3, 16)
    with torch.no_grad():
        for w in (layer.query.weight, layer.key.weight):
            w.normal_(0.0, 30.0)
        layer.gate.fill_(7.0)                                  # clamped to 1: all mixture
        out = layer(tokens).view(5, 3, 16)
    lo, hi = tokens.min(dim=1, keepdim=True).values, tokens.max(dim=1, keepdim=True).values
    assert bool(((out >= lo - 1e-5) & (out <= hi + 1e-5)).all())
    assert not torch.allclose(out, tokens)
    with pytest.raises(WorkbenchError, match="several views"):
        _model(fusion="attention")
    with pytest.raises(WorkbenchError, match="unknown fusion"):
        _model(two, fusion="gated")


def test_clutter_paints_each_view_and_leaves_depth():
    from workbench.train.augment import paste_clutter

    x = torch.zeros(4, 2, 4, 40, 48)
    out = paste_clutter(x, 1.0, torch.Generator().manual_seed(0))
    assert out.shape == x.shape
    assert torch.equal(out[:, :, 3], x[:, :, 3])                      # depth as rendered
    painted = (out[:, :, :3] != 0).flatten(2).any(-1)                 # (B, V): every view got boxes
    assert bool(painted.all())
    assert not torch.equal(out[:, 0, :3], out[:, 1, :3])              # each view its own


def test_checkpoint_from_before_views_loads_and_computes_the_same():
    """A one-view checkpoint written before multi-view models existed: it loads strictly, and gives the outputs
    it gave then (recorded beside it) on the same input."""
    from workbench.policies.loading import load_policy_model
    from workbench.train.checkpoint import load_checkpoint

    path = REFERENCE / "checkpoint_before_views.pt"
    ck = load_checkpoint(path)
    assert "cameras" not in ck["config"]["model"]
    model = load_policy_model(ck, path)
    assert model.cfg.cameras == ("agentview",) and not model.cfg.depth
    want = json.loads((REFERENCE / "checkpoint_before_views.json").read_text())
    torch.manual_seed(0)
    x = torch.randn(2, 3, 80, 96)
    with torch.no_grad():
        out = model(x)
    assert np.allclose(out["joints"].numpy(), want["joints"], atol=1e-5)
    assert np.allclose(out["task_logits"].numpy(), want["task_logits"], atol=1e-5)


def test_multi_view_rgbd_checkpoint_round_trips_and_evaluates(views_dataset, tmp_path):
    from workbench.analysis.eval.evaluate import evaluate
    from workbench.policies.loading import load_policy_model
    from workbench.train.checkpoint import load_checkpoint
    from workbench.train.config import TrainConfig
    from workbench.train.data import CMDataset, select_demos
    from workbench.train.trainer import train

    run = tmp_path / "run"
    train(TrainConfig(dataset=str(views_dataset), out=str(run), profile="smoke", epochs=1,
                      cameras=("agentview", "sideview"), depth=True), progress=False)
    ck = load_checkpoint(run / "best.pt")
    assert ck["config"]["model"]["cameras"] == ["agentview", "sideview"] and ck["config"]["model"]["depth"] is True
    model = load_policy_model(ck, run / "best.pt")
    samples = select_demos(views_dataset, "valid")
    ds = CMDataset(views_dataset, samples, model.cfg.tasks, tuple(model.cfg.input_size),
                   cameras=model.cfg.cameras, depth=True)
    x = ds[0][0]
    assert x.shape == (2, 4, 80, 96)
    res = evaluate(run / "best.pt", views_dataset, "test", "all")
    assert res["model"]["cameras"] == ["agentview", "sideview"] and res["model"]["depth"] is True
    assert [c["name"] for c in res["cameras"]] == ["agentview", "sideview"]
    assert res["overall"]["n"] == len(select_demos(views_dataset, "test"))
    # the reloaded model predicts what the trained one validated with
    with torch.no_grad():
        again = load_policy_model(load_checkpoint(run / "best.pt"), run / "best.pt")(x[None])["joints"]
        assert torch.allclose(model(x[None])["joints"], again)


def test_a_camera_the_dataset_lacks_is_one_line(train_dataset, views_dataset, tmp_path, capsys):
    """Unknown cameras and views a dataset did not record, at collect, train and evaluate: exit 2, one line."""
    line = one_line_in_process(capsys, "collect", "--cameras", "agentview,frontview", "--out", str(tmp_path / "c.hdf5"))
    assert "frontview" in line and "sideview" in line                   # names the cameras there are
    assert not (tmp_path / "c.hdf5").exists()
    line = one_line_in_process(capsys, "train", "--dataset", str(train_dataset), "--profile", "smoke",
                                  "--cameras", "agentview,sideview", "--out", str(tmp_path / "r"))
    assert "sideview" in line and "--cameras agentview,sideview" in line
    line = one_line_in_process(capsys, "train", "--dataset", str(train_dataset), "--profile", "smoke", "--depth",
                                  "--out", str(tmp_path / "r"))
    assert "depth" in line
    line = one_line_in_process(capsys, "train", "--dataset", str(views_dataset), "--cameras", "agentview,nosuch",
                                  "--out", str(tmp_path / "r"))
    assert "nosuch" in line
    line = one_line_in_process(capsys, "train", "--dataset", str(views_dataset), "--profile", "smoke", "--fusion",
                                  "attention", "--out", str(tmp_path / "r"))
    assert "--fusion attention" in line and "--cameras" in line
    run_cli("train", "--dataset", str(views_dataset), "--profile", "smoke", "--epochs", "1", "--cameras",
            "agentview,topview", "--out", str(tmp_path / "mv"), "--quiet", check=True)
    line = one_line_in_process(capsys, "evaluate", "--checkpoint", str(tmp_path / "mv" / "best.pt"),
                                  "--dataset", str(train_dataset))
    assert "topview" in line


def test_views_study_smoke(views_dataset, views_heldout, tmp_path, capsys):
    """`reproduce --study views` end to end: four models on one test set, paired against agentview alone, a
    heatmap each and the panels; a second call trains nothing again."""
    runs = tmp_path / "views"
    args = ("reproduce", "--study", "views", "--profile", "smoke", "--runs", str(runs), "--dataset",
            str(views_dataset), "--test-dataset", str(views_heldout), "--epochs", "1", "--quiet")
    first = run_cli(*args, check=True)
    index = json.loads((runs / "views.json").read_text())
    assert [r["model"] for r in index["rows"]] == ["agentview", "agentview_depth", "agentview_sideview", "all_three"]
    n = {r["pre_rate"]["4.5"]["n"] for r in index["rows"]}
    assert n == {9}                                                      # the whole test file, every model
    assert {(c["a"], c["radius"]) for c in index["comparisons"]} == {
        (r["label"], rad) for r in index["rows"][1:] for rad in ("4.5", "2.25")}
    for m in ("agentview", "agentview_depth", "agentview_sideview", "all_three"):
        assert (runs / f"heatmap_{m}.png").stat().st_size > 10_000
    assert (runs / "views_heatmaps.png").stat().st_size > 20_000
    assert "Paired against agentview alone" in (runs / "views.md").read_text()
    assert "[reproduce] training all_three" in first.stdout
    stamp = (runs / "all_three" / "best.pt").stat().st_mtime_ns      # a later call trains nothing again (below)
    bad = one_line_in_process(capsys, "reproduce", "--study", "views", "--profile", "smoke", "--runs", str(runs),
                                 "--dataset", str(views_dataset), "--test-dataset", str(views_heldout),
                                 "--epochs", "3")
    assert "--force" in bad
    # a second training seed: only the new runs train, the first seed's are kept, the means are over both
    more = run_cli(*args, "--train-seeds", "2", check=True)
    assert more.stdout.count("[reproduce] training") == 4 and "seed 1)" in more.stdout
    assert (runs / "all_three" / "best.pt").stat().st_mtime_ns == stamp
    two = json.loads((runs / "views.json").read_text())
    assert two["train_seeds"] == 2 and all(r["seeds"] == 2 for r in two["rows"])
    for r in two["rows"]:
        per = [load_results(runs / f)["overall"]["pre_rate"]["2.25"]["rate"] for f in r["results"]]
        assert r["results"][1].startswith(f"{r['model']}-seed1/")
        assert r["pre_rate"]["2.25"]["rate"] == pytest.approx(np.mean(per))
    assert len(two["seed_comparisons"]) == 6 and "held-out cells" in (runs / "views.md").read_text()
    assert "seeds agree on where" in (runs / "views.md").read_text() and all("seed_agreement" in r for r in two["rows"])
    assert all(r["sight_errors"]["along_cm"] > 0 for r in two["rows"])
    assert "belongs to --study views" in one_line_in_process(capsys, "reproduce", "--train-seeds", "2", "--runs",
                                                                str(tmp_path / "grid"))
    # attention fusion beside concatenation: only its two multi-view models train (both seeds), each is also
    # compared with the concatenation model of its cameras, and a later call without it keeps its runs
    fused = run_cli(*args, "--train-seeds", "2", "--fusion", "attention", check=True)
    assert fused.stdout.count("[reproduce] training") == 4
    att = json.loads((runs / "views.json").read_text())
    assert [r["model"] for r in att["rows"]][4:] == ["agentview_sideview_attention", "all_three_attention"]
    assert load_checkpoint_config(runs / "all_three_attention-seed1" / "best.pt")["fusion"] == "attention"
    pairs = {(c["a"], c["b"]) for c in att["seed_comparisons"]}
    assert ("agentview+sideview (attention)", "agentview+sideview") in pairs and len(att["seed_comparisons"]) == 14
    assert "agentview+sideview (attention)" in (runs / "views.md").read_text()
    assert "[reproduce] training" not in run_cli(*args, "--train-seeds", "2", check=True).stdout
    assert (runs / "all_three_attention" / "best.pt").exists()
    assert "unknown fusion" in one_line_in_process(capsys, *args, "--fusion", "gated")


def load_checkpoint_config(path: Path) -> dict:
    from workbench.train.checkpoint import load_checkpoint

    return load_checkpoint(path)["config"]["model"]


def _runs(*rows: list[int]) -> list[dict]:
    """Results of several runs on the same demos: one 0/1 list a run."""
    return [{"dataset": "t.hdf5", "split": "all", "scenes": "simple",
             "samples": [{"demo": f"demo_{i}", "success": {"2.25": bool(v)}} for i, v in enumerate(row)]}
            for row in rows]


def test_seed_statistics():
    """Over seeds: the mean of the runs' rates; with one seed the bootstrap interval is the paired one (Newcombe)
    up to resampling; runs that disagree widen it; each seed's difference is run i against run i."""
    from workbench.analysis.stats.compare import paired_difference_ci
    from workbench.analysis.stats.seeds import seed_difference, seed_rate

    rng = np.random.default_rng(3)
    a = (rng.random(300) < 0.65).astype(int)
    b = np.where(rng.random(300) < 0.7, a, rng.random(300) < 0.5).astype(int)
    one = seed_difference(_runs(a), _runs(b), "2.25")
    lo, hi = paired_difference_ci(list(a.astype(bool)), list(b.astype(bool)))
    assert one["diff"] == pytest.approx(a.mean() - b.mean())
    assert one["ci95"] == pytest.approx([lo, hi], abs=0.015)
    assert one == seed_difference(_runs(a), _runs(b), "2.25")               # the same results, the same interval
    # three runs of A: one as before, one 20 demos better, one 20 worse; B twice the same run
    better, worse = a.copy(), a.copy()
    better[np.flatnonzero(a == 0)[:20]] = 1
    worse[np.flatnonzero(a == 1)[:20]] = 0
    three = seed_difference(_runs(a, better, worse), _runs(b, b), "2.25")
    assert three["diff"] == pytest.approx(one["diff"])
    assert three["per_seed_diff"] == pytest.approx([a.mean() - b.mean(), better.mean() - b.mean()])
    assert three["ci95"][1] - three["ci95"][0] > one["ci95"][1] - one["ci95"][0] + 0.02
    r = seed_rate(_runs(a, better, worse), "2.25")
    assert r["rate"] == pytest.approx(a.mean()) and r["per_seed"][1] == pytest.approx(a.mean() + 20 / 300)
    assert r["ci95"][0] < a.mean() < r["ci95"][1] and r["sd"] == pytest.approx(20 / 300)
    with pytest.raises(WorkbenchError, match="other demos"):
        seed_rate(_runs(a, a[:-1]), "2.25")
    with pytest.raises(WorkbenchError, match="different test sets"):
        seed_difference(_runs(a), _runs(b)[:1] + [_runs(b)[0] | {"split": "test"}], "2.25")


def test_worst_cells_and_misses():
    from workbench.analysis.studies.cells import misses_in, worst_cells

    def sample(x, y, ok):
        return {"target_xyz": [x, y, 0.0], "success": {"2.25": ok}}

    # the cells cover where targets stand (x 0.09-0.33, y -0.28-0.28 m): cell (0, 0): 5 demos, 4 misses;
    # cell (4, 4): 5 demos, 1 miss; cell (2, 2): 2 demos, both missed (too few to count)
    base = {"samples": [sample(0.10, -0.27, i > 3) for i in range(5)] + [sample(0.32, 0.27, i > 0) for i in range(5)]
            + [sample(0.21, 0.0, False)] * 2}
    assert worst_cells(base, k=1) == [(0, 0)]
    assert worst_cells(base, k=3) == [(0, 0), (4, 4)]
    assert json.loads(json.dumps(worst_cells(base))) == [[0, 0], [4, 4]]      # numpy ints would not serialise
    assert misses_in(base, [(0, 0)]) == (4, 5)
    assert misses_in(base, [(0, 0), (4, 4)]) == (5, 10)


def test_seed_agreement_tells_a_failure_region_from_chance():
    """Seeds that miss in the same cells agree (r = 1), seeds whose misses trade places do not (r < 0); cells
    with too few demos are left out, and one seed has nothing to agree with."""
    from workbench.analysis.studies.cells import cell_misses, seed_agreement

    xs = (0.10, 0.21, 0.32)                       # three cells along x (y = 0), 20 demos each

    def run(misses: tuple[int, int, int], small_cell_missed: bool = False) -> dict:
        s = [{"target_xyz": [x, 0.0, 0.0], "success": {"2.25": i >= m}} for x, m in zip(xs, misses) for i in range(20)]
        return {"samples": s + [{"target_xyz": [0.10, 0.27, 0.0], "success": {"2.25": not small_cell_missed}}] * 3}

    region = run((15, 2, 5))
    assert cell_misses(region, min_n=20) == {(0, 2): (15, 20), (2, 2): (2, 20), (4, 2): (5, 20)}   # not the 3-demo cell
    assert seed_agreement([region, run((15, 2, 5), small_cell_missed=True)]) == pytest.approx(1.0)
    assert seed_agreement([region, run((2, 15, 5))]) < 0
    assert seed_agreement([region]) is None


def test_sight_errors_split_the_error_along_and_across_the_line_of_sight():
    """A camera whose eye stands at the origin: an error pointing away from it is along its sight, one at right
    angles is across, wherever the target stands."""
    from workbench.analysis.studies.cells import sight_errors

    def sample(target, error):
        t = np.array(target, dtype=float)
        return {"target_xyz": [*t, 0.08], "pred_tcp_xyz": [*(t + np.array(error)), 0.2]}

    out = sight_errors({"samples": [sample((0.3, 0.0), (0.03, 0.0)), sample((0.0, 0.2), (0.04, 0.0)),
                                    sample((0.2, 0.2), (0.0, 0.0))]}, np.zeros(2))
    assert out["along_cm"] == pytest.approx(np.sqrt(9 / 3)) and out["across_cm"] == pytest.approx(np.sqrt(16 / 3))
    diag = sight_errors({"samples": [sample((0.2, 0.2), (0.01, 0.01))]}, np.zeros(2))
    assert diag["along_cm"] == pytest.approx(np.sqrt(2)) and diag["across_cm"] == pytest.approx(0.0, abs=1e-9)


def test_the_header_remembers_the_cameras():
    """A file's header rebuilds its collection config, cameras and depth included (resume, merge, --repair and
    the recovery hint's remake command all start from it)."""
    from workbench.collect import config_from_header, header, remake_command

    cfg = CollectConfig(counts=(("simple", 2),), resolution=(96, 72), cameras=("agentview", "topview"), depth=True)
    head = header(cfg, CAT, None)
    assert config_from_header(head) == cfg
    command = remake_command(head, Path("v.hdf5"))
    assert "--cameras agentview,topview" in command and "--depth" in command
    assert "--cameras" not in remake_command(header(CollectConfig(), CAT, None), Path("c.hdf5"))


def test_agentview_frames_are_those_of_the_version_before_views(tmp_path):
    """Adding cameras changed nothing agentview renders: the first frames (the model's input) of a small
    collection hash as the previous version's did (tests/reference, written by it), so its datasets, tables and
    figures stay reproducible."""
    import hashlib

    want = json.loads((REFERENCE / "first_frames_before_views.json").read_text())["first_frames"]
    out = tmp_path / "r.hdf5"
    run_cli("collect", "--simple", "1", "--complex", "1", "--resolution", "96x72", "--seed", "0", "--out", str(out),
            "--quiet", check=True)
    with h5py.File(out) as f:
        got = {n: hashlib.sha256(f["data"][n]["obs/agentview_image"][0].tobytes()).hexdigest() for n in f["data"]}
    assert got == want
