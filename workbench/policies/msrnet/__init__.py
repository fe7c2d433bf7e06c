"""MSRnet and the paper's baselines (Table I's variants, Table III's backbones): a goal policy (policies/goal).

config.py: its variants and ModelConfig; model.py: the network; training.py: its config and model for a run; the
loss, validation, loading and rollout are the goal policies'."""
from workbench.policies.msrnet.config import VARIANTS
from workbench.policies.registry import PolicySpec

POLICY = PolicySpec(
    name="msrnet", title="MSRnet", about="MSRnet (or a baseline) from its checkpoint: predicts the task and goal, then plays the plan",
    make_ref="workbench.policies.goal.rollout:GoalPolicy", variants=VARIANTS.names(),
    session_ref="workbench.policies.msrnet.training:session", load_ref="workbench.policies.goal.loading:load",
    config_ref="workbench.policies.msrnet.config:ModelConfig", model_ref="workbench.policies.msrnet.model:MSRnet",
    describe_ref="workbench.policies.goal.training:describe", goal=True, needs="checkpoint")
