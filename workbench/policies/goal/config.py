"""What a goal policy's config holds beyond every policy's: the task a one-task model learns, RGB-D views, the
init of its new layers. MSRnet's ModelConfig is one; a plug-in goal policy's config is another."""
from __future__ import annotations

from dataclasses import dataclass

from workbench.errors import WorkbenchError
from workbench.policies.config import PolicyConfig


@dataclass
class GoalConfig(PolicyConfig):
    task: str | None = None                      # the one task of a one-task model
    init_std: float = 0.01                       # the paper's N(0, 0.01) for new layers
    depth: bool = False                          # RGB-D input: depth as a fourth channel of every view

    @property
    def in_channels(self) -> int:
        return 4 if self.depth else 3

    @property
    def own_task(self) -> str | None:
        """The one task a one-task model learns and is scored on; None for a multi-task model."""
        return None

    def validate(self) -> None:
        if not self.cameras or len(set(self.cameras)) != len(self.cameras):
            raise WorkbenchError(f"a model needs distinct cameras, got {list(self.cameras)}")
