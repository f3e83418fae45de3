"""Policies (replay, scripted, registry) and the policy client's input handling, without LCM."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.policy.base import Observation, Policy, PolicyUnavailable
from egohumanoid.policy.registry import make_policy
from egohumanoid.policy.replay import ReplayPolicy, load_actions, save_actions
from egohumanoid.policy.scripted import ScriptedPolicy, build_actions, script_names


def _obs(t_us: int, ee=None) -> Observation:
    return Observation(timestamp_us=t_us, seq=t_us // 50_000, image=None, ee_poses_base=ee)


def _actions(n: int) -> np.ndarray:
    a = spec.empty_actions(n)
    a[:, 0] = np.arange(n) * 1e-4  # a marker per step
    a[n // 2 :, spec.GRIPPER.start] = 1  # left gripper closes half way
    return a


@pytest.mark.parametrize("suffix", [".npy", ".csv"])
def test_replay_round_trip_and_chunks_from_current_step(tmp_path, suffix):
    a = _actions(80)
    path = save_actions(tmp_path / f"a{suffix}", a)
    np.testing.assert_allclose(load_actions(path), a, atol=1e-9)
    pol = make_policy(f"replay:{path}")
    assert isinstance(pol, ReplayPolicy) and isinstance(pol, Policy)
    t0 = 1_000_000
    c = pol.infer(_obs(t0))
    assert c.shape == (spec.CHUNK_LENGTH, spec.ACTION_DIM) and c.dtype == np.float32
    np.testing.assert_allclose(c[:, 0], a[:50, 0], atol=1e-9)
    c = pol.infer(_obs(t0 + 10 * 50_000 + 2_000))  # 10 steps later (rounded)
    np.testing.assert_allclose(c[0, 0], a[10, 0], atol=1e-9)
    c = pol.infer(_obs(t0 + 60 * 50_000))  # past the end: hold, last gripper state
    np.testing.assert_allclose(c[:20, 0], a[60:, 0], atol=1e-9)
    assert np.all(c[20:, : spec.GRIPPER.start] == 0) and np.all(c[20:, spec.GRIPPER.start] == 1)
    pol.reset()
    np.testing.assert_allclose(pol.infer(_obs(5_000_000))[:, 0], a[:50, 0], atol=1e-9)


def test_replay_rejects_bad_files(tmp_path):
    np.save(tmp_path / "shape.npy", np.zeros((5, 17)))
    with pytest.raises(ValueError, match=r"shape \(T, 18\)"):
        load_actions(tmp_path / "shape.npy")
    bad = spec.empty_actions(4)
    bad[2, 3] = np.nan
    np.save(tmp_path / "nan.npy", bad)
    with pytest.raises(ValueError, match="non-finite value at step 2"):
        load_actions(tmp_path / "nan.npy")
    bins = spec.empty_actions(3)
    bins[1, 12] = 0.5
    np.save(tmp_path / "bins.npy", bins)
    with pytest.raises(ValueError, match="locomotion bins"):
        load_actions(tmp_path / "bins.npy")
    (tmp_path / "a.txt").write_text("1")
    with pytest.raises(ValueError, match=".npy"):
        load_actions(tmp_path / "a.txt")
    with pytest.raises(FileNotFoundError):
        make_policy(f"replay:{tmp_path / 'missing.npy'}")


def test_replay_bad_files_name_the_file_and_the_fix(tmp_path):
    np.save(tmp_path / "empty.npy", np.zeros((0, 18)))
    with pytest.raises(ValueError, match=r"empty.npy: holds no actions"):
        load_actions(tmp_path / "empty.npy")
    np.save(tmp_path / "text.npy", np.array([["a"] * 18] * 3))
    with pytest.raises(ValueError, match=r"text.npy: dtype .* expected a numeric"):
        load_actions(tmp_path / "text.npy")
    (tmp_path / "junk.npy").write_bytes(b"not an npy file")
    with pytest.raises(ValueError, match=r"junk.npy: "):
        load_actions(tmp_path / "junk.npy")
    (tmp_path / "words.csv").write_text(",".join(["0"] * 18) + "\n" + ",".join(["x"] * 18) + "\n")
    with pytest.raises(ValueError, match=r"words.csv: .*'x'"):
        load_actions(tmp_path / "words.csv")
    (tmp_path / "ragged.csv").write_text(",".join(["0"] * 18) + "\n" + ",".join(["0"] * 17) + "\n")
    with pytest.raises(ValueError, match=r"ragged.csv: "):
        load_actions(tmp_path / "ragged.csv")
    (tmp_path / "header.csv").write_text(",".join(f"c{i}" for i in range(18)) + "\n" + ",".join(["0"] * 18) + "\n")
    with pytest.raises(ValueError, match=r"header.csv: header must name"):
        load_actions(tmp_path / "header.csv")
    (tmp_path / "d.npy").mkdir()
    with pytest.raises(ValueError, match=r"is a directory"):
        load_actions(tmp_path / "d.npy")


def test_replay_bounds_check_names_the_step_and_the_config_key():
    from egohumanoid.policy.replay import check_bounds

    a = spec.empty_actions(10)
    a[:, 0] = 0.049
    check_bounds(a, 0.05, 0.35, 0.03)  # within the bounds: no error
    a[4, 6:9] = (0.04, 0.04, 0.0)  # right wrist 5.7 cm in one step
    with pytest.raises(ValueError, match=r"step 4 .*right wrist translation .*max_wrist_translation_m"):
        check_bounds(a, 0.05, 0.35, 0.03)
    a[4, 6:9] = 0
    a[7, 17] = -0.04
    with pytest.raises(ValueError, match=r"step 7 .*delta height .*max_delta_height_m"):
        check_bounds(a, 0.05, 0.35, 0.03)
    a[7, 17] = 0
    a[2, 3:6] = (0.3, 0.3, 0.0)
    with pytest.raises(ValueError, match=r"step 2 .*left wrist rotation"):
        check_bounds(a, 0.05, 0.35, 0.03)


def test_python_policy_kind_loads_a_user_policy(tmp_path, monkeypatch):
    (tmp_path / "my_policies.py").write_text(
        "import numpy as np\n"
        "class Still:\n"
        "    name = 'still'\n"
        "    def infer(self, obs):\n"
        "        return np.zeros((50, 18), np.float32)\n"
        "    def reset(self):\n"
        "        pass\n"
        "def make():\n"
        "    p = Still(); p.name = 'made'; return p\n"
        "instance = Still()\n"
        "class NoReset:\n"
        "    def infer(self, obs):\n"
        "        return None\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    for attr, name in (("Still", "still"), ("make", "made"), ("instance", "still")):
        pol = make_policy(f"python:my_policies:{attr}")
        assert isinstance(pol, Policy) and pol.name == name
        assert pol.infer(_obs(1_000_000)).shape == (spec.CHUNK_LENGTH, spec.ACTION_DIM)
    with pytest.raises(ValueError, match="needs infer.*and reset"):
        make_policy("python:my_policies:NoReset")
    with pytest.raises(ValueError, match="has no attribute 'Nope'"):
        make_policy("python:my_policies:Nope")
    with pytest.raises(ValueError, match="cannot import module 'no_such_module_xyz'"):
        make_policy("python:no_such_module_xyz:P")
    with pytest.raises(ValueError, match="use python:MODULE:ATTR"):
        make_policy("python:my_policies")


def test_registry_suggests_on_typos():
    with pytest.raises(ValueError, match="did you mean 'scripted"):
        make_policy("scriptd:walk")
    with pytest.raises(ValueError, match="did you mean 'scripted:walk'"):
        make_policy("scripted:wlak")
    with pytest.raises(ValueError, match="needs an argument"):
        make_policy("replay")


def _rot(axis: str, deg: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler(axis, deg, degrees=True).as_matrix()


@pytest.mark.parametrize("name", script_names())
def test_scripts_are_valid_and_bounded(name):
    a = build_actions(name, _rot("x", -90), _rot("x", 90))
    spec.validate_actions(a)
    assert len(a) > 40
    assert np.abs(a[:, :3]).max() <= 0.05 and np.abs(a[:, 17]).max() <= 0.03, "per-step bounds of the controller"


def test_scripted_motions_compose_to_base_frame_targets():
    rl, rr = _rot("xyz", [-80, 10, 5]), _rot("xyz", [80, -5, 20])
    a = build_actions("reach", rl, rr)
    # wrist-frame translations composed with a constant rotation -> base-frame displacement
    half = a[: len(a) // 2]
    np.testing.assert_allclose(rl @ half[:, 0:3].sum(0), [0.10, 0, 0], atol=1e-6)
    np.testing.assert_allclose(rr @ half[:, 6:9].sum(0), [0.10, 0, 0], atol=1e-6)
    np.testing.assert_allclose(a[:, 0:3].sum(0), 0, atol=1e-6)
    walk = build_actions("walk")
    v = spec.LocomotionVelocity().to_velocity(walk[:, spec.LOCOMOTION])
    assert v[:, 0].sum() * spec.STEP_PERIOD_S == pytest.approx(1.0, abs=1e-6)
    turn = build_actions("turn")
    w = spec.LocomotionVelocity().to_velocity(turn[:, spec.LOCOMOTION])
    assert w[:, 2].sum() * spec.STEP_PERIOD_S == pytest.approx(np.pi / 2, abs=0.02)
    sq = build_actions("squat")
    assert sq[:, 17].sum() == pytest.approx(0.0, abs=1e-6) and sq[:, 17].cumsum().min() == pytest.approx(
        -0.15, abs=1e-6
    )
    g = build_actions("grasp")
    assert g[-1, spec.GRIPPER.start] == 1 and g[0, spec.GRIPPER.start] == 0


def test_scripted_policy_needs_wrist_poses_and_plays_from_first_observation():
    pol = make_policy("scripted:reach")
    assert isinstance(pol, ScriptedPolicy)
    with pytest.raises(PolicyUnavailable, match="ee_poses_base"):  # no chunk for this frame, asked again
        pol.infer(_obs(0))
    ee = np.tile(np.eye(4), (2, 1, 1))
    c0 = pol.infer(_obs(7_000_000, ee))
    c1 = pol.infer(_obs(7_000_000 + 20 * 50_000, ee))
    full = build_actions("reach")
    np.testing.assert_allclose(c0, full[:50], atol=1e-7)
    np.testing.assert_allclose(c1, full[20:70], atol=1e-7)


# ---- the policy client's input validation (handlers called directly, no network needed) -----------
def _client():
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.deploy.policy_client import ClientConfig, PolicyClient
    from egohumanoid.policy.sequence import SequencePolicy

    return PolicyClient(SequencePolicy(_actions(60), "test"), ClientConfig(), "memq://", with_kinematics=False)


def _image(w=224, h=224, enc="rgb8", size=None, data=None, seq=0, ts=0):
    from egolcm import camera_image_t

    m = camera_image_t()
    m.timestamp_us, m.seq, m.width, m.height, m.encoding = ts, seq, w, h, enc
    raw = data if data is not None else bytes(w * h * 3)
    m.size = len(raw) if size is None else size
    m.data = raw
    return m


def test_client_rejects_bad_images_and_goes_on():
    c = _client()
    ch = c.ch.camera_rgb
    c._on_image(ch, b"\x00garbage")
    c._on_image(ch, _image(w=100, h=100, data=bytes(100 * 100 * 3)).encode())
    c._on_image(ch, _image(data=bytes(10)).encode())
    c._on_image(ch, _image(enc="bgr8").encode())
    assert c.rej.as_dict()[ch] == {"decode": 1, "size": 2, "encoding": 1}
    assert c.frame is None
    c._on_image(ch, _image(seq=3, ts=150_000).encode())
    assert c.frame is not None and c.frame[1].shape == (224, 224, 3)


def test_client_rejects_nonfinite_state_and_answers_each_frame_once():
    from egolcm import robot_state_t

    c = _client()
    c.lockstep = True
    s = robot_state_t()
    s.q = [float("nan")] + [0.0] * 28
    s.base_quat = [1.0, 0, 0, 0]
    c._on_state(c.ch.robot_state, s.encode())
    c._on_state(c.ch.robot_state, b"\x01\x02")
    s = robot_state_t()
    s.timestamp_us, s.base_quat = 100_000, [0.0, 0, 0, 0]  # not a unit quaternion
    c._on_state(c.ch.robot_state, s.encode())
    s.timestamp_us, s.base_quat = -1, [1.0, 0, 0, 0]  # timestamp <= 0
    c._on_state(c.ch.robot_state, s.encode())
    assert c.rej.as_dict()[c.ch.robot_state] == {"nonfinite": 1, "decode": 1, "range": 2}
    assert c.state is None
    s.timestamp_us = 100_000
    c._on_state(c.ch.robot_state, s.encode())
    assert c.state is not None and c.state.timestamp_us == 100_000
    from egolcm import action_chunk_t

    published = []
    c.lc.subscribe(
        c.ch.action_chunk, lambda ch, data: published.append(action_chunk_t.decode(data))
    )  # memq: in-process
    # lock-step: a frame whose own state has not arrived (dropped on a loaded machine; the newest state is
    # older) is put off, not answered with another time's state; the sim re-sends state and frame
    c._on_image(c.ch.camera_rgb, _image(seq=4, ts=200_000).encode())
    assert not c.answer() and c.awaiting_state == 1 and c.summary()["frames_awaiting_state"] == 1
    s.timestamp_us = 200_000
    c._on_state(c.ch.robot_state, s.encode())
    c._on_image(c.ch.camera_rgb, _image(seq=4, ts=200_000).encode())
    assert c.answer()
    c.lc.handle_timeout(200)
    assert len(published) == 1
    m = published[0]
    assert (m.seq, m.obs_timestamp_us, m.num_steps, m.action_dim) == (4, 200_000, 50, 18)
    c._on_image(c.ch.camera_rgb, _image(seq=4, ts=200_000).encode())  # the sim re-sends a frame it waits on
    assert not c.answer()
    c.lc.handle_timeout(50)
    assert len(published) == 1


def test_client_palm_poses_come_from_the_model_fk_and_equal_mujoco():
    """The client's observation carries the palm poses by the C++ model's FK (no MuJoCo on the robot
    side); they equal the MuJoCo sites the fake robot and the old client used (pelvis frame)."""
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    mujoco = pytest.importorskip("mujoco")
    from egohumanoid.deploy.policy_client import ClientConfig, PolicyClient
    from egohumanoid.paths import MODELS_DIR
    from egohumanoid.policy.sequence import SequencePolicy
    from egolcm import robot_state_t

    try:
        c = PolicyClient(SequencePolicy(_actions(60), "test"), ClientConfig(), "memq://")
    except (OSError, RuntimeError) as e:
        pytest.skip(f"C++ kinematics library not available (make build): {e}")
    lim = c.kin.model.joint_limits()
    q = np.random.default_rng(3).uniform(lim["lower"], lim["upper"])
    s = robot_state_t()
    s.timestamp_us, s.q, s.base_quat = 100_000, q.tolist(), [1.0, 0, 0, 0]
    c._on_state(c.ch.robot_state, s.encode())
    obs = c._observation(_image(ts=100_000), np.zeros((224, 224, 3), np.uint8))
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "g1" / "g1_29dof_dex3.xml"))
    d = mujoco.MjData(m)
    from egohumanoid.native.kinematics import joint_names

    d.qpos[[m.jnt_qposadr[m.joint(n).id] for n in joint_names("body")]] = q
    mujoco.mj_kinematics(m, d)
    p = m.body("pelvis").id
    Rp = d.xmat[p].reshape(3, 3)
    for i, site in enumerate(("left_ee", "right_ee")):
        sid = m.site(site).id
        np.testing.assert_allclose(obs.ee_poses_base[i, :3, :3], Rp.T @ d.site_xmat[sid].reshape(3, 3), atol=1e-6)
        np.testing.assert_allclose(obs.ee_poses_base[i, :3, 3], Rp.T @ (d.site_xpos[sid] - d.xpos[p]), atol=1e-6)
    c.kin.close()


def test_a_frame_without_robot_state_gets_no_chunk_from_the_oracle_and_the_next_one_does(tmp_path):
    # Wall-clock runs on a busy machine can deliver a camera frame with no robot state fresh enough to
    # pair with it: the policies that need the state say "unavailable" (the client publishes no chunk
    # and asks again on the next frame) instead of raising an error that stops the client.
    from egohumanoid.tasks.oracle import PillowOracle
    from egohumanoid.tasks.scene import write_task_scene

    img = np.zeros((224, 224, 3), np.uint8)
    oracle = PillowOracle(write_task_scene(tmp_path, "pillow_placement", "lab", 0))
    with pytest.raises(PolicyUnavailable, match="ee_poses_base"):
        oracle.infer(Observation(timestamp_us=0, seq=0, image=img))
    full = Observation(
        timestamp_us=50_000,
        seq=1,
        image=img,
        base_pos=np.array([0.0, 0.0, 0.8]),
        base_quat=np.array([1.0, 0.0, 0.0, 0.0]),
        ee_poses_base=np.stack([np.eye(4)] * 2),
    )
    assert oracle.infer(full).shape == (50, 18)
