"""The policy client: camera + robot state in, action chunks out, over LCM.

``python -m egohumanoid.deploy.policy_client --policy SPEC [options]``

Subscribes EGO_CAMERA_RGB (and EGO_CAMERA_DEPTH), EGO_ROBOT_STATE; on every Nth frame
(``client.chunk_every_n_frames`` in config/policy.yaml) builds an Observation (image, the newest
state, the palm poses in the base frame by the C++ model's FK through egohumanoid.native), calls ``policy.infer`` and publishes
EGO_ACTION_CHUNK stamped with the frame's capture time, ``seq`` = the frame number (so chunks keep
increasing across client restarts), and its measured inference time. When inference falls
behind, the newest frame is used. In lock-step (``--lockstep``) every due frame is answered, each
once (the simulator re-sends a frame it is waiting on; repeats are ignored), and always with the
state stamped at the frame's time: a frame whose state has not arrived (LCM drops the newest message
of a full subscription queue, e.g. while a loaded machine keeps the client off the CPU) waits for the
simulator's re-send of both (counted, ``frames_awaiting_state``), so what the policy sees does not
depend on the machine's load.

A policy that cannot answer now (``PolicyUnavailable``: a remote ``openpi:`` server that is slow,
down or refuses the observation) gets no chunk published for that frame, so the controller holds;
it is counted (``policy_unavailable``) and asked again on the next due frame.

Malformed input (undecodable, an image whose size or encoding is wrong, a state with non-finite
values, a non-unit base quaternion or a timestamp <= 0) is rejected, counted and reported in the summary; the client goes on.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import select
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.config import load_yaml
from egohumanoid.model.parse import head_camera_size
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy.base import Observation, Policy, PolicyUnavailable
from egohumanoid.policy.registry import make_policy
from egohumanoid.transport import messages as msgs
from egohumanoid.transport.channels import Channels, connect, lcm_url
from egohumanoid.transport.clock import wall_us
from egohumanoid.transport.stats import RunningStats

log = logging.getLogger("egohumanoid.policy_client")


@dataclass(frozen=True)
class ClientConfig:
    chunk_every_n_frames: int = 1  # infer on every Nth camera frame
    check_image_size: bool = True  # reject images whose size is not the head camera's (config/robot/g1.yaml)
    state_max_age_ms: float = 100.0  # newest state must be at most this older than the frame [ms]


#: Robot states LCM may queue for the client between two handle() calls (LCM's default is 30: at
#: 500 Hz a client off the CPU for 60 ms would lose the newest ones).
STATE_QUEUE = 1000


def load_client_config(path: str | Path | None = None) -> ClientConfig:
    return load_yaml(ClientConfig, path or CONFIG_DIR / "policy.yaml", "client")


class PalmPoses:
    """``poses(q) -> (2, 4, 4)``: left/right end-effector (palm) frames in the pelvis frame, by the C++
    model's KDL FK (the controller's own kinematics; equal to MuJoCo's sites, tests/python/model/test_kinematics.py)."""

    def __init__(self):
        from egohumanoid.native.kinematics import RobotModel

        self.model = RobotModel()

    def poses(self, q: np.ndarray) -> np.ndarray:
        fk = self.model.fk(np.asarray(q, dtype=float))
        return np.stack([fk["left_ee"], fk["right_ee"]])

    def close(self) -> None:
        self.model.close()


def observation(
    timestamp_us: int,
    seq: int,
    image: np.ndarray,
    state,
    kin: PalmPoses | None,
    depth: np.ndarray | None = None,
    prompt: str | None = None,
) -> Observation:
    """The Observation of one camera frame: ``state`` (an object with the ``robot_state_t`` fields q,
    hand_q, base_pos, base_quat, or None) gives the proprioception, ``kin`` the palm poses. The client
    and the in-process lock-step runner (deploy/inproc.py) build their observations here."""
    s = state
    q = np.asarray(s.q) if s is not None else None
    hq = np.asarray(s.hand_q) if s is not None else None
    ee = kin.poses(q) if (kin is not None and q is not None) else None
    return Observation(
        timestamp_us=int(timestamp_us),
        seq=int(seq),
        image=image,
        depth=depth,
        q=q,
        hand_q=hq,
        base_pos=None if s is None else np.asarray(s.base_pos),
        base_quat=None if s is None else np.asarray(s.base_quat),
        ee_poses_base=ee,
        instruction=prompt,
    )


