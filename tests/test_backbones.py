"""Backbones: torchvision's names and shapes, the reference logits, the stem/body cut, 640x480 input."""
from __future__ import annotations

import json

import pytest
import torch

from tests.helpers import REFERENCE
from workbench.errors import WorkbenchError
from workbench.models.backbones import load_imagenet, make_backbone, torchvision_reference
from workbench.models.darknet import Darknet53

SD_FILES = {"inception_v3": "torchvision_inception_v3_state_dict.json", "vgg16": "torchvision_vgg16_state_dict.json"}


def reference(name: str) -> dict:
    path = REFERENCE / SD_FILES[name]
    if not path.exists():
        pytest.fail(f"reference data missing: {REFERENCE}")
    return json.loads(path.read_text())


def fill(model: torch.nn.Module, names) -> None:
    """The deterministic fill the reference logits were made with (tests/reference/README.md), in the JSON's order."""
    g = torch.Generator().manual_seed(0)
    sd = model.state_dict()
    with torch.no_grad():
        for name in names:
            t = sd[name]
            if name.endswith("num_batches_tracked"):
                continue
            if name.endswith("running_var"):
                t.copy_(1.0 + torch.rand(t.shape, generator=g, dtype=torch.float64).float())
            else:
                t.copy_((torch.randn(t.shape, generator=g, dtype=torch.float64) * 0.05).float())


@pytest.mark.parametrize("name", SD_FILES)
def test_state_dict_names_and_shapes_are_torchvisions(name):
    ref = reference(name)
    sd = make_backbone(name, 1000, aux=True).state_dict()
    assert list(sd) == list(ref)
    assert {k: list(v.shape) for k, v in sd.items()} == ref


