"""The local executor's workers: results by item, errors returned, and Mesa's software renderer told
to rasterise in the worker's own thread (one worker per core already uses every core), which
changes no pixel."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from egohumanoid.executors import make_executor


def _render_threads(tag: str) -> tuple[str, str | None]:
    return tag, os.environ.get("LP_NUM_THREADS")


def _fails(tag: str) -> str:
    raise ValueError(f"bad item {tag}")


def test_pool_workers_render_in_their_own_thread_unless_told(monkeypatch):
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    with make_executor("local", 2) as ex:
        got = sorted(r for _, r, e in ex.map_unordered(_render_threads, [("a",), ("b",)]) if e is None)
    assert got == [("a", "0"), ("b", "0")]
    assert "LP_NUM_THREADS" not in os.environ  # the parent is left as it was
    monkeypatch.setenv("LP_NUM_THREADS", "3")  # the user's choice wins
    with make_executor("local", 2) as ex:
        got = sorted(r for _, r, e in ex.map_unordered(_render_threads, [("a",), ("b",)]) if e is None)
    assert got == [("a", "3"), ("b", "3")]
    with make_executor("local", 2) as ex:
        out = {it: e for it, _, e in ex.map_unordered(_fails, [("x",), ("y",)])}
    assert all(isinstance(e, ValueError) and it[0] in str(e) for it, e in out.items())


_RENDER = """
import sys, numpy as np, mujoco
xml = '''<mujoco><asset><texture name="t" type="2d" builtin="checker" width="64" height="64"/>
<material name="m" texture="t" texrepeat="4 4"/></asset><worldbody>
<light pos="0 0 3"/><light pos="1 1 2" dir="-1 -1 -1"/>
<geom type="plane" size="0 0 0.05" material="m"/><geom type="box" pos="0.3 0 0.2" size="0.1 0.2 0.2" rgba="0.8 0.2 0.2 1"/>
<geom type="capsule" fromto="-0.3 0.2 0.1 0 -0.3 0.5" size="0.05" rgba="0.2 0.7 0.3 1"/>
<camera name="c" pos="0 -1.5 1.0" xyaxes="1 0 0 0 0.6 0.8"/></worldbody></mujoco>'''
m = mujoco.MjModel.from_xml_string(xml); d = mujoco.MjData(m); mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 120, 160); r.update_scene(d, camera="c")
np.save(sys.argv[1], r.render())
"""


def test_the_renderer_gives_the_same_pixels_in_one_thread_as_in_many(tmp_path):
    imgs = []
    for threads in ("0", "4"):
        out = tmp_path / f"lp{threads}.npy"
        env = {**os.environ, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl", "LP_NUM_THREADS": threads}
        subprocess.run([sys.executable, "-c", _RENDER, str(out)], env=env, check=True, timeout=300)
        imgs.append(np.load(out))
    assert imgs[0].std() > 10  # a scene, not a blank frame
    np.testing.assert_array_equal(imgs[0], imgs[1])


def test_eval_trial_processes_render_in_their_own_thread_unless_told(monkeypatch, tmp_path):
    from egohumanoid.eval.runner import EvalPlan, Runner

    plan = EvalPlan("pillow_placement", "lab", 0, [], [], tmp_path, "", 10.0)
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    assert Runner(plan, print).env["LP_NUM_THREADS"] == "0"
    monkeypatch.setenv("LP_NUM_THREADS", "2")
    assert Runner(plan, print).env["LP_NUM_THREADS"] == "2"
