"""Task scenes: one (task, family, style, trial seed) -> an MJCF scene file for the fake robot.

``build_task_scene`` returns the props as an ``MjSpec`` plus their metadata; ``write_task_scene``
writes them to ``DIR/<task>-<style>-<seed>.xml`` with the metadata in the MJCF's custom text
``ego_scene`` (sim/scenes.py ``build_from_file``), so the sim node loads it with
``--scene file:PATH`` and the predicates read the same file's metadata back from the sim's Scene.

Per trial (from the trial seed): the robot's start (sideways, heading), the layout jitter of the
furniture and objects (ranges in config/tasks.yaml), the head camera jitter and, in generalized
scenes, the distractors' placement. The same (task, style, seed) always gives the same file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid.sim.config import load_sim_config
from egohumanoid.tasks import props as P
from egohumanoid.tasks.config import TasksConfig, check_task, default_config
from egohumanoid.tasks.layouts import LAYOUTS, Ctx
from egohumanoid.tasks.style import make_style, style_seed

#: Stage names and kinds (L locomotion, M manipulation) per task, as in the paper's appendix.
STAGES: dict[str, tuple[tuple[str, str], ...]] = {
    "pillow_placement": (("carry", "L"), ("place", "M")),
    "trash_disposal": (("approach", "L"), ("insert", "M")),
    "toy_transfer": (("reach", "L"), ("grasp", "M"), ("carry", "L"), ("place", "M")),
    "cart_stowing": (("push_to_table", "L"), ("grasp", "M"), ("stow", "M"), ("push_on", "L")),
}


@dataclass
class TaskScene:
    spec: mujoco.MjSpec
    meta: dict

    @property
    def name(self) -> str:
        return self.meta["name"]


@lru_cache(maxsize=1)
def standing_palms() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Left and right palm positions in the robot's start frame, standing pose [m] (from the fake)."""
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene

    cfg = load_sim_config()
    robot = FakeRobot(get_scene("empty", cfg), cfg)
    return tuple(tuple(float(v) for v in robot.data.site_xpos[s]) for s in robot.ee_sites)


def resolve_style(task: str, family: str, style: str | None, trial_seed: int, cfg: TasksConfig) -> str:
    """The style to use: ``style`` if given (it must belong to ``family``), else the family's styles in
    turn by trial seed."""
    styles = cfg.family(task).styles(family)
    if style is None:
        return styles[trial_seed % len(styles)]
    if style not in styles:
        raise ValueError(f"style '{style}' is not in the {family} family of {task} (styles: {', '.join(styles)})")
    return style


def build_task_scene(
    task: str, family: str = "lab", trial_seed: int = 0, style: str | None = None, cfg: TasksConfig | None = None
) -> TaskScene:
    cfg = cfg or default_config()
    check_task(task)
    style_name = resolve_style(task, family, style, trial_seed, cfg)
    st = make_style(task, style_name, lab=(family == "lab"))
    rng = np.random.default_rng([style_seed(task, style_name), int(trial_seed)])
    com = cfg.common
    start = np.array(
        [0.0, float(rng.uniform(*com.start_lateral_m)), math.radians(float(rng.uniform(*com.start_yaw_deg)))]
    )
    spec = mujoco.MjSpec()
    spec.modelname = f"{task}-{style_name}-{trial_seed}"
    P.add_room(spec, st)
    ctx = Ctx(spec, cfg.task(task), st, rng, start, np.array(standing_palms()))
    meta = LAYOUTS[task](ctx)
    n_distractors = 0
    if not st.lab:
        hx, hy = st.room_half_m
        bounds = (-3.6 + 0.2, -hy + 0.2, 2 * hx - 3.6 - 0.2, hy - 0.2)
        keepout = ctx.keepout + [
            (-0.6, start[1] - 0.5, 0.6, start[1] + 0.5),  # the robot at its start
            (-2.3, -2.1, -1.5, -1.3),
        ]  # the third-person camera
        n_distractors = P.place_distractors(
            spec,
            rng,
            int(rng.integers(com.distractors[0], com.distractors[1] + 1)),
            keepout,
            bounds,
            com.distractor_clearance_m,
            st,
        )
    look = np.array(meta.pop("look_at"))
    cam_pos = [-1.9, -1.7, 2.1]
    spec.worldbody.add_camera(name="third_person", pos=cam_pos, quat=P.look_at_quat(cam_pos, look), fovy=60.0)
    j = com.camera_pos_jitter_m
    meta.update(
        {
            "name": spec.modelname,
            "task": task,
            "family": family,
            "style": style_name,
            "trial_seed": int(trial_seed),
            "instruction": cfg.task(task).instruction,
            "stages": [list(s) for s in STAGES[task]],
            "robot_start": start.tolist(),
            "distractors": n_distractors,
            "head_camera_jitter": {
                "pos_m": rng.uniform(-j, j, 3).tolist(),
                "pitch_rad": math.radians(float(rng.uniform(-1, 1) * com.camera_pitch_jitter_deg)),
            },
        }
    )
    spec.add_text(name="ego_scene", data=json.dumps(meta, separators=(",", ":")))
    return TaskScene(spec, meta)


def write_task_scene(
    out_dir: str | Path,
    task: str,
    family: str = "lab",
    trial_seed: int = 0,
    style: str | None = None,
    cfg: TasksConfig | None = None,
) -> Path:
    """Write the scene file and return its absolute path (pass ``file:PATH`` as the sim's scene)."""
    scene = build_task_scene(task, family, trial_seed, style, cfg)
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{scene.name}.xml"
    path.write_text(scene.spec.to_xml())
    return path