@pytest.mark.parametrize("name", SD_FILES)
def test_reference_logits(name):
    ref = reference(name)
    logits = json.loads((REFERENCE / "torchvision_reference_logits.json").read_text())[name]
    model = make_backbone(name, 1000, aux=True).eval()
    fill(model, ref)
    x = eval(logits["input"], {"torch": torch})
    with torch.no_grad():
        out = model(x)
    want = torch.tensor(logits["logits"])
    scale = want.abs().max()
    assert out.shape == want.shape
    assert torch.allclose(out / scale, want / scale, rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize("name", ["inception_v3", "vgg16", "vgg16_bn", "darknet53"])
def test_stem_body_cut_rebuilds_the_network(name):
    torch.manual_seed(0)
    model = make_backbone(name, 10, width=0.25).eval()
    x = torch.randn(2, 3, 160, 200)
    with torch.no_grad():
        whole = model(x)
        feats, _ = model.body(model.stem(x))
        head = model.head if name.startswith("vgg") else model.fc
        cut = head(feats)
    assert torch.equal(whole, cut)


@pytest.mark.parametrize("name", ["inception_v3", "vgg16", "vgg16_bn", "darknet53"])
def test_accepts_640x480(name):
    model = make_backbone(name, 3, width=0.125).eval()
    with torch.no_grad():
        stem = model.stem(torch.zeros(1, 3, 480, 640))
        feats, _ = model.body(stem)
    assert stem.shape[1] == model.stem_channels
    assert feats.shape == (1, model.num_features)


def test_darknet53_is_yolov3s_backbone():
    model = Darknet53(width=1.0)
    convs = [m for m in model.modules() if isinstance(m, torch.nn.Conv2d)]
    assert len(convs) == 52
    assert model.num_features == 1024
    assert [len(s) - 1 for s in (model.stage1, model.stage2, model.stage3, model.stage4, model.stage5)] == [1, 2, 8, 8, 4]


def test_pretrained_file_loads_strictly_and_bad_names_are_refused(tmp_path):
    ref = reference("vgg16")
    model = make_backbone("vgg16", 1000)
    fill(model, ref)
    good = tmp_path / "vgg16-397923af.pth"
    torch.save(model.state_dict(), good)
    state = load_imagenet("vgg16", good)
    assert all(torch.equal(state[k], v) for k, v in model.state_dict().items())
    renamed = {k.replace("features", "feats"): v for k, v in model.state_dict().items()}
    bad = tmp_path / "renamed.pth"
    torch.save(renamed, bad)
    with pytest.raises(WorkbenchError, match="do not fit"):
        load_imagenet("vgg16", bad)
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(WorkbenchError, match="not a readable"):
        load_imagenet("vgg16", junk)


def test_vgg16_at_init_tells_images_apart():
    """VGG16 has no BatchNorm to rescale its signal: under PyTorch's default init every image gave the same
    features (spread across images 1e-5 of their size) and a VGG16 trained from scratch learnt the global mean."""
    torch.manual_seed(0)
    model = make_backbone("vgg16", 3, width=0.25).eval()
    with torch.no_grad():
        feats, _ = model.body(model.stem(torch.randn(4, 3, 120, 160)))
    assert feats.std(dim=0).mean() > 1e-2 * feats.abs().mean()


def test_vgg16_convolutions_start_as_torchvision_initialises_them():
    torch.manual_seed(0)
    conv = make_backbone("vgg16", 3).features[2]                    # 64 -> 64, 3x3
    expected = (2.0 / (conv.out_channels * 9)) ** 0.5               # Kaiming normal, fan_out, ReLU
    assert abs(conv.weight.std().item() / expected - 1) < 0.05
    assert not conv.bias.any()


def test_vgg16_bn_is_torchvisions_vgg16_bn_read_out_by_pooling():
    """An ImageNet file for `vgg16_bn` must fit torchvision's vgg16_bn (vgg16_bn-6c64b313.pth): the plain VGG16's
    convolutions and classifier, each convolution followed by a BatchNorm, so every later `features` index
    shifts. The backbone keeps those `features` names and reads them out by global pooling (no fc6/fc7)."""
    plain = reference("vgg16")
    sd = torchvision_reference("vgg16_bn").state_dict()
    convs = [0, 3, 7, 10, 14, 17, 20, 24, 27, 30, 34, 37, 40]            # torchvision's make_layers(batch_norm=True)
    plain_convs = sorted({int(k.split(".")[1]) for k in plain if k.startswith("features.")})
    want = {}
    for i, j in zip(convs, plain_convs):
        want |= {f"features.{i}.weight": plain[f"features.{j}.weight"], f"features.{i}.bias": plain[f"features.{j}.bias"]}
        c = plain[f"features.{j}.weight"][0]
        want |= {f"features.{i + 1}.{p}": [c] for p in ("weight", "bias", "running_mean", "running_var")}
        want[f"features.{i + 1}.num_batches_tracked"] = []
    want |= {k: v for k, v in plain.items() if k.startswith("classifier.")}
    assert {k: list(v.shape) for k, v in sd.items()} == want and len(sd) == 97
    model = make_backbone("vgg16_bn", 3, width=0.25)
    own = model.state_dict()
    assert [k for k in own if k.startswith("features.")] == [k for k in sd if k.startswith("features.")]
    assert [k for k in own if not k.startswith("features.")] == ["fc.weight", "fc.bias"]
    assert model.num_features == 128 and model.stem_layers == 14
    assert isinstance(model.features[model.stem_layers - 1], torch.nn.MaxPool2d)
    assert sum(isinstance(m, torch.nn.MaxPool2d) for m in model.features[:model.stem_layers]) == 2


def test_a_vgg16_bn_imagenet_file_gives_its_convolutions_and_nothing_else(tmp_path, monkeypatch):
    """torchvision's whole vgg16_bn is checked strictly, then only its `features` are carried over (at a
    reduced width here, so that the file is small: the check and the copy do not depend on the width)."""
    import workbench.models.backbones as backbones
    from workbench.models.vgg import VGG16

    monkeypatch.setattr(backbones, "torchvision_reference",
                        lambda name: VGG16(num_classes=1000, width=0.25, batch_norm=True, pooled=False))
    torch.manual_seed(1)
    source = VGG16(num_classes=1000, width=0.25, batch_norm=True, pooled=False)
    with torch.no_grad():
        for m in source.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-1, 1)
    path = tmp_path / "vgg16_bn-6c64b313.pth"
    torch.save(source.state_dict(), path)
    target = make_backbone("vgg16_bn", 3, width=0.25)
    fc_before = target.fc.weight.clone()
    n = backbones.transfer(target, load_imagenet("vgg16_bn", path))
    assert n == 13 * 2 + 13 * 5                                       # every convolution and BatchNorm
    assert all(torch.equal(v, source.state_dict()[k]) for k, v in target.state_dict().items() if k.startswith("features."))
    assert torch.equal(target.fc.weight, fc_before)
    torch.save({k: v for k, v in source.state_dict().items() if not k.startswith("classifier.")}, path)
    with pytest.raises(WorkbenchError, match="do not fit"):            # a file without fc6-fc8 is not torchvision's
        load_imagenet("vgg16_bn", path)
