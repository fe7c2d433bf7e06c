"""`workbench export DATASET --format lerobot --out DIR`: a workbench file as a LeRobotDataset v3.0, written with
pyarrow, pandas and PyAV alone (LeRobot cannot be installed beside the CPU torch here; its format needs none of it).

    meta/info.json  meta/stats.json  meta/tasks.parquet  meta/episodes/chunk-000/file-000.parquet
    data/chunk-000/file-000.parquet ...   videos/observation.images.<camera>/chunk-000/file-000.mp4 ...

One episode a demo, ordered by the file's own split (train, then valid, then test, each in demo order), so that
every split is one range of episodes (`splits` in info.json); one task string a task (its instruction, from the task
registry); per frame `observation.state` (the six joint angles, named after the URDF's joints), `action` (as
recorded), `next.reward`, `next.done`, and LeRobot's `timestamp`, `frame_index`, `episode_index`, `index`,
`task_index`; every recorded camera as a video feature, its depth (where recorded) as a depth-map video. Our own
per-episode columns (`workbench/demo`, seed, scene, split, physical success, perturbation) sit beside LeRobot's in
the episodes table. The folder is written beside --out under a temporary name and renamed into place when whole.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.export import stats as st
from workbench.export.mp4 import CameraVideos

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000                 # LeRobot's: files a chunk folder
DATA_FILE_MB = 100
VIDEO_FILE_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
ROBOT_TYPE = "msrnet_6dof_arm"
SPLIT_ORDER = ("train", "valid", "test")
DEFAULTS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


@dataclass(frozen=True)
class Episode:
    demo: str
    split: str
    task: str
    meta: dict


def image_feature(camera: str) -> str:
    return f"observation.images.{camera}"


def depth_feature(camera: str) -> str:
    return f"observation.images.{camera}_depth"


def plan_episodes(f, path: Path, split: str, only_successful: bool, limit: int | None) -> tuple[list[Episode], int]:
    """The demos to export, in split order; and how many failed demos --only-successful left out."""
    from workbench.recorders.meta import demo_order
    from workbench.recorders.reading import mask_names

    present = sorted(f["data"], key=demo_order)
    placed: dict[str, str] = {}
    for name in SPLIT_ORDER:
        for d in mask_names(f, name):
            placed.setdefault(d, name)
    order = [(d, placed[d]) for s in SPLIT_ORDER for d in present if placed.get(d) == s]
    order += [(d, "unsplit") for d in present if d not in placed]
    if split != "all":
        order = [(d, s) for d, s in order if s == split]
    eps, failed = [], 0
    for d, s in order:
        g = f["data"][d]
        meta = json.loads(g.attrs["ep_meta"])
        if only_successful and (meta.get("outcome") or {}).get("success") is False:
            failed += 1
            continue
        eps.append(Episode(d, s, str(g.attrs["task_name"]), meta))
        if limit is not None and len(eps) == limit:
            break
    if not eps:
        raise WorkbenchError(f"{path}: no demos to export (split {split}"
                             + (", successful only" if only_successful else "") + ")")
    return eps, failed


def splits_of(eps: list[Episode]) -> dict[str, str]:
    """LeRobot's "start:end" episode ranges, one a split (each is contiguous: episodes are ordered by split)."""
    out: dict[str, str] = {}
    for s in dict.fromkeys(e.split for e in eps):
        idx = [i for i, e in enumerate(eps) if e.split == s]
        out[s] = f"{idx[0]}:{idx[-1] + 1}"
    return out


def export_lerobot(dataset: Path, out: Path, cameras: tuple[str, ...] | None = None, split: str = "all",
                   episodes: int | None = None, only_successful: bool = False, robot_type: str = ROBOT_TYPE,
                   progress: bool = True) -> dict[str, Any]:
    """Write the LeRobot dataset; a summary (episodes, frames, left out, codec, sizes, seconds)."""
    import time

    from workbench.arm import load_arm
    from workbench.recorders.hdf5 import verify_dataset
    from workbench.recorders.meta import DatasetMeta
    from workbench.recorders.reading import open_dataset

    t0 = time.perf_counter()
    if out.exists():
        raise WorkbenchError(f"--out {out}: exists; export writes a new folder (remove it, or pick another)")
    rep = verify_dataset(dataset)                         # every demo whole and matching its checksums first
    if not rep.ok:
        raise WorkbenchError(f"{rep.line(dataset)}; export only a file that verifies")
    meta = DatasetMeta.read(dataset)
    hz = float(meta.env_kwargs.get("record_hz", 10.0))
    if abs(hz - round(hz)) > 1e-9 or hz < 1:
        raise WorkbenchError(f"{dataset}: recorded at {hz:g} Hz; LeRobot needs a whole number of frames a second")
    fps = int(round(hz))
    have = meta.cameras
    cams = tuple(cameras or have)
    lacking = [c for c in cams if c not in have]
    if lacking:
        raise WorkbenchError(f"{dataset}: records the cameras {', '.join(have)}, not {', '.join(lacking)}")
    names = list(load_arm().names)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        with open_dataset(dataset) as f:
            eps, failed = plan_episodes(f, dataset, split, only_successful, episodes)
            summary = _write(f, eps, tmp, cams, meta.depth, fps, names, robot_type, progress)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary | {"left_out_failed": failed, "out": str(out), "seconds": time.perf_counter() - t0,
                      "hdf5_bytes": dataset.stat().st_size,
                      "bytes": sum(p.stat().st_size for p in out.rglob("*") if p.is_file())}


