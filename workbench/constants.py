"""Names and numbers that more than one layer reads, in one home that imports nothing (LeRobot's
utils/constants.py): a network, the simulator and the task registry all take them from here, so that none of them
has to import another for a constant."""
from __future__ import annotations

PAPER_TASKS = ("pour", "take_spoon", "stir")     # the paper's three, tasks 1..3: every command's default task set
PHYSICS_HZ = 240                                 # the simulator's step rate (world.py sets it; the judges count in it)
FRAME_SIDES = (16, 4096)                         # pixels a frame side may have (collect, the environments, rollout)
CONTROL_HZ = (0.5, float(PHYSICS_HZ))            # record / control rates: at least one action in 2 s, at most one a physics step
