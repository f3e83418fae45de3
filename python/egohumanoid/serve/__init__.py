"""Serving over openpi's websocket protocol: ``egohumanoid serve`` (server.py, cli.py) makes any project
policy servable to openpi's client; ``openpi:ws://HOST:PORT`` (remote.py) drives the robot from a remote
openpi server (a pi0.5 on a GPU machine). wire.py is the msgpack-numpy encoding, observation.py the
observation keys. See docs/openpi.md."""