def _write(f, eps: list[Episode], root: Path, cams: tuple[str, ...], depth: bool, fps: int, names: list[str],
           robot_type: str, progress: bool) -> dict[str, Any]:
    from tqdm import tqdm

    from workbench.cameras import depth_key, image_key
    from workbench.tasks import TASKS

    tasks = list(dict.fromkeys(TASKS[e.task].describe() if e.task in TASKS else e.task.replace("_", " ")
                               for e in eps))
    task_index = {t: i for i, t in enumerate(tasks)}
    videos = {image_feature(c): CameraVideos(root, image_feature(c), fps, VIDEO_FILE_MB, CHUNKS_SIZE) for c in cams}
    if depth:
        videos |= {depth_feature(c): CameraVideos(root, depth_feature(c), fps, VIDEO_FILE_MB, CHUNKS_SIZE, depth=True)
                   for c in cams}
    data = DataFiles(root)
    rows, per_stats, index = [], [], 0
    for i, e in enumerate(tqdm(eps, desc="export lerobot", unit="ep", disable=not progress)):
        g = f["data"][e.demo]
        n = int(g.attrs["num_samples"])
        text = TASKS[e.task].describe() if e.task in TASKS else e.task.replace("_", " ")
        cols = {"observation.state": g["obs/joint_pos"][()].astype(np.float32),
                "action": g["actions"][()].astype(np.float32),
                "next.reward": g["rewards"][()].astype(np.float32), "next.done": g["dones"][()].astype(bool),
                "timestamp": (np.arange(n) / fps).astype(np.float32), "frame_index": np.arange(n, dtype=np.int64),
                "episode_index": np.full(n, i, np.int64), "index": np.arange(index, index + n, dtype=np.int64),
                "task_index": np.full(n, task_index[text], np.int64)}
        ep_stats = {k: st.numeric(v) for k, v in cols.items()}
        row: dict[str, Any] = {"episode_index": i, "tasks": [text], "length": n}
        row |= {f"data/{k}": v for k, v in data.add(cols).items()}
        row |= {"dataset_from_index": index, "dataset_to_index": index + n}
        for c in cams:
            frames = g[image_key(c)][()]
            key = image_feature(c)
            row |= {f"videos/{key}/{k}": v for k, v in videos[key].add(frames).items()}
            ep_stats[key] = st.image(frames[st.sample_frames(n)])
            if depth:
                dframes = g[depth_key(c)][()]
                dkey = depth_feature(c)
                row |= {f"videos/{dkey}/{k}": v for k, v in videos[dkey].add(dframes).items()}
                ep_stats[dkey] = st.image(dframes[st.sample_frames(n)], scale=1.0)
        for feat, s in ep_stats.items():
            row |= {f"stats/{feat}/{k}": v for k, v in s.items()}
        row |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                "workbench/demo": e.demo, "workbench/seed": int(g.attrs["seed"]), "workbench/scene": str(g.attrs["scene"]),
                "workbench/split": e.split, "workbench/task": e.task,
                "workbench/success": (e.meta.get("outcome") or {}).get("success"),
                "workbench/perturb": json.dumps({k: v for k, v in (e.meta.get("perturb") or {}).items()
                                                 if k != "cameras"}, sort_keys=True)}
        rows.append(row)
        per_stats.append(ep_stats)
        index += n
    data.close()
    info_videos = {k: v.close() for k, v in videos.items()}
    h, w = f["data"][eps[0].demo][image_key(cams[0])].shape[1:3]
    features = _features(names, cams, depth, (h, w), info_videos)
    _write_meta(root, rows, tasks, st.aggregate(per_stats), features, fps, splits_of(eps), robot_type, index)
    codec = next(iter(info_videos.values()))["video.codec"]
    return {"episodes": len(eps), "frames": index, "tasks": len(tasks), "codec": codec, "fps": fps}


