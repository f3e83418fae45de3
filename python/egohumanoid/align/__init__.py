"""Human-to-humanoid alignment: actions (this package) and view (``egohumanoid.align.view``, imported
on demand only)."""

from egohumanoid.align.actions import align_human_episode, align_robot_episode, align_robot_hdf5_episode
from egohumanoid.align.config import AlignConfig, load_align_config
from egohumanoid.align.episode import AlignedEpisode, Flag

__all__ = [
    "align_human_episode",
    "align_robot_episode",
    "align_robot_hdf5_episode",
    "AlignedEpisode",
    "AlignConfig",
    "Flag",
    "load_align_config",
]
