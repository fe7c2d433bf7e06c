"""A workbench dataset in other tools' formats: `workbench export DATASET --format lerobot --out DIR` writes a
LeRobotDataset v3.0 (lerobot.py), so that the demos collected here train in LeRobot and come back to be scored
with `workbench rollout`."""
from __future__ import annotations

FORMATS = ("lerobot",)