def infer_chunk(policy: Policy, obs: Observation) -> np.ndarray:
    """``policy.infer(obs)`` as float32, checked: (CHUNK_LENGTH, ACTION_DIM) and finite, else RuntimeError
    (a bug in the policy). ``PolicyUnavailable`` passes through."""
    chunk = np.asarray(policy.infer(obs), dtype=np.float32)
    if chunk.shape != (spec.CHUNK_LENGTH, spec.ACTION_DIM) or not np.all(np.isfinite(chunk)):
        raise RuntimeError(
            f"policy {policy.name} returned a chunk of shape {chunk.shape} "
            f"(expected ({spec.CHUNK_LENGTH}, {spec.ACTION_DIM}), finite)"
        )
    return chunk


class PolicyClient:
    """One policy on one LCM link. Single-threaded: ``run()`` handles messages and infers."""

    def __init__(
        self,
        policy: Policy,
        cfg: ClientConfig,
        url: str,
        suffix: str = "",
        lockstep: bool = False,
        with_kinematics: bool = True,
        prompt: str | None = None,
    ):
        from egolcm import action_chunk_t, camera_image_t, robot_state_t

        self.T_chunk, self.T_img, self.T_state = action_chunk_t, camera_image_t, robot_state_t
        self.policy, self.cfg, self.lockstep = policy, cfg, lockstep
        self._image_size = head_camera_size() if cfg.check_image_size else (0, 0)  # (0, 0): any size
        self.prompt = prompt or None  # the task instruction put on every Observation
        self.ch = Channels(suffix)
        self.lc = connect(url)
        self.lc.subscribe(self.ch.camera_rgb, self._on_image)
        self.lc.subscribe(self.ch.camera_depth, self._on_depth)
        self.lc.subscribe(self.ch.robot_state, self._on_state).set_queue_capacity(STATE_QUEUE)
        self.kin = PalmPoses() if with_kinematics else None
        self.rej = msgs.Rejections(log)
        self.frame = None  # newest unanswered (msg, image)
        self.depth: dict[int, np.ndarray] = {}
        self.state = None
        self.last_answered = -1
        self.frames = 0
        self.chunks = 0
        self.inference_ms = RunningStats()
        self.inference_cpu_s = 0.0  # this process's CPU time inside infer calls [s]
        self.unavailable = 0  # frames the policy could not answer (PolicyUnavailable)
        self.awaiting_state = 0  # lock-step: frames put off until their own state arrived
        self.image_latency_ms = RunningStats()
        self.stop_requested = False

    def _decode_image(self, channel: str, data: bytes, encoding: str):
        m, bad = msgs.decode(self.T_img, data)
        if bad is None:
            bad = msgs.check_image(m, encoding, *self._image_size)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return None, None
        return m, msgs.image_array(m)

    def _on_image(self, channel: str, data: bytes) -> None:
        m, img = self._decode_image(channel, data, "rgb8")
        if m is None:
            return
        if not self.lockstep:
            self.image_latency_ms.add((wall_us() - m.timestamp_us) / 1e3)
        if m.seq <= self.last_answered:
            return  # a repeat of a frame already answered
        self.frames += 1
        self.frame = (m, img)

    def _on_depth(self, channel: str, data: bytes) -> None:
        m, img = self._decode_image(channel, data, "depth32f")
        if m is not None:
            self.depth = {m.seq: img}

    def _on_state(self, channel: str, data: bytes) -> None:
        m, bad = msgs.decode(self.T_state, data)
        if bad is None:
            bad = msgs.check_robot_state(m)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return
        self.state = m

    def _due(self, seq: int) -> bool:
        n = self.cfg.chunk_every_n_frames
        if self.lockstep:
            return seq % n == 0
        return self.last_answered < 0 or seq >= self.last_answered + n

    def _observation(self, m, img) -> Observation | None:
        """The frame with its state; None in lock-step when the frame's own state has not arrived."""
        s = self.state
        if self.lockstep:
            if s is None or s.timestamp_us != m.timestamp_us:
                return None
        elif s is not None and abs(m.timestamp_us - s.timestamp_us) > self.cfg.state_max_age_ms * 1e3:
            s = None  # too old for this frame, or stamped far after it (another clock, a stray message)
        return observation(int(m.timestamp_us), int(m.seq), img, s, self.kin, self.depth.get(m.seq), self.prompt)

    def answer(self) -> bool:
        """Infer on the pending frame if it is due; True if a chunk was published."""
        if self.frame is None:
            return False
        m, img = self.frame
        self.frame = None
        if not self._due(m.seq):
            return False
        obs = self._observation(m, img)
        if obs is None:  # lock-step: answered when the sim re-sends the state and the frame
            self.awaiting_state += 1
            return False
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            chunk = infer_chunk(self.policy, obs)
        except PolicyUnavailable as e:  # no chunk for this frame: the controller holds; asked again next frame
            self.unavailable += 1
            self.rej.last_error = f"policy: {e}"
            if self.unavailable <= 5 or self.unavailable % 100 == 0:
                log.warning("frame %d: no chunk (#%d): %s", m.seq, self.unavailable, e)
            return False
        finally:
            self.inference_cpu_s += time.process_time() - c0
        ms = (time.perf_counter() - t0) * 1e3
        out = msgs.chunk_message(chunk, m.seq, m.timestamp_us, m.timestamp_us, policy=self.policy.name, inference_ms=ms)
        # lock-step: stamped with the observation's sim time; wall clock: at the send, after encoding
        data = out.encode() if self.lockstep else msgs.encode_chunk_at_send(out, wall_us)
        self.lc.publish(self.ch.action_chunk, data)
        self.last_answered = int(m.seq)
        self.chunks += 1
        self.inference_ms.add(ms)
        return True

    def run(self, duration_s: float | None = None) -> int:
        fd = self.lc.fileno()
        t_end = None if duration_s is None else time.monotonic() + duration_s
        log.info("policy client ready: %s", self.policy.name)
        print("policy client ready", flush=True)
        while not self.stop_requested and (t_end is None or time.monotonic() < t_end):
            r, _, _ = select.select([fd], [], [], 0.05)
            if not r:
                continue
            self.lc.handle()
            while select.select([fd], [], [], 0)[0]:  # drain: answer only the newest frame
                self.lc.handle()
                if self.lockstep and self.frame is not None:
                    self.answer()
            self.answer()
        return 0

    def summary(self) -> dict:
        remote = getattr(self.policy, "stats", None)
        return {
            "policy": self.policy.name,
            "prompt": self.prompt,
            "frames": self.frames,
            "chunks": self.chunks,
            "policy_unavailable": self.unavailable,
            "frames_awaiting_state": self.awaiting_state,
            **({"remote": remote()} if callable(remote) else {}),
            "inference_ms": self.inference_ms.summary(),
            "inference_cpu_s": self.inference_cpu_s,
            "image_latency_ms": self.image_latency_ms.summary(),
            "rejected": self.rej.as_dict(),
            "rejected_total": self.rej.total(),
            "last_error": self.rej.last_error,
        }


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--policy",
        required=True,
        help="replay:PATH, scripted:NAME, vla:CHECKPOINT, python:MODULE:ATTR or openpi:ws://HOST:PORT",
    )
    p.add_argument("--prompt", default=None, help="the task instruction on every observation (default: the policy's)")
    p.add_argument("--config", default=None, help="client config YAML (default config/policy.yaml)")
    p.add_argument(
        "--every",
        type=int,
        default=None,
        help="infer on every Nth frame (default: the checkpoint's deploy.json, else client.chunk_every_n_frames)",
    )
    p.add_argument("--lcm-url", default=lcm_url())
    p.add_argument("--channel-suffix", default="")
    p.add_argument("--lockstep", action="store_true", help="answer every due frame exactly once (sim clock)")
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary here at exit")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.deploy.policy_client", description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s policy: %(message)s",
        stream=sys.stderr,
    )
    cfg = load_client_config(args.config)
    from egohumanoid.deploy.settings import read_deploy_settings

    d = read_deploy_settings(args.policy) if args.every is None else None
    every = args.every if args.every is not None else (d.chunk_every_n_frames if d else None)
    if every is not None:
        if every < 1:
            p.error(f"--every must be >= 1, got {every}")
        cfg = dataclasses.replace(cfg, chunk_every_n_frames=every)
    if d is not None:
        print(f"policy client: inferring on every {every} frame(s), from {d.path}", file=sys.stderr)
    client = PolicyClient(
        make_policy(args.policy), cfg, args.lcm_url, args.channel_suffix, args.lockstep, prompt=args.prompt
    )

    def _stop(signum, frame):  # noqa: ARG001
        client.stop_requested = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        return client.run()
    finally:
        if args.summary:
            args.summary.parent.mkdir(parents=True, exist_ok=True)
            args.summary.write_text(json.dumps(client.summary(), indent=2))


if __name__ == "__main__":
    sys.exit(main())
