"""What the studies collect at each profile: one table, read by the grid (Tables I-III), the data-scaling study
and the views study.

Every study of a profile collects at one resolution, and the held-out test set of each is collected with the
training collection's seed + TEST_SEED_OFFSET, so that it holds none of its demos.
"""
from __future__ import annotations

from dataclasses import dataclass

TEST_SEED_OFFSET = 1000        # the held-out test set's seed: the training collection's seed + this


@dataclass(frozen=True)
class Demos:
    """Demos per task of each scene type in one collection."""
    simple: int
    complex: int = 0

    @property
    def counts(self) -> tuple[tuple[str, int], ...]:
        """As `CollectConfig.counts` takes them; a scene type without demos is not collected."""
        return tuple((scenes, n) for scenes, n in (("simple", self.simple), ("complex", self.complex)) if n)


@dataclass(frozen=True)
class Collections:
    """One profile's row: the resolution every study collects at, then each study's demos."""
    resolution: tuple[int, int]
    grid: Demos                    # Tables I-III: the training collection
    grid_test: Demos               # and its held-out test set
    grid_simple: int | None        # simple demos per task the grid trains on (the first slots; None: all)
    scaling: tuple[int, ...]       # demos per task of the data-scaling study (empty: none)
    views: Demos                   # the views study (every camera, with depth): simple scenes alone
    views_test: Demos
    robustness: Demos              # the robustness study's training collection (clean, and its randomised twin)
    robustness_test: Demos         # its held-out set, collected clean and once under each factor
    bc: Demos = Demos(0)           # the behaviour-cloning study's training collection (simple and complex)
    bc_test: Demos = Demos(0)      # its held-out set: every policy rolled out on these scenes
    bc_counts: tuple[int, ...] = ()  # demos per task of each of its trainings (the first slots of `bc`)
    tasks: Demos = Demos(0)        # the task-count study's collection of all six tasks (simple scenes)
    tasks_test: Demos = Demos(0)   # and its held-out set


@dataclass(frozen=True)
class StudyData:
    """What a study collects into its runs folder when it is not given its files: its two rows' demos,
    its files' names, its cameras."""
    train: Demos
    test: Demos
    resolution: tuple[int, int]
    files: tuple[str, str] = ("cm.hdf5", "test.hdf5")     # the training collection's name in runs/, the held-out set's
    cameras: tuple[str, ...] | None = None                 # None: collect's own (the paper's camera)
    depth: bool = False
    tasks: tuple[str, ...] | None = None                   # None: collect's own (the paper's three)


COLLECT = {
    # smoke: the frames the smoke model reads (96 wide; it takes 96x80), not the cpu profile's 160x120 -- its studies
    # test the plumbing, and rendering is most of what their collections cost
    "smoke": Collections((96, 72), grid=Demos(6, 3), grid_test=Demos(2, 2), grid_simple=None, scaling=(),
                         views=Demos(6), views_test=Demos(2), robustness=Demos(3), robustness_test=Demos(1),
                         bc=Demos(4, 4), bc_test=Demos(1, 1), bc_counts=(2, 4), tasks=Demos(4), tasks_test=Demos(2)),
    "cpu": Collections((160, 120), grid=Demos(1000, 100), grid_test=Demos(100, 100), grid_simple=300,
                       scaling=(100, 300, 1000), views=Demos(300), views_test=Demos(100), robustness=Demos(300),
                       robustness_test=Demos(100), bc=Demos(300, 300), bc_test=Demos(100, 100), bc_counts=(100, 300),
                       tasks=Demos(150), tasks_test=Demos(50)),
    "paper": Collections((640, 480), grid=Demos(100, 40), grid_test=Demos(100, 100), grid_simple=None, scaling=(),
                         views=Demos(100), views_test=Demos(100), robustness=Demos(100), robustness_test=Demos(100),
                         bc=Demos(300, 300), bc_test=Demos(100, 100), bc_counts=(100, 300),
                         tasks=Demos(100), tasks_test=Demos(100)),
}
