"""LeRobot v2.1 export: layout, metadata, read-back, norm stats rule, atomic write, --force."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("av")

import pyarrow.parquet as pq  # noqa: E402

from egohumanoid import spec  # noqa: E402
from egohumanoid.cli import main as cli_main  # noqa: E402
from egohumanoid.formats import lerobot, lerobot_core  # noqa: E402
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate  # noqa: E402
from egohumanoid.formats.video import VideoFrames, write_mp4  # noqa: E402

SCRIPT = (Segment(1.0), Segment(2.0, vx=0.35), Segment(1.5, grasp=(0.0, 1.0)), Segment(0.5))


@pytest.fixture(scope="module")
def episodes(tmp_path_factory):
    d = tmp_path_factory.mktemp("exp")
    h5 = d / "human1.hdf5"
    generate(h5, SyntheticConfig(seed=5, script=SCRIPT))
    write_mp4(d / "human1.mp4", (np.full((54, 96, 3), i % 250, np.uint8) for i in range(5 * 30 + 10)), 30)
    out = d / "aligned"
    assert cli_main(["align", "actions", str(h5), "--out", str(out), "--jobs", "1"]) == 0
    items = [out / "human1.npz"]
    try:
        pytest.importorskip("lcm")
        from egohumanoid.formats.synthetic_robot import generate_robot_log

        generate_robot_log(d / "robot1.lcm", script=((1.0, 0.2, 0, 0, 0, 1), (1.0, 0, 0, 0.3, 0, 0)))
        assert cli_main(["align", "actions", str(d / "robot1.lcm"), "--out", str(out), "--jobs", "1"]) == 0
        items.append(out / "robot1.npz")
    except pytest.skip.Exception:
        pass
    return d, items


def test_export_layout_and_read_back(episodes, tmp_path):
    d, items = episodes
    ds = tmp_path / "ds"
    rc = cli_main(["export", "lerobot", *map(str, items), "--out", str(ds), "--task", "walk and grasp"])
    assert rc == 0
    info = json.loads((ds / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v2.1" and info["fps"] == 20 and info["total_episodes"] == len(items)
    f = info["features"]
    assert f["action"]["shape"] == [18] and f["action"]["names"] == list(spec.ACTION_NAMES)
    assert f["observation.images.ego"]["dtype"] == "video" and f["observation.images.ego"]["shape"] == [224, 224, 3]
    assert f["observation.images.ego"]["info"]["video.pix_fmt"] == "rgb24"  # lossless (formats/video.py)
    for k in ("timestamp", "frame_index", "episode_index", "index", "task_index", "source"):
        assert k in f
    tasks = [json.loads(x) for x in (ds / "meta" / "tasks.jsonl").read_text().splitlines()]
    assert tasks == [{"task_index": 0, "task": "walk and grasp"}]
    eps = [json.loads(x) for x in (ds / "meta" / "episodes.jsonl").read_text().splitlines()]
    t = pq.read_table(ds / "data" / "chunk-000" / "episode_000000.parquet")
    assert t.num_rows == eps[0]["length"]
    assert set(t.column("source").to_pylist()) == {"human"}
    acts = np.asarray(t.column("action").to_pylist(), np.float32)
    from egohumanoid.align import AlignedEpisode

    assert np.array_equal(acts, AlignedEpisode.load(items[0]).actions)
    assert np.allclose(np.diff(np.asarray(t.column("timestamp"))), 0.05, atol=1e-6)
    with VideoFrames(
        ds / "videos" / "chunk-000" / "observation.images.ego" / "episode_000000.mp4", recording_t0_ns=0
    ) as v:
        assert len(v) == eps[0]["length"]
        frames = list(v.frames([0, 40]))
        assert frames[0].shape == (224, 224, 3)
        # the human frame for step 40 (2 s at 30 fps -> frame 60) carries gray level 60
        assert abs(int(frames[1].mean()) - 60) <= 3
    st = [json.loads(x) for x in (ds / "meta" / "episodes_stats.jsonl").read_text().splitlines()]
    assert np.array(st[0]["stats"]["observation.images.ego"]["mean"]).shape == (3, 1, 1)
    agg = json.loads((ds / "meta" / "stats.json").read_text())
    assert agg["action"]["count"] == [sum(e["length"] for e in eps)]
    if len(items) > 1:
        t1 = pq.read_table(ds / "data" / "chunk-000" / "episode_000001.parquet")
        assert set(t1.column("source").to_pylist()) == {"robot"}
        assert t1.column("index").to_pylist()[0] == eps[0]["length"]
    lerobot.verify_lerobot(ds)


def test_norm_stats_discrete_rule():
    a = np.zeros((100, 18), np.float32)
    a[:, 0] = np.linspace(-0.01, 0.01, 100)
    a[50:, 12] = 1.0  # vx used, vy / yaw never: spread from the spec, not 0
    ns = lerobot_core.norm_stats(a)["norm_stats"]["actions"]
    for d in (12, 13, 14):
        assert (ns["q01"][d], ns["q99"][d], ns["mean"][d], ns["std"][d]) == (-1.0, 1.0, 0.0, 1.0)
    for d in (15, 16):
        assert (ns["q01"][d], ns["q99"][d], ns["mean"][d], ns["std"][d]) == (0.0, 1.0, 0.5, 0.5)
    assert (
        ns["std"][17] >= lerobot_core.MIN_STD
        and ns["q99"][17] - ns["q01"][17] >= lerobot_core.MIN_QUANTILE_RANGE * 0.999
    )
    assert np.isclose(ns["std"][0], a[:, 0].std(), rtol=1e-5)
    # both openpi normalisations map the bins onto [-1, 1]
    q = (np.array([-1.0, 0.0, 1.0]) - ns["q01"][13]) / (ns["q99"][13] - ns["q01"][13]) * 2 - 1
    assert np.allclose(q, [-1, 0, 1])


def test_refuses_to_overwrite_and_force_replaces(episodes, tmp_path):
    d, items = episodes
    ds = tmp_path / "ds"
    ds.mkdir()
    (ds / "keep.txt").write_text("x")
    assert cli_main(["export", "lerobot", str(items[0]), "--out", str(ds), "--task", "t"]) == 2
    assert (ds / "keep.txt").exists()
    assert cli_main(["export", "lerobot", str(items[0]), "--out", str(ds), "--task", "t", "--force"]) == 0
    assert not (ds / "keep.txt").exists() and (ds / "meta" / "info.json").exists()


def test_atomic_on_failure(tmp_path):
    def frames_short():
        return iter([np.zeros((10, 10, 3), np.uint8)] * 3)  # fewer frames than actions

    item = lerobot.ExportItem(actions=spec.empty_actions(5), task="t", source="human", frames=frames_short, name="e")
    with pytest.raises(lerobot.ExportError, match="3 frames for 5 actions"):
        lerobot.write_lerobot([item], tmp_path / "ds")
    assert not (tmp_path / "ds").exists()
    assert not any(p.name.startswith(".ds.tmp") for p in tmp_path.iterdir())


def test_aligned_frames_are_used_when_given(episodes, tmp_path):
    d, items = episodes
    from egohumanoid.align import AlignedEpisode

    ep = AlignedEpisode.load(items[0])
    af = tmp_path / "aligned"
    af.mkdir()
    write_mp4(af / "human1.mp4", (np.full((224, 224, 3), 200, np.uint8) for _ in range(len(ep))), 20)
    ds = tmp_path / "ds"
    assert (
        cli_main(["export", "lerobot", str(items[0]), "--out", str(ds), "--task", "t", "--aligned-frames", str(af)])
        == 0
    )
    with VideoFrames(
        ds / "videos" / "chunk-000" / "observation.images.ego" / "episode_000000.mp4", recording_t0_ns=0
    ) as v:
        assert abs(next(iter(v.frames([5]))).mean() - 200) < 3


def test_resize_modes():
    img = np.zeros((100, 200, 3), np.uint8)
    img[:, :100] = 255
    assert lerobot_core.resize_frame(img, 224, "stretch").shape == (224, 224, 3)
    pad = lerobot_core.resize_frame(img, 224, "pad")
    assert pad[0].max() == 0 and pad[112].max() == 255  # letterbox bars top and bottom
    crop = lerobot_core.resize_frame(img, 224, "crop")
    assert crop.shape == (224, 224, 3)


def test_aligned_frames_in_the_view_cli_layout(episodes, tmp_path):
    """``egohumanoid align view ego.mp4 --out DIR/<stem>`` writes DIR/<stem>/frames/000000.png ...,
    one per source-video frame; the exporter indexes them like the source video."""
    import cv2

    d, items = episodes
    frames_dir = tmp_path / "views" / "human1" / "frames"
    frames_dir.mkdir(parents=True)
    with VideoFrames(d / "human1.mp4", recording_t0_ns=0) as v:
        n = len(v)
    for i in range(n):
        cv2.imwrite(str(frames_dir / f"{i:06d}.png"), np.full((224, 224, 3), i % 250, np.uint8))
    ds = tmp_path / "ds"
    assert (
        cli_main(
            [
                "export",
                "lerobot",
                str(items[0]),
                "--out",
                str(ds),
                "--task",
                "t",
                "--aligned-frames",
                str(tmp_path / "views"),
            ]
        )
        == 0
    )
    with VideoFrames(
        ds / "videos" / "chunk-000" / "observation.images.ego" / "episode_000000.mp4", recording_t0_ns=0
    ) as v:
        assert abs(next(iter(v.frames([40]))).mean() - 60) < 3  # step 40 -> source frame 60


V21_INFO_KEYS = {
    "codebase_version",
    "robot_type",
    "total_episodes",
    "total_frames",
    "total_tasks",
    "total_videos",
    "total_chunks",
    "chunks_size",
    "fps",
    "splits",
    "data_path",
    "video_path",
    "features",
}


def test_lerobot_v21_fidelity(episodes, tmp_path):
    """What LeRobot v2.1 (and openpi on top of it) reads: info.json keys and path templates, parquet
    dtypes and the huggingface schema metadata, timestamps = frame_index / fps, per-episode stats of
    every non-string feature (images (3, 1, 1) in [0, 1]), the aggregate, and openpi's norm_stats."""
    import pyarrow as pa

    d, items = episodes
    ds = tmp_path / "ds"
    assert cli_main(["export", "lerobot", *map(str, items), "--out", str(ds), "--task", "t"]) == 0
    info = json.loads((ds / "meta" / "info.json").read_text())
    assert set(info) == V21_INFO_KEYS
    assert info["data_path"] == "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
    assert info["video_path"] == "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
    assert info["total_videos"] == info["total_episodes"] and info["splits"] == {"train": f"0:{len(items)}"}
    feats = info["features"]
    for k in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert feats[k]["shape"] == [1]
    vinfo = feats["observation.images.ego"]["info"]
    assert vinfo["video.fps"] == 20.0 and vinfo["video.height"] == vinfo["video.width"] == 224
    assert feats["observation.images.ego"]["names"] == ["height", "width", "channels"]
    eps = [json.loads(x) for x in (ds / "meta" / "episodes.jsonl").read_text().splitlines()]
    stats = [json.loads(x) for x in (ds / "meta" / "episodes_stats.jsonl").read_text().splitlines()]
    want_types = {
        "timestamp": pa.float32(),
        "frame_index": pa.int64(),
        "episode_index": pa.int64(),
        "index": pa.int64(),
        "task_index": pa.int64(),
        "source": pa.string(),
        "action": pa.list_(pa.float32(), spec.ACTION_DIM),
    }
    all_actions = []
    for ep, st in zip(eps, stats):
        assert set(ep) >= {"episode_index", "tasks", "length"} and st["episode_index"] == ep["episode_index"]
        t = pq.read_table(ds / info["data_path"].format(episode_chunk=0, episode_index=ep["episode_index"]))
        for k, typ in want_types.items():
            assert t.schema.field(k).type == typ, k
        hf = json.loads(t.schema.metadata[b"huggingface"])["info"]["features"]
        assert hf["action"] == {"feature": {"dtype": "float32", "_type": "Value"}, "length": 18, "_type": "Sequence"}
        fi = np.asarray(t.column("frame_index"))
        assert np.abs(np.asarray(t.column("timestamp")) - fi / info["fps"]).max() < 1e-4  # LeRobot's sync check
        acts = np.asarray(t.column("action").to_pylist(), np.float32)
        all_actions.append(acts)
        loco = acts[:, spec.LOCOMOTION]
        assert set(np.unique(loco)) <= {-1.0, 0.0, 1.0} and not np.any(np.signbit(loco[loco == 0]))
        s = st["stats"]
        assert set(s) == {k for k, f in feats.items() if f["dtype"] != "string"}
        for k, v in s.items():
            assert set(v) == {"min", "max", "mean", "std", "count"}, k
            if k == "observation.images.ego":
                for m in ("min", "max", "mean", "std"):
                    a = np.asarray(v[m])
                    assert a.shape == (3, 1, 1) and a.min() >= 0 and a.max() <= 1, m
                assert 0 < v["count"][0] <= ep["length"]
            else:
                assert np.asarray(v["mean"]).shape == tuple(feats[k]["shape"]) and v["count"] == [ep["length"]], k
        assert np.allclose(s["action"]["mean"], acts.mean(0), atol=1e-6)
    agg = json.loads((ds / "meta" / "stats.json").read_text())
    a = np.concatenate(all_actions)
    assert np.allclose(agg["action"]["mean"], a.mean(0), atol=1e-6) and np.allclose(
        agg["action"]["std"], a.std(0), atol=1e-6
    )
    ns = json.loads((ds / "norm_stats.json").read_text())
    assert list(ns) == ["norm_stats"] and list(ns["norm_stats"]) == ["actions"]  # openpi's key after repacking
    st = ns["norm_stats"]["actions"]
    assert set(st) == {"mean", "std", "q01", "q99"} and all(len(v) == 18 for v in st.values())
    cont = [i for i in range(18) if i not in range(12, 17)]
    assert np.allclose(np.asarray(st["mean"])[cont], a.mean(0)[cont], atol=1e-6)
    wide = [
        i for i in cont if np.quantile(a[:, i], 0.99) - np.quantile(a[:, i], 0.01) >= lerobot_core.MIN_QUANTILE_RANGE
    ]
    assert len(wide) >= 12  # the wrist deltas move
    assert np.allclose(np.asarray(st["q99"])[wide], np.quantile(a, 0.99, axis=0)[wide], atol=1e-6)
    assert np.allclose(np.asarray(st["q01"])[wide], np.quantile(a, 0.01, axis=0)[wide], atol=1e-6)


def test_a_folder_of_aligned_episodes_is_its_npz_files(episodes, tmp_path):
    """`export lerobot DIR` with the output folder of `align actions` exports every episode in it."""
    d, items = episodes
    ds = tmp_path / "ds_dir"
    assert cli_main(["export", "lerobot", str(items[0].parent), "--out", str(ds), "--task", "t"]) == 0
    info = json.loads((ds / "meta" / "info.json").read_text())
    assert info["total_episodes"] == len(items)


def test_find_video_next_to_a_human_episode(tmp_path):
    """formats.video.find_video (used by both align actions and export): <stem>.mp4, else a folder <stem>/."""
    from egohumanoid.formats.video import find_video

    h5 = tmp_path / "ep.hdf5"
    assert find_video(h5) is None
    (tmp_path / "ep").mkdir()
    assert find_video(h5) == tmp_path / "ep"
    (tmp_path / "ep.mp4").write_bytes(b"")
    assert find_video(h5) == tmp_path / "ep.mp4"
