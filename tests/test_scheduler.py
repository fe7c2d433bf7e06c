"""The grid's trainings side by side: dependencies honoured, a failed run named in one line, the others kept."""
import json

import pytest

from workbench.analysis.studies.scheduler import LOG, Job, Resources, run_jobs
from workbench.errors import WorkbenchError
from workbench.train.config import TrainConfig

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


def jobs(dataset, root):
    cfg = dict(dataset=str(dataset), profile="smoke", epochs=1, scenes="simple")
    return [Job("base", TrainConfig(out=str(root / "base"), **cfg), what="base"),
            Job("broken", TrainConfig(out=str(root / "broken"), variant="no-such-variant", **cfg), what="broken"),
            Job("finetune", TrainConfig(out=str(root / "finetune"), init_from=str(root / "base" / "best.pt"),
                                        **(cfg | {"scenes": "complex"})), after="base", what="finetune"),
            Job("after_broken", TrainConfig(out=str(root / "after_broken"), **cfg), after="broken", what="x")]


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_side_by_side_runs_honour_dependencies_and_name_the_failed_run(train_dataset, tmp_path, backend):
    if backend == "ray":
        pytest.importorskip("ray", reason="Ray is the optional extra `.[ray]` (make test installs it)")
    said = []
    with pytest.raises(WorkbenchError) as info:
        run_jobs(jobs(train_dataset, tmp_path), Resources(backend, parallel=2), progress=False, log=said.append)
    line = str(info.value)
    assert "\n" not in line and "run broken failed" in line and "no-such-variant" in line
    assert str(tmp_path / "broken" / LOG) in line and "not started: after_broken" in line
    assert "error:" in (tmp_path / "broken" / LOG).read_text()
    # the independent run and the one that waited for it finished; the failed run's dependant never started
    for name in ("base", "finetune"):
        assert (tmp_path / name / "done.json").exists(), name
    assert not (tmp_path / "after_broken").exists()
    order = [s for s in said if s.startswith("[reproduce] training")]
    assert order.index(next(s for s in order if "finetune" in s)) > 0
    assert any("base: trained" in s for s in said)
    # the same call again skips what is finished and fails the same way
    again = []
    with pytest.raises(WorkbenchError, match="run broken failed"):
        run_jobs(jobs(train_dataset, tmp_path), Resources(backend, parallel=2), progress=False, log=again.append)
    assert "[reproduce] base: done already" in again and "[reproduce] finetune: done already" in again
    assert json.loads((tmp_path / "base" / "done.json").read_text())["train_demos"] > 0


def test_resources_are_checked():
    for bad, match in ((Resources("dask"), "unknown backend"), (Resources(address="auto"), "needs --backend ray"),
                       (Resources(gpus_per_run=1), "needs --backend ray")):
        with pytest.raises(WorkbenchError, match=match):
            bad.validate()


def test_the_costliest_ready_job_starts_first():
    """Longest-processing-time order: side by side, a long run started last would end alone on one core."""
    from workbench.analysis.studies.scheduler import _ready

    js = [Job("small", None, cost=1), Job("big", None, cost=9), Job("tie_a", None, cost=3),
          Job("tie_b", None, cost=3), Job("waits", None, after="big", cost=100)]
    assert [j.name for j in _ready(js, set(), set(), set())] == ["big", "tie_a", "tie_b", "small"]
    assert [j.name for j in _ready(js, {"big"}, {"big"}, set())] == ["waits", "tie_a", "tie_b", "small"]
    assert "waits" not in [j.name for j in _ready(js, set(), {"big"}, {"big"})]      # its start failed
