"""Pictures of task scenes: the head camera and the third-person camera side by side (CPU, EGL)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from egohumanoid.sim.camera import HeadCamera  # noqa: E402
from egohumanoid.sim.config import load_sim_config  # noqa: E402
from egohumanoid.sim.fake_robot import FakeRobot  # noqa: E402
from egohumanoid.sim.scenes import get_scene  # noqa: E402
from egohumanoid.tasks.config import default_config  # noqa: E402
from egohumanoid.tasks.scene import write_task_scene  # noqa: E402


def render_views(scene_path: Path, size: int, settle_steps: int = 100) -> np.ndarray:
    """(size, 2 size, 3) uint8: head camera | third-person camera, after ``settle_steps`` of physics."""
    cfg = load_sim_config()
    scene = get_scene(f"file:{scene_path}", cfg)
    robot = FakeRobot(scene, cfg)
    for _ in range(settle_steps):
        robot.step()
    robot.forward_kinematics()
    views = []
    for cam in (cfg.model.head_camera, "third_person"):
        c = HeadCamera(scene.model, cam, size, size, slices=cfg.camera.slices)
        views.append(c.render(robot.data)[0])
        c.close()
    return np.concatenate(views, axis=1)


def render_pictures(out: Path, tasks: list[str], trial_seed: int = 0, size: int = 256) -> list[Path]:
    """For each task, ``<task>_lab.png`` and ``<task>_generalized.png`` (its first generalized style)."""
    from PIL import Image

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = default_config()
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        for task in tasks:
            for family in ("lab", "generalized"):
                style = cfg.family(task).styles(family)[0]
                path = write_task_scene(tmp, task, family, trial_seed, style)
                img = Image.fromarray(render_views(path, size))
                dest = out / f"task_{task}_{family}.png"
                img.save(dest, optimize=True)
                written.append(dest)
    return written
