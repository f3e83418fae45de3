"""The pi0.5 config for openpi (docs/openpi/egohumanoid_pi05.py) against what the project writes and sends:
the dataset keys and shapes of `egohumanoid export lerobot`, the robot's observation keys, the action
layout, the export's norm stats in openpi's format, and the co-training mixture weights. openpi itself
cannot run here; this checks everything that can be checked without it."""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.formats import lerobot, lerobot_core
from egohumanoid.paths import REPO_ROOT
from egohumanoid.policy.openpi.remote import RemoteConfig
from egohumanoid.policy_input import IMAGE_SIZE_PX

pytest.importorskip("pyarrow")
pytest.importorskip("av")


def _load():
    s = importlib.util.spec_from_file_location(
        "egohumanoid_pi05", REPO_ROOT / "docs" / "openpi" / "egohumanoid_pi05.py"
    )
    m = importlib.util.module_from_spec(s)
    sys.modules[s.name] = m  # dataclasses look their module up while the file executes
    s.loader.exec_module(m)
    return m


pi05 = _load()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """One robot and one human episode, exported as the project exports them."""
    rng = np.random.default_rng(3)

    def episode(n, source):
        a = spec.empty_actions(n)
        a[:, :12] = rng.normal(0, 0.005, (n, 12))
        a[:, spec.LOCOMOTION] = rng.integers(-1, 2, (n, 3))
        a[n // 2 :, spec.GRIPPER] = 1
        frames = lambda: (np.full((270, 480, 3), (i * 7) % 255, np.uint8) for i in range(n))  # noqa: E731
        return lerobot.ExportItem(
            actions=a, task="walk to the bed and place the pillow", source=source, frames=frames, name=source
        )

    root = tmp_path_factory.mktemp("pi05") / "ds"
    lerobot.write_lerobot([episode(60, "robot"), episode(90, "human")], root)
    return root


def test_the_config_names_what_the_project_writes_and_sends():
    assert pi05.DATASET_IMAGE_KEY == lerobot.IMAGE_KEY and pi05.IMAGE_SIZE == lerobot_core.IMAGE_SIZE
    assert pi05.ACTION_DIM == spec.ACTION_DIM and pi05.ACTION_HORIZON == spec.CHUNK_LENGTH
    assert pi05.FPS == spec.RATE_HZ and pi05.MODEL_ACTION_DIM >= spec.ACTION_DIM
    robot = RemoteConfig()
    assert (robot.image_key, robot.prompt_key) == (pi05.OBS_IMAGE_KEY, pi05.PROMPT_KEY)
    assert robot.resize_image and pi05.IMAGE_SIZE == IMAGE_SIZE_PX
    assert pi05.TRAIN_CONFIGS == [], "openpi is not installed here: no TrainConfig is built"


def test_the_export_has_the_keys_and_shapes_the_transforms_expect(dataset):
    import av
    import pyarrow.parquet as pq

    info = json.loads((dataset / "meta" / "info.json").read_text())
    f = info["features"]
    assert f[pi05.DATASET_IMAGE_KEY]["shape"] == [pi05.IMAGE_SIZE, pi05.IMAGE_SIZE, 3]
    assert f[pi05.DATASET_ACTION_KEY]["shape"] == [pi05.ACTION_DIM] and pi05.DATASET_SOURCE_KEY in f
    assert "observation.state" not in f, "no proprioception in the datasets (paper)"
    assert info["fps"] == pi05.FPS
    row = pq.read_table(dataset / "data" / "chunk-000" / "episode_000000.parquet").slice(0, pi05.ACTION_HORIZON)
    actions = np.asarray(row.column(pi05.DATASET_ACTION_KEY).to_pylist(), np.float32)
    video = dataset / info["video_path"].format(episode_chunk=0, video_key=pi05.DATASET_IMAGE_KEY, episode_index=0)
    with av.open(str(video)) as c:
        frame = next(c.decode(video=0)).to_ndarray(format="rgb24")
    # what openpi's LeRobot loader hands the repack transform: float32 CHW in [0, 1], a (50, 18) action window
    sample = {
        pi05.OBS_IMAGE_KEY: np.transpose(frame, (2, 0, 1)).astype(np.float32) / 255.0,
        "actions": actions,
        pi05.PROMPT_KEY: "walk to the bed and place the pillow",
    }
    out = pi05.EgoHumanoidInputs()(sample)
    assert out["image"]["base_0_rgb"].shape == (224, 224, 3) and out["image"]["base_0_rgb"].dtype == np.uint8
    np.testing.assert_allclose(out["image"]["base_0_rgb"].astype(int), frame.astype(int), atol=1)
    assert not out["image_mask"]["left_wrist_0_rgb"] and out["image_mask"]["base_0_rgb"]
    assert out["actions"].shape == (pi05.ACTION_HORIZON, 18) and not out["state"].any()
    # the robot's observation (uint8 HWC) goes through the same transform
    robot_obs = pi05.EgoHumanoidInputs()({pi05.OBS_IMAGE_KEY: frame, pi05.PROMPT_KEY: b"go"})
    assert robot_obs["prompt"] == "go" and "actions" not in robot_obs
    padded = np.zeros((pi05.ACTION_HORIZON, pi05.MODEL_ACTION_DIM), np.float32)
    padded[:, :18] = actions
    np.testing.assert_array_equal(pi05.EgoHumanoidOutputs()({"actions": padded})["actions"], actions)
    with pytest.raises(ValueError, match="224x224"):
        pi05.EgoHumanoidInputs()({pi05.OBS_IMAGE_KEY: np.zeros((540, 960, 3), np.uint8)})
    with pytest.raises(ValueError, match="18 dims"):
        pi05.EgoHumanoidInputs()({**sample, "actions": padded})


def test_the_exports_norm_stats_are_in_openpis_format(dataset, tmp_path):
    s = pi05.check_norm_stats(dataset / "norm_stats.json")
    assert s["q01"][spec.LOCOMOTION.start] == -1 and s["q99"][spec.GRIPPER.start] == 1
    good = json.loads((dataset / "norm_stats.json").read_text())
    for broken, words in (
        ({"actions": good["norm_stats"]["actions"]}, "top level"),
        ({"norm_stats": {"actions": {**good["norm_stats"]["actions"], "q01": [float("nan")] * 18}}}, "non-finite"),
        ({"norm_stats": {"actions": {k: v for k, v in good["norm_stats"]["actions"].items() if k != "q99"}}}, "lacks"),
        ({"norm_stats": {"actions": {**good["norm_stats"]["actions"], "std": [1.0] * 32}}}, "shape"),
    ):
        p = tmp_path / "ns.json"
        p.write_text(json.dumps(broken))
        with pytest.raises(ValueError, match=words):
            pi05.check_norm_stats(p)


def test_mixture_weights_give_the_papers_ratios_whatever_the_source_sizes(dataset):
    import pyarrow.parquet as pq

    sources = []
    for p in sorted((dataset / "data").rglob("*.parquet")):
        sources += pq.read_table(p).column(pi05.DATASET_SOURCE_KEY).to_pylist()
    src = np.asarray(sources)
    assert (src == "robot").sum() == 60 and (src == "human").sum() == 90
    assert set(pi05.MIXTURES) == {"pillow_placement", "trash_disposal", "toy_transfer", "cart_stowing"}
    assert pi05.MIXTURES["pillow_placement"] == (1, 2) and pi05.MIXTURES["toy_transfer"] == (2, 1)
    rng = np.random.default_rng(0)
    for ratio in set(pi05.MIXTURES.values()):
        w = pi05.mixture_weights(src, ratio)
        assert np.isclose(w.sum(), 1) and np.isclose(w[src == "robot"].sum(), ratio[0] / sum(ratio))
        batch = rng.choice(len(src), size=256 * 50, p=w)
        assert abs((src[batch] == "robot").mean() - ratio[0] / sum(ratio)) < 0.02
    with pytest.raises(ValueError, match="has none"):
        pi05.mixture_weights(["robot"] * 3, (1, 2))
    with pytest.raises(ValueError, match="'robot' or 'human'"):
        pi05.mixture_weights(["robot", "sim"], (1, 1))
