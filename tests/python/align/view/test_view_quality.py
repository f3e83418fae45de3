"""View alignment against MuJoCo ground truth: quality targets, depth error, holes, pipeline, CLI."""

import dataclasses
import json
import math

import cv2
import numpy as np
import pytest

from egohumanoid.align.view import align_view, load_view_config
from egohumanoid.align.view import evaluate as ev


@pytest.fixture(scope="module")
def cfg():
    return load_view_config()


@pytest.fixture(scope="module")
def samples():
    return ev.render_samples(range(3), 3, progress=False)


@pytest.fixture(scope="module")
def quality(samples, cfg):
    return ev.quality(samples, cfg, progress=False)


def test_aligned_beats_unaligned_by_6_db_on_valid_pixels_with_true_depth(quality):
    assert quality["gain_valid_db"] >= 6.0
    assert quality["per_sample_min_gain_valid_db"] >= 6.0
    assert quality["psnr_aligned_valid"] > quality["psnr_shift_valid"] + 6.0


def test_aligned_frame_beats_both_baselines_on_all_pixels(quality):
    assert quality["psnr_aligned"] > quality["psnr_unaligned"] + 3.0
    assert quality["psnr_aligned"] > quality["psnr_shift"] + 3.0
    assert quality["ssim_aligned"] > quality["ssim_unaligned"] + 0.2
    assert 0.02 < quality["hole_fraction"] < 0.3


def test_depth_error_degrades_gracefully(samples, cfg, quality):
    from egohumanoid.align.view.depth import corrupt_depth

    def q(**kw):
        return ev.quality(
            samples, cfg, depth_fn=lambda s: corrupt_depth(s.human_depth, seed=s.seed, **kw), progress=False
        )

    s3, s5 = q(scale=1.03), q(scale=1.05)
    missing = q(holes=0.1)
    assert quality["psnr_aligned_valid"] > s3["psnr_aligned_valid"] > s5["psnr_aligned_valid"]
    # a few percent of scale error still leaves most of the gain
    assert s5["psnr_aligned_valid"] > s5["psnr_unaligned_valid"] + 6.0
    assert s5["psnr_aligned"] > quality["psnr_unaligned"] + 3.0
    # missing depth only adds holes; covered pixels stay as good
    assert missing["hole_fraction"] > quality["hole_fraction"] + 0.05
    assert missing["psnr_aligned_valid"] > quality["psnr_aligned_valid"] - 1.5


def test_holes_appear_where_a_lower_camera_sees_new_content(samples, cfg):
    from egohumanoid.align.view import reproject
    from egohumanoid.align.view.camera import scale_intrinsics

    for s in samples:
        K_dst = scale_intrinsics(s.K, s.human_rgb.shape[:2], cfg.out_hw)
        _, valid = reproject(s.human_rgb, s.human_depth, s.K, s.T, K_dst, cfg.out_hw)
        # the bottom rows show floor the human camera never saw; the top rows are covered
        assert (~valid[-3:]).mean() > 0.95
        assert valid[:20].mean() > 0.9


def test_align_view_output_is_ready_for_the_exporter(samples, cfg):
    s = samples[0]
    frames = [s.human_rgb] * 3
    out = align_view(frames, [s.human_depth] * 3, cfg, K_src=s.K)
    assert out.shape == (3, 224, 224, 3) and out.dtype == np.uint8 and out.flags["C_CONTIGUOUS"]
    res = align_view(frames, [s.human_depth] * 3, cfg, K_src=s.K, training=True, seed=3, details=True)
    assert np.ptp(res.drops_m) == 0 and abs(res.drops_m[0] - 0.25) <= 0.05
    per = dataclasses.replace(cfg, target=dataclasses.replace(cfg.target, noise_per_frame=True))
    res = align_view(frames, [s.human_depth] * 3, per, K_src=s.K, training=True, seed=3, details=True)
    assert np.ptp(res.drops_m) > 0 and np.all(np.abs(res.drops_m - 0.25) <= 0.05)
    # a calibrated transform from config overrides the drop
    calib = dataclasses.replace(cfg, target=dataclasses.replace(cfg.target, T_src_to_dst=tuple(s.T.reshape(-1))))
    a = align_view([s.human_rgb], [s.human_depth], calib, K_src=s.K)
    b = align_view([s.human_rgb], [s.human_depth], cfg, K_src=s.K, T_src_to_dst=s.T)
    np.testing.assert_array_equal(a, b)


