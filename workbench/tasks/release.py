"""What the tasks that set a thing down share (add_sugar, stow_spoon, place_cup): a held object let go of, and a
judge that waits for it to come to rest before it decides where it ended."""
from __future__ import annotations

from abc import abstractmethod

import numpy as np

from workbench.tasks.outcome import Judge, Outcome, seconds

OPEN, HOLD = 0.7, 0.0          # the gripper command that lets go, and the one that holds (a held object's home)
RELEASE_ABOVE = (OPEN + HOLD) / 2
REST_S = 0.15                  # a released object slower than the catalogue's rest_speed this long has come to rest


class RestJudge(Judge):
    """Watches the held object (the last body): decided once it has been let go of and has rested REST_S; the
    verdict (`placed`) is the task's own, read where it rests."""
    EVERY = 4

    def __init__(self, world, spec, cat):
        super().__init__(world, spec, cat)
        self.body = world.bodies[-1]
        self.released = False
        self.rest = 0                   # physics steps at rest since it was let go of

    def step(self) -> None:
        super().step()
        if self.t % self.EVERY:
            return
        self.released = self.released or self.world.held_body != self.body
        if not self.released:
            return
        lin, ang = self.world.bc.getBaseVelocity(self.body)
        still = float(np.linalg.norm(lin)) < self.o.rest_speed and float(np.linalg.norm(ang)) < 20 * self.o.rest_speed
        self.rest = self.rest + self.EVERY if still else 0

    def decided(self) -> bool:
        return self.released and seconds(self.rest) >= REST_S

    @abstractmethod
    def placed(self) -> tuple[bool, dict[str, float]]:
        """Whether the object is where the task wants it now, and the figures that say so."""

    def outcome(self) -> Outcome:
        ok, figures = self.placed()
        return Outcome(bool(self.decided() and ok), {"released": float(self.released), **figures})
