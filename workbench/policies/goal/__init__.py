"""Goal policies, the paper's kind: from the first frame a model predicts the task (its reasoning branch, where it
has one) and the goal joints; `evaluate` scores the goal through FK, and in rollout the predicted task's scripted
approach drives the arm there. What such a policy shares lives here: its config's common part (config.py), the
training algorithm the trainer's loop runs for it (training.py), batched prediction (predict.py), loading from a
checkpoint (loading.py) and the rollout policy (rollout.py). MSRnet is one (policies/msrnet); a plug-in is another
when its model takes (B, C, H, W) frames, or (B, V, C, H, W) views, and returns {"joints": (B, 6) normalised,
"task_logits": (B, T) or None, "aux_logits": (B, T) or None}."""
