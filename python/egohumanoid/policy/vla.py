"""``vla:CHECKPOINT``: the local VLA (egohumanoid.learn) as a policy.

CHECKPOINT is a checkpoint folder or a training run folder (its newest checkpoint). The prompt is
``observation.instruction`` when the client sets one (``--prompt``), else the checkpoint's default
(the first task it was trained on). The head-camera image is resized to the model's input size;
continuous dims are sampled by 10 Euler steps of the flow from noise seeded by the frame number
(a lock-step run is reproducible), discrete dims are the most likely class.
"""

from __future__ import annotations

import os
import time

import numpy as np

from egohumanoid import spec
from egohumanoid.learn import text
from egohumanoid.learn.norm import CONTINUOUS_DIMS
from egohumanoid.policy.base import Observation


class VlaPolicy:
    def __init__(self, checkpoint: str, threads: int | None = None, seed: int = 0):
        import torch

        from egohumanoid.learn.checkpoint import load_for_inference

        self.torch = torch
        n = threads if threads is not None else int(os.environ.get("EGOHUMANOID_TORCH_THREADS", "1"))
        if n > 0:
            torch.set_num_threads(n)
        self.model, self.norm, self.cfg, self.meta = load_for_inference(checkpoint)
        self.path = self.meta["path"]
        self.name = f"vla:{self.path}"
        self.default_prompt = self.meta.get("default_prompt", "")
        self.seed = seed
        self.last_timing_ms: dict[str, float] = {}
        self._tokens: dict[str, object] = {}

    def reset(self) -> None:
        pass

    def tokens(self, prompt: str):
        if prompt not in self._tokens:
            m = self.cfg.model
            self._tokens[prompt] = self.torch.from_numpy(text.encode(prompt, m.text_buckets, m.text_max_tokens))[None]
        return self._tokens[prompt]

    def preprocess(self, image: np.ndarray):
        import cv2

        s = self.cfg.model.image_size
        img = np.asarray(image, dtype=np.uint8)
        if img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"vla policy needs an (H, W, 3) RGB image, got shape {img.shape}")
        if img.shape[:2] != (s, s):
            img = cv2.resize(img, (s, s), interpolation=cv2.INTER_AREA)
        return self.torch.from_numpy(np.ascontiguousarray(img))[None]

    def infer(self, observation: Observation) -> np.ndarray:
        torch = self.torch
        if observation.image is None:
            raise ValueError("vla policy needs the head-camera image (observation.image is None)")
        prompt = getattr(observation, "instruction", None) or self.default_prompt
        t0 = time.perf_counter()
        img = self.preprocess(observation.image)
        tok = self.tokens(prompt)
        m = self.model
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + int(observation.seq))
        noise = torch.randn(1, self.cfg.model.chunk_length, len(self.norm.q01), generator=g)
        with torch.inference_mode():
            t1 = time.perf_counter()
            ctx = m.context(img, m.embed_text(tok))
            t2 = time.perf_counter()
            cont = m.sample_continuous(ctx, noise)
            t3 = time.perf_counter()
            bins, grip = m.decode_discrete(*m.discrete_logits(ctx))
        t4 = time.perf_counter()
        out = np.zeros((self.cfg.model.chunk_length, spec.ACTION_DIM), dtype=np.float32)
        out[:, list(CONTINUOUS_DIMS)] = self.norm.unnormalize(cont[0].numpy())
        out[:, spec.LOCOMOTION] = bins[0].numpy()
        out[:, spec.GRIPPER] = grip[0].numpy()
        t5 = time.perf_counter()
        self.last_timing_ms = {
            "preprocess": (t1 - t0) * 1e3,
            "vision_text": (t2 - t1) * 1e3,
            "flow": (t3 - t2) * 1e3,
            "discrete": (t4 - t3) * 1e3,
            "postprocess": (t5 - t4) * 1e3,
            "total": (t5 - t0) * 1e3,
        }
        return out[: spec.CHUNK_LENGTH]
