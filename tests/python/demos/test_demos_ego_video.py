"""The synthetic human's ego video: frames and timestamps in the recording's clock that the aligner
pairs with every step, and the human's own hands drawn where a head camera sees them."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid.align import Flag, align_human_episode
from egohumanoid.demos.ego_video import EgoVideoConfig, write_ego_video
from egohumanoid.formats.synthetic import Segment as S
from egohumanoid.formats.synthetic import SyntheticConfig, generate
from egohumanoid.formats.video import open_video

SCRIPT = (S(1.0), S(2.0, vx=0.35), S(1.5, reach=1.0, grasp=(1.0, 1.0), name="reach"), S(0.5))


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    d = tmp_path_factory.mktemp("ego")
    cfg = SyntheticConfig(seed=3, script=SCRIPT, dropouts_per_hand=0)
    truth = generate(d / "ep.hdf5", cfg)
    vcfg = EgoVideoConfig(width_px=192, height_px=108, fps=20.0)
    info = write_ego_video(truth, d / "ep.mp4", cfg.t0_ns, vcfg)
    return d, cfg, truth, vcfg, info


def test_frames_and_timestamps_cover_the_recording(episode):
    d, cfg, truth, vcfg, info = episode
    ts = np.loadtxt(d / "ep.mp4.timestamps.txt", dtype=np.int64)
    assert info["frames"] == len(ts) == int(truth.sample_t_s[-1] * vcfg.fps) + 1
    assert ts[0] == cfg.t0_ns and np.all(np.diff(ts) == round(1e9 / vcfg.fps))
    with open_video(d / "ep.mp4") as v:
        assert len(v) == len(ts) and next(v.frames([0])).shape == (108, 192, 3)
        assert np.array_equal(v.timestamps_ns, ts)
    ep = align_human_episode(d / "ep.hdf5", video=d / "ep.mp4")
    assert np.all(ep.frame_index >= 0) and not np.any(ep.flags & np.uint8(Flag.NO_VIDEO_FRAME))
    # each step gets the frame nearest its time
    step_t = ep.timestamps_s - ep.timestamps_s[0]
    assert np.abs(ep.frame_index / vcfg.fps - step_t).max() <= 0.5 / vcfg.fps + 1e-6


def test_the_humans_hands_are_in_view_while_reaching(episode, tmp_path):
    """The same video rendered without the human differs only where the forearms and hands are:
    in the lower part of the image, on the left for the left hand and the right for the right."""
    d, cfg, truth, vcfg, _ = episode
    bare = tmp_path / "bare.mp4"
    write_ego_video(truth, bare, cfg.t0_ns, EgoVideoConfig(**{**vcfg.__dict__, "draw_human": False}))
    reach_t = sum(s.duration_s for s in SCRIPT[:2]) + 1.0  # 1 s into the reach
    k = int(round(reach_t * vcfg.fps))
    with open_video(d / "ep.mp4") as a, open_video(bare) as b:
        first_a, fa = (f.astype(int) for f in a.frames([0, k]))
        first_b, fb = (f.astype(int) for f in b.frames([0, k]))
    diff = np.abs(fa - fb).sum(axis=2) > 60
    h, w = diff.shape
    assert diff.mean() > 0.01, "no hand in view while reaching"
    ys, xs = np.nonzero(diff)
    assert ys.mean() > h / 2, "the hands are in the lower half of the view"
    assert diff[:, : w // 2].sum() > 20 and diff[:, w // 2 :].sum() > 20, "both hands are seen"
    assert (np.abs(first_a - first_b).sum(axis=2) > 60).mean() < diff.mean(), "arms lowered: less of them in view"


def test_sample_command_writes_hdf5_and_refuses_a_bad_name(tmp_path, capsys):
    from egohumanoid.demos.sample_episode import main

    assert main([str(tmp_path / "s.hdf5"), "--no-video"]) == 0
    assert (tmp_path / "s.hdf5").exists() and not (tmp_path / "s.mp4").exists()
    with pytest.raises(SystemExit):
        main([str(tmp_path / "s.mp4")])
    assert "must end in .hdf5" in capsys.readouterr().err
