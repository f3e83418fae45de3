"""The lock-step sim's wall-clock give-up times for tests (shared helper, like dataset_sample_human.py).

A lock-step run's outcome depends only on its inputs, unless a wait of the sim gives up on a process:
``lockstep.command_timeout_s`` and ``chunk_timeout_s`` (2 s in config/sim.yaml) and
``startup_timeout_s`` (30 s) are wall-clock, and on a loaded machine a live controller or policy can
take longer than that; the sim then steps on with the last command and the run is no longer the one
the test checks. Tests that check a lock-step run's results give every wait ``WAIT_S`` (as
``egohumanoid dataset`` does, egohumanoid.dataset.robot.LOCKSTEP_TIMEOUT_S), so a wait gives up only
on a process that is really gone; a test about giving up sets its own time after these.
"""

from __future__ import annotations

WAIT_S = 300.0

#: ``section.key=value`` sim overrides (RunSpec.sim_overrides, ``--sim-set``).
OVERRIDES = [f"lockstep.{k}={WAIT_S:g}" for k in ("command_timeout_s", "chunk_timeout_s", "startup_timeout_s")]


def sim_set_args() -> list[str]:
    """``--sim-set KEY=VALUE`` arguments of ``egohumanoid run`` for OVERRIDES."""
    return [a for o in OVERRIDES for a in ("--sim-set", o)]
