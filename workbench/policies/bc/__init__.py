"""Behaviour cloning: a closed-loop visuomotor policy with ACT's action chunks, told the task or not (docs/bc.md).

config.py: its variants and BCConfig; model.py: the network; data.py: every recorded frame a sample; training.py:
its session and algorithm in the trainer's loop; loading.py: from a checkpoint; rollout.py: ACT's temporal ensemble."""
from workbench.policies.bc.config import BC_VARIANTS
from workbench.policies.registry import PolicySpec

POLICY = PolicySpec(
    name="bc", title="behaviour-cloning policy",
    about="a behaviour-cloning checkpoint (bc, bc-told): a chunk of actions every step, ACT's ensemble",
    make_ref="workbench.policies.bc.rollout:BCPolicy", variants=BC_VARIANTS.names(),
    session_ref="workbench.policies.bc.training:session", load_ref="workbench.policies.bc.loading:load",
    describe_ref="workbench.policies.bc.training:describe", options_ref="workbench.policies.bc.config:BCOptions",
    needs="checkpoint")
