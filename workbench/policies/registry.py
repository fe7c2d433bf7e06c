"""Every policy the workbench knows, by name: its own (expert, replay, msrnet, bc) and any installed package's.

LeRobot's `policies/<name>/` found by a factory from the name, robomimic's `@register_algo_factory_func`: a policy is
one folder (or module) holding its config, its model, what the trainer's loop calls, its `act`/`reset` for rollout
and how it is loaded from a checkpoint, registered once as a `PolicySpec`. `workbench train --variant`, `workbench
evaluate` and `workbench rollout --policy` take their choices from here. A package of one's own declares

    [project.entry-points."workbench.policies"]
    my_policy = "my_pkg.policy:POLICY"           # a PolicySpec

and, once installed, trains, evaluates and rolls out with no change to the workbench (tests/plugin_policy shows one).
A spec names its parts as "module:attribute" strings, imported when first called: listing the policies (the CLI's
--help) imports no simulator, and a part that cannot be imported fails where it is used, in one line.
"""
from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from workbench.errors import WorkbenchError
from workbench.registry import broken, plugin_fault, plugins, resolve

ENTRY_POINTS = "workbench.policies"
BUILT_IN = ("expert", "replay", "msrnet", "bc")         # modules workbench.policies.<name>, each with a POLICY
DEFAULT_OWNER = "msrnet"      # a checkpoint's config["model"] without a "policy" key: MSRnet's, which predate the key
NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")


@dataclass(frozen=True)
class PolicySpec:
    """What the workbench needs of one policy. Each `*_ref` is "module:attribute", imported when it is used.

    - title, about: its name in messages, and a line for --help

    - make_ref: (env, checkpoint=, actions=, device=, precision=) -> an object with reset() and act(obs): rollout's
    - variants: the `train --variant` names this policy trains as (none: it is not trained here, e.g. the expert)
    - session_ref: (TrainConfig) -> trainer.Session, the algorithm included: what `train` runs for those variants
    - load_ref: (checkpoint dict, path) -> the model, checked (arm, tasks, input size, finite weights)
    - config_ref, model_ref: the config class (from_dict) and the network class (taking that config) that rebuild
      the model: what a goal policy's loader (policies/goal/loading.py) needs
    - describe_ref: (train's result, variant, out) -> train's closing line
    - options_ref: a dataclass of the policy's own training options (profiles.flag fields): `train` gets a flag per
      field, and the run's TrainConfig.options holds those given
    - goal: the model predicts the task and the goal joints from the first frame (the paper's kind): `evaluate`
      scores it through FK and rollout drives its plan (policies/goal); otherwise rollout alone judges it
    - needs: "checkpoint", "dataset" or None: what `rollout --policy NAME` must be given
    """
    name: str
    title: str                  # what the messages call it: "MSRnet", "behaviour-cloning policy"
    about: str
    make_ref: str
    variants: tuple[str, ...] = ()
    session_ref: str | None = None
    load_ref: str | None = None
    config_ref: str | None = None
    model_ref: str | None = None
    describe_ref: str | None = None
    options_ref: str | None = None
    goal: bool = False
    needs: str | None = None

    def make(self, env, **kw) -> Any:
        return resolve(self.make_ref)(env, **kw)

    def session(self, cfg) -> Any:
        if self.session_ref is None:
            raise WorkbenchError(f"policy {self.name!r} is not trained here")
        return resolve(self.session_ref)(cfg)

    def load(self, ck: dict, path) -> Any:
        if self.load_ref is None:
            raise WorkbenchError(f"{path}: policy {self.name!r} has no checkpoint to load")
        return resolve(self.load_ref)(ck, path)

    def options(self) -> type | None:
        return resolve(self.options_ref) if self.options_ref else None

    def describe(self, result: dict, variant: str, out) -> str:
        return resolve(self.describe_ref)(result, variant, out) if self.describe_ref else f"trained {variant}; wrote {out}"


class PolicyRegistry:
    """name -> PolicySpec, in registration order: the built-in ones, then the entry points, read on first use."""

    def __init__(self) -> None:
        self._specs: dict[str, PolicySpec] = {}
        self._loaded = False

    def register(self, spec: PolicySpec) -> PolicySpec:
        if not isinstance(spec, PolicySpec):
            raise WorkbenchError(f"register_policy takes a PolicySpec, got {spec!r}")
        if not NAME.match(spec.name):
            raise WorkbenchError(f"a policy's name must be lower-case letters, digits, - and _, got {spec.name!r}")
        if spec.name in self._specs:
            if self._specs[spec.name] == spec:
                return spec
            raise WorkbenchError(f"policy {spec.name!r} is registered twice")
        taken = {v: s.name for s in self._specs.values() for v in s.variants}
        clash = next((v for v in spec.variants if v in taken), None)
        if clash is not None:
            raise WorkbenchError(f"policy {spec.name!r}: variant {clash!r} is policy {taken[clash]!r}'s already")
        self._specs[spec.name] = spec
        return spec

    def load(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for name in BUILT_IN:
            self.register(resolve(f"workbench.policies.{name}:POLICY"))
        for ep, obj in plugins(ENTRY_POINTS, "policy"):
            try:
                self.register(obj)
            except WorkbenchError as e:
                broken(ENTRY_POINTS, ep, "policy", str(e))

    def get(self, name: str) -> PolicySpec:
        self.load()
        if name not in self._specs:
            fault = plugin_fault(ENTRY_POINTS, name)
            raise WorkbenchError(f"policy {name!r} is not available: {fault}" if fault else
                                 f"unknown policy {name!r} (choose from {', '.join(self._specs)})")
        return self._specs[name]

    def __contains__(self, name: object) -> bool:
        self.load()
        return name in self._specs

    def __iter__(self) -> Iterator[str]:
        self.load()
        return iter(list(self._specs))

    def specs(self) -> list[PolicySpec]:
        self.load()
        return list(self._specs.values())

    def variants(self) -> dict[str, PolicySpec]:
        """Every `train --variant` name -> the policy that trains it, in registration order."""
        return {v: s for s in self.specs() for v in s.variants}

    def for_variant(self, variant: str) -> PolicySpec:
        found = self.variants()
        if variant not in found:
            raise WorkbenchError(f"unknown variant {variant!r} (choose from {', '.join(found)})")
        return found[variant]

    def owner(self, model_config: dict) -> PolicySpec:
        """The policy a checkpoint's config["model"] belongs to (its "policy" key; MSRnet's without one)."""
        name = model_config.get("policy", DEFAULT_OWNER) if isinstance(model_config, dict) else None
        if not isinstance(name, str) or name not in self:
            raise WorkbenchError(f"a checkpoint of policy {name!r}, which is not installed here (installed: {', '.join(self)})")
        return self.get(name)


POLICIES = PolicyRegistry()
register_policy: Callable[[PolicySpec], PolicySpec] = POLICIES.register