def test_temporal_option_reduces_flicker_without_losing_accuracy(cfg):
    f = ev.flicker_study(0, cfg, frames=6, progress=False)
    assert f["flicker_holes_temporal"] < f["flicker_holes_none"]
    assert f["psnr_holes_temporal"] > f["psnr_holes_none"] - 1.0


# ---------------------------------------------------------------------------------------------
# CLI


def _run(argv):
    from egohumanoid.cli import main

    return main(argv)


def test_cli_sim_input_previews_and_resume(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["align", "view", "sim:0", "--views", "2", "--out", str(out), "--preview"]) == 0
    frames = sorted(p.name for p in (out / "frames").iterdir())
    assert frames == ["s000_v00.png", "s000_v01.png"]
    grid = cv2.imread(str(out / "previews" / "s000_v00.png"))
    assert grid.shape[0] > 224 and grid.shape[1] > 4 * 224  # five labelled tiles in a row
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["frames"]) == {"s000_v00", "s000_v01"}
    first = (out / "frames" / "s000_v01.png").stat().st_mtime_ns
    (out / "frames" / "s000_v00.png").unlink()  # as if interrupted before this frame was written
    assert _run(["align", "view", "sim:0", "--views", "2", "--out", str(out), "--preview"]) == 0
    assert "1 were already done" in capsys.readouterr().err
    assert (out / "frames" / "s000_v00.png").exists()
    assert (out / "frames" / "s000_v01.png").stat().st_mtime_ns == first  # not redone
    assert not list(out.rglob(".*.tmp*"))


def _write_episode(tmp_path, samples, video=False):
    src, dep = tmp_path / "frames_in", tmp_path / "depth_in"
    src.mkdir()
    dep.mkdir()
    for i, s in enumerate(samples[:3]):
        cv2.imwrite(str(src / f"{i:06d}.png"), cv2.cvtColor(s.human_rgb, cv2.COLOR_RGB2BGR))
        np.save(dep / f"{i:06d}.npy", s.human_depth)
    if video:
        import av

        path = tmp_path / "ep.mp4"
        with av.open(str(path), "w") as c:
            st = c.add_stream("libx264", rate=20)
            st.width, st.height, st.pix_fmt = 640, 360, "yuv420p"
            st.options = {"crf": "0"}
            for s in samples[:3]:
                for pkt in st.encode(av.VideoFrame.from_ndarray(s.human_rgb, format="rgb24")):
                    c.mux(pkt)
            for pkt in st.encode():
                c.mux(pkt)
        return path, dep
    return src, dep


def test_cli_folder_with_file_depth_matches_the_library(tmp_path, samples, cfg):
    src, dep = _write_episode(tmp_path, samples)
    out = tmp_path / "out"
    assert (
        _run(
            [
                "align",
                "view",
                str(src),
                "--depth",
                f"file:{dep}",
                "--out",
                str(out),
                "--batch-size",
                "2",
                "--set",
                "camera.pitch_down_deg=30",
            ]
        )
        == 0
    )
    direct = align_view([s.human_rgb for s in samples[:3]], [s.human_depth for s in samples[:3]], cfg)
    for i in range(3):
        got = cv2.cvtColor(cv2.imread(str(out / "frames" / f"{i:06d}.png")), cv2.COLOR_BGR2RGB)
        np.testing.assert_array_equal(got, direct[i])


