"""MSRnet: output shapes, SSP shares exactly the stem, torchvision names in each branch, N(0, 0.01) init."""
from __future__ import annotations

import pytest
import torch

from workbench.errors import WorkbenchError
from workbench.models.backbones import make_backbone, stem_prefixes
from workbench.policies.msrnet.config import ModelConfig
from workbench.policies.msrnet.model import MSRnet

BACKBONES = ["inception_v3", "vgg16", "darknet53"]
LAST_STEM = {"inception_v3": "maxpool2", "vgg16": "features.9", "darknet53": "stage1"}
FIRST_BODY = {"inception_v3": "Mixed_5b", "vgg16": "features.10", "darknet53": "stage2"}


def cfg(variant="msrnet", backbone="inception_v3", **kw) -> ModelConfig:
    return ModelConfig(variant=variant, backbone=backbone, width=0.125, input_size=(128, 96), **kw)


def n_params(m: torch.nn.Module) -> int:
    return sum(p.numel() for p in m.parameters())


@pytest.mark.parametrize("backbone", BACKBONES)
@pytest.mark.parametrize("variant", ["msrnet", "msrnet-nossp", "task-specific"])
def test_output_shapes(variant, backbone):
    model = MSRnet(cfg(variant, backbone, task="stir")).train()
    out = model(torch.randn(2, 3, 96, 128))
    assert out["joints"].shape == (2, 6)
    if variant == "task-specific":
        assert out["task_logits"] is None and out["aux_logits"] is None
    else:
        assert out["task_logits"].shape == (2, 3)
        assert (out["aux_logits"] is not None) == (backbone == "inception_v3")
    model.eval()
    assert model(torch.randn(1, 3, 96, 128))["aux_logits"] is None       # aux only while training


@pytest.mark.parametrize("backbone", BACKBONES)
def test_ssp_shares_exactly_the_stem(backbone):
    ssp, nossp = MSRnet(cfg("msrnet", backbone)), MSRnet(cfg("msrnet-nossp", backbone))
    stem = sum(v.numel() for k, v in make_backbone(backbone, 3, 0.125).named_parameters()
               if k.startswith(stem_prefixes(backbone)))
    assert stem > 0
    assert n_params(nossp) - n_params(ssp) == stem
    keys = ssp.state_dict().keys()
    assert not any(k.startswith(tuple("reasoning_branch." + p for p in stem_prefixes(backbone))) for k in keys)
    assert any(k.startswith(tuple("feature_branch." + p for p in stem_prefixes(backbone))) for k in keys)
    # the reasoning body's input is the very tensor the shared stem produced (without SSP it is not)
    for model, shared in ((ssp, True), (nossp, False)):
        seen = {}
        stem_out = model.feature_branch.get_submodule(LAST_STEM[backbone])
        body_in = model.reasoning_branch.get_submodule(FIRST_BODY[backbone])
        h1 = stem_out.register_forward_hook(lambda m, i, o: seen.__setitem__("stem", o))
        h2 = body_in.register_forward_pre_hook(lambda m, i: seen.__setitem__("body", i[0]))
        model.eval()(torch.randn(1, 3, 96, 128))
        h1.remove()
        h2.remove()
        assert (seen["body"] is seen["stem"]) == shared


def test_branch_names_are_torchvisions():
    model = MSRnet(cfg("msrnet-nossp"))
    names = {k.split(".", 1)[1] for k in model.state_dict() if k.startswith("reasoning_branch.")}
    tv = set(make_backbone("inception_v3", 3, 0.125, aux=True).state_dict())
    assert names == tv


def test_control_module_is_five_fc_layers_initialised_n001():
    torch.manual_seed(0)
    model = MSRnet(ModelConfig(width=0.25))
    linears = [m for m in model.control if isinstance(m, torch.nn.Linear)]
    assert len(linears) == 5 and linears[0].in_features == 3 + model.feature_branch.num_features
    assert linears[-1].out_features == 6
    w = torch.cat([m.weight.detach().flatten() for m in linears])
    assert abs(float(w.std()) - 0.01) < 0.001 and abs(float(w.mean())) < 0.001
    assert MSRnet(ModelConfig(width=1.0)).feature_branch.num_features == 2048      # the fea-embedding


@pytest.mark.parametrize("bad, match", [
    ({"variant": "resnet"}, "unknown variant"),
    ({"backbone": "alexnet"}, "unknown backbone"),
    ({"variant": "task-specific"}, "needs --task"),
])
def test_bad_configs(bad, match):
    with pytest.raises(WorkbenchError, match=match):
        MSRnet(ModelConfig(**bad))


@pytest.mark.parametrize("backbone", BACKBONES)
def test_the_fast_layout_changes_neither_names_nor_outputs(backbone):
    """Channels-last (what training and evaluation use) is a memory order, not another model: the same
    parameter names and values, the same joints and logits within float rounding, in training and eval mode."""
    from workbench.device import fast_layout

    torch.manual_seed(0)
    plain = MSRnet(cfg("msrnet", backbone))
    fast = fast_layout(MSRnet(cfg("msrnet", backbone)))
    fast.load_state_dict(plain.state_dict())
    assert list(fast.state_dict()) == list(plain.state_dict())
    convs = [p for p in fast.parameters() if p.dim() == 4]
    assert convs and all(p.is_contiguous(memory_format=torch.channels_last) for p in convs)
    x = torch.randn(3, 3, 96, 128)
    for mode in ("train", "eval"):
        getattr(plain, mode)(), getattr(fast, mode)()
        torch.manual_seed(1)
        a = plain(x)
        torch.manual_seed(1)                                  # the same dropout masks (VGG16's head)
        b = fast(x)
        assert torch.allclose(a["joints"], b["joints"], atol=1e-5)
        assert torch.allclose(a["task_logits"], b["task_logits"], atol=1e-4)
