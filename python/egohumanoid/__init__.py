"""EgoHumanoid: humanoid loco-manipulation from egocentric human demonstrations.

Subpackages: ``align`` (view and action alignment), ``data`` (readers, LeRobot export),
``sim`` (MuJoCo fake G1), ``deploy`` (policy client, run launcher), ``policy``, ``native``
(the C++ core through its C ABI), ``model`` (the project's G1 description), ``bench``.
"""

__version__ = "0.1.0"