def test_cli_mp4_input(tmp_path, samples):
    path, dep = _write_episode(tmp_path, samples, video=True)
    out = tmp_path / "out"
    assert (
        _run(
            [
                "align",
                "view",
                str(path),
                "--depth",
                f"file:{dep}",
                "--out",
                str(out),
                "--preview",
                "--training",
                "--seed",
                "4",
            ]
        )
        == 0
    )
    assert sorted(p.name for p in (out / "frames").iterdir()) == ["000000.png", "000001.png", "000002.png"]
    drops = {v["drop_m"] for v in json.loads((out / "manifest.json").read_text())["frames"].values()}
    assert len(drops) == 1 and abs(drops.pop() - 0.25) <= 0.05
    # resume in the middle of a video: the redone frame is identical (same decode, same draw)
    before = (out / "frames" / "000001.png").read_bytes()
    (out / "frames" / "000001.png").unlink()
    assert (
        _run(["align", "view", str(path), "--depth", f"file:{dep}", "--out", str(out), "--training", "--seed", "4"])
        == 0
    )
    assert (out / "frames" / "000001.png").read_bytes() == before


def test_cli_errors_are_clear(tmp_path, samples, capsys):
    src, _ = _write_episode(tmp_path, samples)
    assert _run(["align", "view", str(src), "--depth", "sim", "--out", str(tmp_path / "o")]) == 2
    assert "sim:SEEDS" in capsys.readouterr().err
    assert _run(["align", "view", str(src), "--depth", "moge", "--out", str(tmp_path / "o")]) == 2
    assert "MoGe" in capsys.readouterr().err
    assert _run(["align", "view", str(tmp_path / "nothing"), "--out", str(tmp_path / "o")]) == 2
    assert "neither" in capsys.readouterr().err


@pytest.fixture(scope="module")
def moving_episode(tmp_path_factory):
    """8 frames of a sideways camera move (320x180) with metric depth files."""
    from egohumanoid.align.view.scenes import GroundTruthScene

    root = tmp_path_factory.mktemp("episode")
    src, dep = root / "rgb", root / "depth"
    src.mkdir()
    dep.mkdir()
    with GroundTruthScene(1, 320, 180, 60.0) as scene:
        path = scene.camera_path(scene.view_pairs(1, seed_offset=3)[0], 8, step_m=0.03)
        for i, p in enumerate(path):
            f = scene.render(p.T_world_human)
            cv2.imwrite(str(src / f"{i:06d}.png"), cv2.cvtColor(f.rgb, cv2.COLOR_RGB2BGR))
            np.save(dep / f"{i:06d}.npy", f.depth)
    return src, dep


def _outputs(out):
    return {p.name: p.read_bytes() for p in sorted((out / "frames").iterdir())}


@pytest.mark.parametrize("temporal", [False, True])
@pytest.mark.parametrize("crash_after", [1, 4])
def test_cli_resume_after_a_crash_is_identical_to_an_uninterrupted_run(
    tmp_path, moving_episode, monkeypatch, temporal, crash_after
):
    # the run dies right after its n-th PNG write (inside a batch: the manifest lags the PNGs);
    # rerunning the same command must give exactly the frames of a run that never stopped
    from egohumanoid.align.view import cli as view_cli

    src, dep = moving_episode
    argv = [
        "align",
        "view",
        str(src),
        "--depth",
        f"file:{dep}",
        "--batch-size",
        "3",
        "--training",
        "--seed",
        "2",
        "--set",
        f"inpaint.temporal={'true' if temporal else 'false'}",
    ]
    assert _run(argv + ["--out", str(tmp_path / "ref")]) == 0
    real_write, count = view_cli._write_png, [0]

    def dying_write(path, rgb):
        real_write(path, rgb)
        count[0] += 1
        if count[0] == crash_after:
            raise KeyboardInterrupt  # as good as a kill: nothing after this line runs

    monkeypatch.setattr(view_cli, "_write_png", dying_write)
    assert _run(argv + ["--out", str(tmp_path / "run")]) == 130  # the CLI's answer to an interrupt
    monkeypatch.setattr(view_cli, "_write_png", real_write)
    assert len(_outputs(tmp_path / "run")) == crash_after
    assert _run(argv + ["--out", str(tmp_path / "run")]) == 0
    assert _outputs(tmp_path / "run") == _outputs(tmp_path / "ref")
    ref = json.loads((tmp_path / "ref" / "manifest.json").read_text())
    got = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert got["frames"] == ref["frames"]