def _features(names: list[str], cams: tuple[str, ...], depth: bool, hw: tuple[int, int], info: dict) -> dict:
    h, w = hw
    feats: dict[str, dict] = {"observation.state": {"dtype": "float32", "shape": [6], "names": names},
                              "action": {"dtype": "float32", "shape": [6], "names": names}}
    for c in cams:
        feats[image_feature(c)] = {"dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
                                   "info": info[image_feature(c)]}
        if depth:
            feats[depth_feature(c)] = {"dtype": "video", "shape": [h, w, 1], "names": ["height", "width", "channels"],
                                       "info": info[depth_feature(c)]}
    feats["next.reward"] = {"dtype": "float32", "shape": [1], "names": None}
    feats["next.done"] = {"dtype": "bool", "shape": [1], "names": None}
    feats["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    feats |= {k: {"dtype": "int64", "shape": [1], "names": None} for k in DEFAULTS[1:]}
    return feats


class DataFiles:
    """data/chunk-XXX/file-YYY.parquet: many episodes a file (one row group each), a new file at the size limit."""

    COLUMNS = ("observation.state", "action", "next.reward", "next.done", *DEFAULTS)

    def __init__(self, root: Path):
        self.root, self.chunk, self.file, self.bytes = root, 0, -1, 0
        self.writer: Any = None

    def _schema(self):
        import pyarrow as pa

        vec = pa.list_(pa.float32(), 6)
        hf = {"observation.state": {"feature": {"dtype": "float32", "_type": "Value"}, "length": 6, "_type": "List"},
              "action": {"feature": {"dtype": "float32", "_type": "Value"}, "length": 6, "_type": "List"},
              "next.reward": {"dtype": "float32", "_type": "Value"}, "next.done": {"dtype": "bool", "_type": "Value"},
              "timestamp": {"dtype": "float32", "_type": "Value"},
              **{k: {"dtype": "int64", "_type": "Value"} for k in DEFAULTS[1:]}}
        schema = pa.schema([("observation.state", vec), ("action", vec), ("next.reward", pa.float32()),
                            ("next.done", pa.bool_()), ("timestamp", pa.float32()),
                            *((k, pa.int64()) for k in DEFAULTS[1:])])
        return schema.with_metadata({"huggingface": json.dumps({"info": {"features": hf}})})

    def add(self, cols: dict[str, np.ndarray]) -> dict[str, int]:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self.writer is None or self.bytes >= DATA_FILE_MB * 2**20:
            self._next()
            self.writer = pq.ParquetWriter(self._path(), self._schema(), compression="snappy", use_dictionary=True)
        arrays = [pa.FixedSizeListArray.from_arrays(pa.array(cols[k].reshape(-1), pa.float32()), 6)
                  for k in ("observation.state", "action")]
        arrays += [pa.array(cols[k]) for k in self.COLUMNS[2:]]
        table = pa.Table.from_arrays(arrays, schema=self._schema())
        self.writer.write_table(table)
        self.bytes += table.nbytes
        return {"chunk_index": self.chunk, "file_index": self.file}

    def _next(self) -> None:
        self.close()
        self.file += 1
        if self.file >= CHUNKS_SIZE:
            self.chunk, self.file = self.chunk + 1, 0
        self._path().parent.mkdir(parents=True, exist_ok=True)
        self.bytes = 0

    def _path(self) -> Path:
        return self.root / DATA_PATH.format(chunk_index=self.chunk, file_index=self.file)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def _write_meta(root: Path, rows: list[dict], tasks: list[str], stats: dict, features: dict, fps: int,
                splits: dict[str, str], robot_type: str, frames: int) -> None:
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = root / "meta"
    (meta / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), meta / "episodes" / "chunk-000" / "file-000.parquet", compression="snappy")
    pd.DataFrame({"task_index": range(len(tasks))}, index=pd.Index(tasks, name="task")).to_parquet(meta / "tasks.parquet")
    (meta / "stats.json").write_text(json.dumps(stats, indent=4) + "\n")
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type, "total_episodes": len(rows),
            "total_frames": frames, "total_tasks": len(tasks), "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": DATA_FILE_MB, "video_files_size_in_mb": VIDEO_FILE_MB, "fps": fps,
            "splits": splits, "data_path": DATA_PATH, "video_path": VIDEO_PATH, "features": features}
    (meta / "info.json").write_text(json.dumps(info, indent=4) + "\n")
