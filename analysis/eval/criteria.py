"""The paper's success criteria (section IV), as analysis uses them: each task owns its criterion
(`Task.success`, in workbench/tasks/); this module only names them for evaluation and the tests.

pour, stir: TCP xy within r of the rim centre and TCP above the rim.
take_spoon: TCP xy within r of the grasp point and TCP not higher than the spoon's top.
"""
from __future__ import annotations

from workbench.tasks import distance_xy, get_task, score, success


def height_ok(task: str, tcp_z, height_ref):
    return get_task(task).height_ok(tcp_z, height_ref)


__all__ = ["distance_xy", "height_ok", "score", "success"]