def test_cli_refuses_to_resume_with_different_settings(tmp_path, moving_episode, capsys):
    src, dep = moving_episode
    out = tmp_path / "o"
    assert _run(["align", "view", str(src), "--depth", f"file:{dep}", "--out", str(out), "--limit", "2"]) == 0
    assert (
        _run(
            [
                "align",
                "view",
                str(src),
                "--depth",
                f"file:{dep}",
                "--out",
                str(out),
                "--limit",
                "2",
                "--set",
                "target.drop_m=0.4",
            ]
        )
        == 2
    )
    assert "different settings (config)" in capsys.readouterr().err
    # another batch size changes no frame, and another spelling of the same paths is the same input
    import os

    rel = os.path.relpath(src)
    assert (
        _run(
            [
                "align",
                "view",
                rel,
                "--depth",
                f"file:{os.path.relpath(dep)}",
                "--out",
                str(out),
                "--limit",
                "3",
                "--batch-size",
                "1",
            ]
        )
        == 0
    )
    assert len(list((out / "frames").iterdir())) == 3


def test_cli_reports_a_frame_without_floor_and_keeps_finished_frames(tmp_path, moving_episode, capsys):
    # scale-free depth rescaled from the floor: a frame whose depth is a flat wall has no floor
    import shutil

    src, dep = moving_episode
    dep2 = tmp_path / "dep"
    shutil.copytree(dep, dep2)
    wall = np.full_like(np.load(dep2 / "000003.npy"), 2.0)
    np.save(dep2 / "000003.npy", wall)
    out = tmp_path / "o"
    assert (
        _run(
            [
                "align",
                "view",
                str(src),
                "--depth",
                f"file:{dep2}",
                "--out",
                str(out),
                "--batch-size",
                "1",
                "--set",
                "depth.scale_from_floor=true",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "frame '000003'" in err and "floor" in err
    assert sorted(p.name for p in (out / "frames").iterdir()) == ["000000.png", "000001.png", "000002.png"]


def test_bench_view_json_has_every_key_the_issue_names():
    import subprocess
    import sys

    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "bench",
            "view",
            "--json",
            "--scenes",
            "1",
            "--views",
            "2",
            "--iterations",
            "5",
            "--flicker-frames",
            "3",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(proc.stdout)  # one JSON object on stdout, progress on stderr
    for key in (
        "psnr_aligned",
        "psnr_unaligned",
        "psnr_shift",
        "ssim_aligned",
        "ssim_unaligned",
        "hole_fraction",
        "reproject_fps",
        "inpaint_fps",
        "psnr_under_depth_error",
        "psnr_shift_oracle",
        "psnr_aligned_valid",
        "psnr_unaligned_valid",
        "psnr_shift_valid",
        "ssim_aligned_valid",
        "ssim_unaligned_valid",
        "ssim_shift_valid",
        "reproject_cpu_ms_moving_camera",
        "reproject_cpu_ms_moving_camera_uncached_rays",
        "reproject_cpu_ms_moving_camera_numpy_zbuffer",
    ):
        assert key in res and res[key] is not None, key
    assert res["reproject_backend"] == "native"  # the C++ library is built where the tests run
    for name, q in res["psnr_under_depth_error"].items():
        assert math.isfinite(q["psnr_aligned"]) and math.isfinite(q["psnr_aligned_valid"]), name
    assert any(k.startswith("scale") for k in res["psnr_under_depth_error"])
    assert res["psnr_shift_oracle"] >= res["psnr_shift"] - 1e-9  # the hindsight search includes no worse shift
    assert res["psnr_aligned_valid"] > res["psnr_unaligned_valid"] + 6.0
    assert res["reproject_fps"] > 0 and res["inpaint_fps"] > 0


@pytest.mark.parametrize(
    "seeds,size,fovy,out_hw", [((10, 11), (301, 203), 66.0, (224, 224)), ((12,), (400, 300), 50.0, (128, 200))]
)
def test_quality_targets_hold_on_unseen_scenes_intrinsics_and_sizes(cfg, seeds, size, fovy, out_hw):
    c = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, height_px=out_hw[0], width_px=out_hw[1]))
    s = ev.render_samples(seeds, 2, width=size[0], height=size[1], fovy_deg=fovy, progress=False)
    q = ev.quality(s, c, progress=False)
    assert q["per_sample_min_gain_valid_db"] >= 6.0
    assert q["psnr_aligned"] > max(q["psnr_unaligned"], q["psnr_shift"]) + 3.0


def test_cli_training_draw_differs_between_episodes_with_one_seed(tmp_path, moving_episode):
    import shutil

    src, dep = moving_episode
    drops = []
    for name in ("episode_a", "episode_b", "episode_a"):
        ep = tmp_path / f"in{len(drops)}" / name
        shutil.copytree(src, ep)
        out = tmp_path / f"out{len(drops)}"
        assert (
            _run(
                [
                    "align",
                    "view",
                    str(ep),
                    "--depth",
                    f"file:{dep}",
                    "--out",
                    str(out),
                    "--limit",
                    "1",
                    "--training",
                    "--seed",
                    "0",
                ]
            )
            == 0
        )
        drops.append(json.loads((out / "manifest.json").read_text())["frames"]["000000"]["drop_m"])
    assert drops[0] != drops[1]  # same --seed, another episode: another offset
    assert drops[0] == drops[2]  # same episode name: the same offset, wherever it lives
    assert all(abs(d - 0.25) <= 0.05 for d in drops)


def test_cli_real_kill_mid_run_then_resume_matches_an_uninterrupted_run(tmp_path):
    # SIGKILL while the CLI writes frames (a real process, no cooperation), then the same command again
    import os
    import signal
    import subprocess
    import sys
    import time

    from egohumanoid.align.view.scenes import GroundTruthScene

    src, dep = tmp_path / "ep", tmp_path / "dep"
    src.mkdir()
    dep.mkdir()
    with GroundTruthScene(2, 320, 180, 60.0) as scene:
        for i, p in enumerate(scene.camera_path(scene.view_pairs(1, seed_offset=3)[0], 40, step_m=0.01)):
            f = scene.render(p.T_world_human)
            cv2.imwrite(str(src / f"{i:06d}.png"), cv2.cvtColor(f.rgb, cv2.COLOR_RGB2BGR))
            np.save(dep / f"{i:06d}.npy", f.depth)
    args = [
        "align",
        "view",
        str(src),
        "--depth",
        f"file:{dep}",
        "--preview",
        "--batch-size",
        "3",
        "--training",
        "--set",
        "inpaint.temporal=true",
    ]
    cmd = [sys.executable, "-m", "egohumanoid.cli"]
    assert _run(args + ["--out", str(tmp_path / "ref")]) == 0
    run = tmp_path / "run"
    proc = subprocess.Popen(cmd + args + ["--out", str(run)], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (run / "frames").is_dir() and len(list((run / "frames").glob("0*.png"))) >= 4:
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.005)
    assert proc.wait(timeout=60) == -signal.SIGKILL, "the run finished before it could be killed"
    written = len(list((run / "frames").glob("0*.png")))
    assert 4 <= written < 40
    assert _run(args + ["--out", str(run)]) == 0
    for sub in ("frames", "previews"):
        ref = {p.name: p.read_bytes() for p in (tmp_path / "ref" / sub).iterdir()}
        got = {p.name: p.read_bytes() for p in (run / sub).iterdir()}
        assert got == ref, sub
