"""Policies: the interface (``Policy.infer(observation) -> (50, 18)``, ``reset()``) in base.py,
``replay:PATH`` and ``scripted:NAME`` policies, and ``make_policy(spec)`` (registry.py)."""

from egohumanoid.policy.base import Observation, Policy
from egohumanoid.policy.registry import make_policy

__all__ = ["Observation", "Policy", "make_policy"]
