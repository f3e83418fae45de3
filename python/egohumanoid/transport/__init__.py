"""The one LCM transport layer of the Python processes.

- :mod:`.channels`: the channel table of config/channels.yaml (each channel's name and message type,
  read once on first use), a run's channel names with its suffix, the one LCM URL builder and its check.
- :mod:`.clock`: the clock helpers (wall clock and monotonic, [us]).
- :mod:`.messages`: builders of outgoing messages and validators of incoming ones.
- :mod:`.log`: reading the LCM logs a run records; :mod:`.recorder` writes them.
- :mod:`.controller_process`: the one way to start the C++ controller (launcher and tests).
- :mod:`.stats`: bounded running statistics of a long-running process's timings.

Below model/, native/, formats/, sim/ and deploy/: it imports only egohumanoid.paths, config and spec.
Importing this package reads no file and imports no LCM binding.
"""
