"""The success criteria at and around each radius and height condition."""
from __future__ import annotations

import numpy as np
import pytest

from workbench.analysis.eval.criteria import success
from workbench.errors import WorkbenchError

TARGET = np.array([0.2, -0.1, 0.09])


@pytest.mark.parametrize("task", ["pour", "stir"])
def test_cup_tasks_need_xy_inside_and_tcp_above_rim(task):
    r = 0.045
    assert success(task, TARGET + [0.0449, 0, 0.05], TARGET, 0.09, r)
    assert not success(task, TARGET + [0.0451, 0, 0.05], TARGET, 0.09, r)
    assert success(task, TARGET + [0.03, -0.03, 0.01], TARGET, 0.09, r)       # 4.24 cm diagonal
    assert not success(task, TARGET + [0.0, 0.0, 0.0], TARGET, 0.09, r)       # at the rim is not above it
    assert not success(task, TARGET + [0.0, 0.0, -0.01], TARGET, 0.09, r)
    assert success(task, TARGET + [0.02, 0, 0.05], TARGET, 0.09, 0.0225)
    assert not success(task, TARGET + [0.023, 0, 0.05], TARGET, 0.09, 0.0225)


def test_take_spoon_needs_xy_inside_and_tcp_not_above_spoon():
    grasp = np.array([0.25, 0.05, 0.006])
    assert success("take_spoon", grasp, grasp, 0.012, 0.0225)
    assert success("take_spoon", grasp + [0, 0, 0.006], grasp, 0.012, 0.0225)   # level with the top
    assert not success("take_spoon", grasp + [0, 0, 0.0061], grasp, 0.012, 0.0225)
    assert not success("take_spoon", grasp + [0, 0.0226, 0], grasp, 0.012, 0.0225)
    assert success("take_spoon", grasp + [0, 0.0226, 0], grasp, 0.012, 0.045)


def test_batched():
    tcps = np.array([TARGET + [0.01, 0, 0.02], TARGET + [0.05, 0, 0.02], TARGET + [0.01, 0, -0.02]])
    assert success("pour", tcps, TARGET, 0.09, 0.045).tolist() == [True, False, False]


def test_unknown_task():
    with pytest.raises(WorkbenchError, match="unknown task 'juggle'"):      # one line, naming the tasks there are
        success("juggle", TARGET, TARGET, 0.0, 0.01)
