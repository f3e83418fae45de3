"""The local VLA: output sets, flow-matching schedule, normalisation, checkpoints, the vla: policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from egohumanoid import spec
from egohumanoid.learn.configs import TINY_MODEL
from egohumanoid.learn.model import VLA, sample_time
from egohumanoid.learn.norm import CONTINUOUS_DIMS, QuantileNorm


def test_continuous_dims_are_wrists_and_height():
    assert tuple(range(12)) + (spec.DELTA_HEIGHT,) == CONTINUOUS_DIMS
    assert not set(CONTINUOUS_DIMS) & set(spec.DISCRETE_DIMS)


def test_flow_time_is_pi0s_beta_schedule():
    g = torch.Generator().manual_seed(0)
    t = sample_time(g, 200_000, (1.5, 1.0))
    assert t.min() >= 0.001 and t.max() <= 1.0
    assert float(t.mean()) == pytest.approx(0.6 * 0.999 + 0.001, abs=3e-3)  # E[Beta(1.5, 1)] = 0.6
    assert float((t < 0.5).float().mean()) == pytest.approx(0.5**1.5, abs=3e-3)  # CDF x^1.5
    with pytest.raises(ValueError, match="Beta"):
        sample_time(g, 4, (1.5, 2.0))


def test_quantile_norm_maps_q01_q99_to_minus_one_one_and_back():
    rng = np.random.default_rng(0)
    a = spec.empty_actions(2000)
    a[:, list(CONTINUOUS_DIMS)] = rng.normal(0, 0.01, (2000, len(CONTINUOUS_DIMS)))
    n = QuantileNorm.from_actions(a)
    x = a[:, list(CONTINUOUS_DIMS)]
    z = n.normalize(x)
    assert np.quantile(z, 0.01, axis=0) == pytest.approx(-1, abs=1e-5)
    assert np.quantile(z, 0.99, axis=0) == pytest.approx(1, abs=1e-5)
    assert np.allclose(n.unnormalize(z), x, atol=1e-6)
    assert (n.unnormalize(np.full_like(z, 50.0)) == n.hi).all()  # clipped to the data's range
    assert QuantileNorm.from_dict(n.to_dict()).to_dict() == n.to_dict()


def test_sampled_chunk_is_in_the_action_space():
    torch.manual_seed(0)
    m = VLA(TINY_MODEL).eval()
    img = torch.randint(0, 255, (2, 32, 32, 3), dtype=torch.uint8)
    tok = torch.zeros(2, TINY_MODEL.text_max_tokens, dtype=torch.long)
    tok[:, 0] = 3
    ctx = m.context(img, m.embed_text(tok))
    cont = m.sample_continuous(ctx, torch.randn(2, 50, len(CONTINUOUS_DIMS)))
    bins, grip = m.decode_discrete(*m.discrete_logits(ctx))
    assert cont.shape == (2, 50, 13) and bins.shape == (2, 50, 3) and grip.shape == (2, 50, 2)
    assert set(bins.unique().tolist()) <= {-1.0, 0.0, 1.0} and set(grip.unique().tolist()) <= {0.0, 1.0}


@torch.no_grad()
def test_batched_conditioning_integrates_the_same_flow_as_step_by_step_euler():
    """Inference computes the adaptive-norm parameters of all Euler steps in one batch; the result
    must be the Euler integration of ``velocity(x, t, ctx)`` itself (with non-zero modulation)."""
    torch.manual_seed(0)
    m = VLA(TINY_MODEL).eval()
    for b in m.velocity.blocks:
        torch.nn.init.normal_(b.mod.weight, std=0.05)
        torch.nn.init.normal_(b.mod.bias, std=0.05)
    ctx = torch.randn(2, TINY_MODEL.context_dim)
    noise = torch.randn(2, 50, len(CONTINUOUS_DIMS))
    x, t, dt = noise.clone(), torch.ones(2), -1.0 / TINY_MODEL.flow_steps
    for _ in range(TINY_MODEL.flow_steps):
        x = x + dt * m.velocity(x, t, ctx)
        t = t + dt
    got = m.sample_continuous(ctx, noise)
    assert torch.allclose(got, x, atol=1e-5), float((got - x).abs().max())
    assert not torch.allclose(got, m.sample_continuous(ctx, noise, steps=3), atol=1e-3)  # the step count matters


@torch.no_grad()
def test_loss_ignores_padded_steps():
    torch.manual_seed(0)
    m = VLA(TINY_MODEL)
    B, L = 2, 50
    args = dict(
        images_u8=torch.randint(0, 255, (B, 32, 32, 3), dtype=torch.uint8),
        tokens=torch.ones(B, TINY_MODEL.text_max_tokens, dtype=torch.long),
        cont=torch.randn(B, L, 13),
        bins_cls=torch.randint(0, 3, (B, L, 3)),
        grip=torch.randint(0, 2, (B, L, 2)).float(),
        mask=torch.ones(B, L, dtype=torch.bool),
        noise=torch.randn(B, L, 13),
        t=torch.full((B,), 0.5),
    )
    args["mask"][:, 30:] = False
    base, _ = m.loss(**args)
    # targets of padded steps (bins, grippers) do not count
    changed = dict(args, bins_cls=args["bins_cls"].clone(), grip=args["grip"].clone())
    changed["bins_cls"][:, 30:] = (changed["bins_cls"][:, 30:] + 1) % 3
    changed["grip"][:, 30:] = 1 - changed["grip"][:, 30:]
    assert float(m.loss(**changed)[0]) == pytest.approx(float(base), rel=1e-6)
    # nor do the predicted velocities of padded steps (the inputs there are the repeated last action)
    velocity = m.velocity.forward

    def garbage_on_padded(x, t, ctx, first=30):
        v = velocity(x, t, ctx).clone()
        v[:, first:] += 99.0
        return v

    m.velocity.forward = garbage_on_padded
    assert float(m.loss(**args)[0]) == pytest.approx(float(base), rel=1e-6)
    m.velocity.forward = lambda x, t, ctx: garbage_on_padded(x, t, ctx, first=29)  # a real step does count
    assert float(m.loss(**args)[0]) > float(base) + 100.0


def test_vla_spec_errors_and_relative_paths(tmp_path, monkeypatch):
    from egohumanoid.deploy.launcher import absolute_policy_spec
    from egohumanoid.policy.registry import make_policy

    with pytest.raises(ValueError, match="no checkpoint"):
        make_policy(f"vla:{tmp_path}")
    with pytest.raises(ValueError, match="needs a checkpoint"):
        make_policy("vla:")
    monkeypatch.chdir(tmp_path)  # the launcher's children run in the repo root: paths made absolute
    assert absolute_policy_spec("vla:runs/a") == f"vla:{tmp_path / 'runs' / 'a'}"


def test_prompt_reaches_the_policy_client_command_line(tmp_path):
    import argparse
    from pathlib import Path

    from egohumanoid.deploy.launcher import Launcher, RunSpec
    from egohumanoid.deploy.run_cli import add_arguments

    p = argparse.ArgumentParser()
    add_arguments(p)
    assert p.parse_args(["--policy", "vla:x", "--prompt", "walk forward"]).prompt == "walk forward"
    spec_ = RunSpec(
        run_dir=tmp_path / "r", lcm_url="udpm://239.255.76.67:7667?ttl=0", policy="vla:ck", prompt="turn left"
    )
    argv = Launcher(spec_).client_argv()
    assert argv[argv.index("--prompt") + 1] == "turn left"
    assert argv[argv.index("--policy") + 1] == f"vla:{Path('ck').resolve()}"
    assert (
        "--prompt"
        not in Launcher(RunSpec(run_dir=tmp_path / "s", lcm_url="udpm://239.255.76.67:7667?ttl=0")).client_argv()
    )
