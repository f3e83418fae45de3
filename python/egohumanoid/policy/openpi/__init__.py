"""openpi's websocket protocol, the policy side: ``openpi:ws://HOST:PORT`` (remote.py) drives the robot from a
remote openpi server (a pi0.5 on a GPU machine, or ``egohumanoid serve``); wire.py is openpi's msgpack-numpy
encoding, observation.py maps our Observation to openpi's keys, health.py probes ``/healthz``. The server
(``egohumanoid serve``) is egohumanoid.serve, above the deployment code. See docs/openpi.md."""
