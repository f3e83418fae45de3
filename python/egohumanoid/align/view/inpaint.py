"""Inpainting of reprojection holes behind one interface, with feathered paste-back.

``inpainter.fill(images, holes) -> images``: lists of uint8 (H, W, 3) images and bool (H, W) hole
masks (True = no source pixel) in, generator output of the same size out. :func:`paste_back`
then combines it with the known pixels: known pixels are copied back exactly, bit for bit (the
official release lets the generator overwrite them), and inside each hole the generator's output
is blended in over ``feather_px`` pixels from the hole's rim, starting from a Telea fill that
continues the known pixels, so no seam appears where a generator's colours drift.

Providers: ``opencv`` (Telea or Navier-Stokes, CPU, the default) and ``sd2`` (diffusers' Stable
Diffusion 2 inpainting pipeline with the paper's settings: 20 denoising steps, guidance 7.5),
available only where diffusers and local weights are installed.

For video, :class:`TemporalConsistency` blends each frame's hole content with the previous
output where a pixel was a hole in both frames (an exponential moving average), and the SD2
provider reuses one noise seed for all frames of an episode.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from egohumanoid.align.view.depth import ProviderUnavailable

log = logging.getLogger(__name__)


class Inpainter(Protocol):
    name: str

    def fill(self, images: Sequence[np.ndarray], holes: Sequence[np.ndarray]) -> list[np.ndarray]: ...


def _check(image: np.ndarray, hole: np.ndarray) -> None:
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"inpainting expects uint8 (H, W, 3) images, got {image.dtype} {image.shape}")
    if hole.shape != image.shape[:2]:
        raise ValueError(f"hole mask shape {hole.shape} must equal the image's (H, W) {image.shape[:2]}")


class OpenCVInpainter:
    """cv2.inpaint: ``method`` "telea" (Telea 2004, fast marching) or "ns" (Navier-Stokes).

    ``pyramid_levels`` L > 0 fills at 1/2^L of the resolution: the image is halved L times (a coarse
    pixel is known when at least a quarter of its fine pixels are, and is their mean), inpainted
    there at ``radius_px`` / 2^L, and the fill is scaled back up (bilinear) into the holes; known
    pixels are left as they are. The cost falls with the hole area (~6x for L = 1 on a 224x224
    frame with 20 % holes), and the fill is as close to the true view as at full resolution
    (docs/human_episodes.md "Cost"): the holes hold smooth continuations either way."""

    def __init__(self, method: str = "telea", radius_px: float = 3.0, pyramid_levels: int = 0):
        flags = {"telea": cv2.INPAINT_TELEA, "ns": cv2.INPAINT_NS}
        if method not in flags:
            raise ValueError(f"opencv inpainting method must be one of {sorted(flags)}, got '{method}'")
        if int(pyramid_levels) != pyramid_levels or not 0 <= pyramid_levels <= 4:
            raise ValueError(f"inpainting pyramid_levels must be an integer from 0 to 4, got {pyramid_levels!r}")
        self.method, self.flag, self.radius_px = method, flags[method], float(radius_px)
        self.pyramid_levels = int(pyramid_levels)
        self.name = f"opencv-{method}"

    def fill(self, images, holes):
        out = []
        for img, hole in zip(images, holes):
            _check(img, hole)
            if not hole.any():
                out.append(img.copy())
                continue
            if hole.all():
                out.append(np.zeros_like(img))
                continue
            out.append(self._fill_one(img, hole.astype(bool)))
        return out

    def _fill_one(self, img: np.ndarray, hole: np.ndarray) -> np.ndarray:
        levels = self.pyramid_levels
        # each level halves the size; stop before a side would drop below 8 px
        while levels > 0 and min(img.shape[:2]) >> levels < 8:
            levels -= 1
        if levels == 0:
            return cv2.inpaint(img, hole.astype(np.uint8), self.radius_px, self.flag)
        im, known = img.astype(np.float32), (~hole).astype(np.float32)
        im *= known[..., None]
        for _ in range(levels):  # known-weighted means: holes never bleed into the coarse colours
            im = cv2.resize(im, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
            known = cv2.resize(known, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
        coarse_hole = known < 0.25
        if coarse_hole.all():
            return cv2.inpaint(img, hole.astype(np.uint8), self.radius_px, self.flag)
        coarse = np.clip(np.rint(im / np.maximum(known, 1e-6)[..., None]), 0, 255).astype(np.uint8)
        filled = cv2.inpaint(coarse, coarse_hole.astype(np.uint8), self.radius_px / 2**levels, self.flag)
        up = cv2.resize(filled, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_LINEAR)
        res = img.copy()
        res[hole] = up[hole]
        return res


class SD2Inpainter:
    """Stable Diffusion 2 inpainting (diffusers) from a local model folder; never downloads.

    ``model_path`` or env ``EGOHUMANOID_SD2_INPAINT`` must point at a diffusers-format
    ``stable-diffusion-2-inpainting`` folder. Images are processed at 512x512 and resized back.
    """

    name = "sd2"

    def __init__(
        self,
        model_path: str | None = None,
        steps: int = 20,
        guidance_scale: float = 7.5,
        prompt: str = "",
        seed: int = 0,
        device: str = "cpu",
        batch_size: int = 4,
        fixed_seed: bool = True,
    ):
        try:
            import torch
            from diffusers import StableDiffusionInpaintPipeline
        except ImportError as e:
            raise ProviderUnavailable(f"SD2 inpainting needs the 'diffusers' package: {e}") from e
        path = model_path or os.environ.get("EGOHUMANOID_SD2_INPAINT")
        if not path or not Path(path).is_dir():
            raise ProviderUnavailable(
                "SD2 inpainting weights not found: set inpaint.sd2_model_path in "
                "config/view.yaml or EGOHUMANOID_SD2_INPAINT to a local diffusers folder"
            )
        dtype = torch.float16 if device.startswith("cuda") else torch.float32
        self.pipe = StableDiffusionInpaintPipeline.from_pretrained(
            path, torch_dtype=dtype, local_files_only=True, safety_checker=None
        ).to(device)
        self.pipe.set_progress_bar_config(disable=True)
        self._torch = torch
        self.steps, self.guidance_scale, self.prompt = int(steps), float(guidance_scale), prompt
        self.seed, self.device, self.batch_size, self.fixed_seed = int(seed), device, int(batch_size), fixed_seed
        self._calls = 0

    def fill(self, images, holes):
        from PIL import Image

        out: list[np.ndarray] = []
        for i in range(0, len(images), self.batch_size):
            imgs, hs = images[i : i + self.batch_size], holes[i : i + self.batch_size]
            for img, hole in zip(imgs, hs):
                _check(img, hole)
            pil = [Image.fromarray(cv2.resize(im, (512, 512), interpolation=cv2.INTER_CUBIC)) for im in imgs]
            masks = [
                Image.fromarray(cv2.resize(h.astype(np.uint8) * 255, (512, 512), interpolation=cv2.INTER_NEAREST))
                for h in hs
            ]
            # One seed for every frame keeps consecutive frames' generated content alike.
            seeds = [self.seed if self.fixed_seed else self.seed + self._calls + j for j in range(len(imgs))]
            gens = [self._torch.Generator(device="cpu").manual_seed(s) for s in seeds]
            self._calls += len(imgs)
            res = self.pipe(
                prompt=[self.prompt] * len(imgs),
                image=pil,
                mask_image=masks,
                num_inference_steps=self.steps,
                guidance_scale=self.guidance_scale,
                generator=gens,
                height=512,
                width=512,
            ).images
            for r, im in zip(res, imgs):
                out.append(
                    cv2.resize(np.asarray(r.convert("RGB")), (im.shape[1], im.shape[0]), interpolation=cv2.INTER_AREA)
                )
        return out


def make_inpainter(kind: str, **kwargs) -> Inpainter:
    """``opencv`` (kwargs: method, radius_px) or ``sd2`` (kwargs: model_path, steps, ...)."""
    if kind == "opencv":
        return OpenCVInpainter(**kwargs)
    if kind == "sd2":
        return SD2Inpainter(**kwargs)
    raise ValueError(f"unknown inpainter '{kind}' (choose opencv or sd2)")


def paste_back(
    known: np.ndarray, hole: np.ndarray, generated: np.ndarray, feather_px: float = 4.0, base: np.ndarray | None = None
) -> np.ndarray:
    """Known pixels exactly from ``known``; inside the hole, ``generated`` feathered in.

    Inside the hole the weight of ``generated`` rises linearly from 0 at the rim to 1 at
    ``feather_px`` pixels deep; the rest comes from ``base`` (default: a radius-3 Telea fill of
    ``known``, which continues the known pixels smoothly). ``feather_px = 0`` pastes the
    generated content unblended.
    """
    _check(known, hole)
    if generated.shape != known.shape:
        raise ValueError(f"generated image {generated.shape} must match known {known.shape}")
    hole = hole.astype(bool)
    out = known.copy()
    if not hole.any():
        return out
    if feather_px <= 0 or base is generated:  # nothing to blend (e.g. OpenCV: the fill is the base)
        out[hole] = generated[hole]
        return out
    if base is None:
        base = cv2.inpaint(known, hole.astype(np.uint8), 3, cv2.INPAINT_TELEA)
    dist = cv2.distanceTransform(hole.astype(np.uint8), cv2.DIST_L2, 3)
    w = np.clip(dist[hole] / float(feather_px), 0.0, 1.0)[:, None]
    out[hole] = np.clip(np.rint(w * generated[hole] + (1.0 - w) * base[hole]), 0, 255).astype(np.uint8)
    return out


class TemporalConsistency:
    """Per-episode state for video: hole pixels that were holes in the previous frame too become
    ``alpha * current + (1 - alpha) * previous output``. Known pixels are never touched."""

    def __init__(self, alpha: float = 0.5):
        if not (0.0 < alpha <= 1.0):
            raise ValueError(f"temporal alpha must be in (0, 1], got {alpha}")
        self.alpha = float(alpha)
        self._prev: np.ndarray | None = None
        self._prev_hole: np.ndarray | None = None

    def reset(self) -> None:
        self._prev = self._prev_hole = None

    def seed(self, previous_output: np.ndarray, previous_hole: np.ndarray) -> None:
        """Continue an episode from a frame done earlier (resume): its final output and hole mask."""
        _check(previous_output, previous_hole)
        self._prev, self._prev_hole = previous_output.copy(), np.asarray(previous_hole, bool).copy()

    def __call__(self, image: np.ndarray, hole: np.ndarray) -> np.ndarray:
        out = image
        if self._prev is not None and self._prev.shape == image.shape:
            both = hole & self._prev_hole
            if both.any():
                out = image.copy()
                mix = self.alpha * image[both] + (1.0 - self.alpha) * self._prev[both]
                out[both] = np.clip(np.rint(mix), 0, 255).astype(np.uint8)
        self._prev, self._prev_hole = out, hole.copy()
        return out
