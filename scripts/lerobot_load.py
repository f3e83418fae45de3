"""Load an exported dataset with LeRobot itself and print what it read, as JSON.

Runs under the optional LeRobot environment (scripts/lerobot_venv.sh makes ``.venv-lerobot``: LeRobot
0.4.4 with the torch it supports), not the project's: it imports only LeRobot, so it checks our
export against the reader users have, not against our own reading of the format.

    .venv-lerobot/bin/python scripts/lerobot_load.py DATASET_ROOT [--index 0 --index 25 ...]

A v2.1 dataset (what openpi reads) is first converted by LeRobot's own v2.1 -> v3.0 converter
(``lerobot.datasets.v30.convert_dataset_v21_to_v30``, which reads it with LeRobot's v2.1 loaders),
on a copy, nothing pushed anywhere, then loaded.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("root", help="the dataset folder (meta/info.json inside)")
    p.add_argument("--index", type=int, action="append", default=[], help="a frame to read (repeatable)")
    p.add_argument("--repo-id", default="local/egohumanoid")
    a = p.parse_args(argv)
    root = Path(a.root)
    version = json.loads((root / "meta" / "info.json").read_text())["codebase_version"]
    tmp = None
    if version == "v2.1":
        from lerobot.datasets.v30.convert_dataset_v21_to_v30 import convert_dataset

        tmp = Path(tempfile.mkdtemp(prefix="lerobot_v21_"))
        shutil.copytree(root, tmp / "local" / "ds")
        convert_dataset("local/ds", root=tmp, push_to_hub=False)
        root = tmp / "local" / "ds"
    try:
        return _load(a, root, version)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _load(a, root: Path, version: str) -> int:
    import lerobot
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(a.repo_id, root=root, video_backend="pyav")
    out = {
        "lerobot": lerobot.__version__,
        "exported_as": version,
        "codebase_version": ds.meta.info.get("codebase_version"),
        "num_episodes": ds.num_episodes,
        "num_frames": len(ds),
        "fps": ds.fps,
        "features": sorted(ds.features),
        "frames": [],
    }
    for i in a.index:
        item = ds[i]
        f = {
            "index": i,
            "task": item.get("task"),
            "episode_index": int(item["episode_index"]),
            "action": [float(x) for x in item["action"].reshape(-1)],
        }
        for k, v in item.items():
            if k.startswith("observation.images."):
                f[k] = {"shape": list(v.shape), "mean": float(v.float().mean())}
        out["frames"].append(f)
    json.dump(out, sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
