"""Evaluation: a checkpoint's predictions scored the paper's way through FK (evaluate.py, scoring.py), in closed loop
in PyBullet (closed_loop.py), beside the per-task-mean floor (floor.py); the results file (results.py, which needs
no torch to read); the paper's criterion against physical success (proxy.py)."""
