"""An LCM recorder that does not drop: ``python -m egohumanoid.transport.recorder --lcm-url URL FILE``.

Writes the lcm-logger file format (readable by lcm-logplayer, lcm.EventLog, transport/log.py).
Why not lcm-logger itself: it keeps LCM's default subscription queue of 30 messages, so when it is
descheduled for ~20 ms on a loaded 2-core machine (a 500 Hz run carries ~2,500 messages/s) LCM
discards messages; measured here: 1-4 % of a lock-step run's commands missing from its logs. This
recorder asks for a deep queue (LCMSubscription.set_queue_capacity) and otherwise does the same.
Event times are the wall clock at receipt [us], as lcm-logger writes them.
"""

from __future__ import annotations

import argparse
import select
import signal
import sys

from egohumanoid.transport.channels import check_url
from egohumanoid.transport.clock import wall_us

#: What the recorder prints once it is subscribed (the launcher waits for it).
READY_LINE = "recorder ready"


def main(argv: list[str] | None = None) -> int:
    import lcm

    p = argparse.ArgumentParser(prog="python -m egohumanoid.transport.recorder", description=__doc__.splitlines()[0])
    p.add_argument("--lcm-url", required=True)
    p.add_argument("--channel", default=".*", help="channel regex (default all)")
    p.add_argument("--queue", type=int, default=200_000, help="subscription queue capacity [messages]")
    p.add_argument("file")
    args = p.parse_args(argv)
    lc = lcm.LCM(check_url(args.lcm_url))
    out = lcm.EventLog(args.file, "w", overwrite=True)
    n = [0]

    def on_msg(channel: str, data: bytes) -> None:
        out.write_event(wall_us(), channel, data)
        n[0] += 1

    sub = lc.subscribe(args.channel, on_msg)
    sub.set_queue_capacity(args.queue)
    stop = [False]

    def _stop(signum, frame):  # noqa: ARG001
        stop[0] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    print(READY_LINE, flush=True)
    fd = lc.fileno()
    while not stop[0]:
        if select.select([fd], [], [], 0.1)[0]:
            lc.handle()
    while select.select([fd], [], [], 0.05)[0]:  # drain what is queued
        lc.handle()
    out.close()
    print(f"recorder: {n[0]} messages written to {args.file}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
