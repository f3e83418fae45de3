"""``egohumanoid record human --out DIR``: record human takes from the PICO headset (or a simulated
one) and the head camera, one episode per take in the official HDF5 layout plus an mp4.

Start / save a take with the right controller's A button, Enter on the keyboard, or the recording
page (``--ui``, http://127.0.0.1:8765/); B or ``d``
discards it; ``q`` or Ctrl-C ends (Ctrl-C saves the take in progress, flagged ``interrupted``).
``--duration S`` records ``--takes N`` takes of S seconds each without waiting for a command
(scripted takes). See docs/capture.md.
"""

from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--out", required=True, help="recording folder; takes are appended as take_NNNN.{hdf5,mp4,json}")
    p.add_argument(
        "--source",
        default="xrt",
        help="xrt (the PICO SDK, xrobotoolkit-sdk, with the PC Service running) or sim:synthetic[:SEED] / "
        "sim:PATH.hdf5 with ,offset_s=..,latency_ms=..,drift_ppm=..,drop=A-B options (docs/capture.md)",
    )
    p.add_argument("--duration", type=float, default=None, help="end each take after S seconds (scripted takes)")
    p.add_argument("--takes", type=int, default=1, help="with --duration: how many takes")
    p.add_argument("--camera", default=None, help="UVC device index (0, 1, ...) or a video file; none: no video")
    p.add_argument(
        "--camera-sbs", choices=("auto", "on", "off"), default="auto", help="cut a side-by-side frame to its left image"
    )
    p.add_argument("--camera-calib", default=None, help="calibration YAML (K, dist, size, T_headset_camera)")
    p.add_argument("--camera-fov-deg", type=float, default=60.0, help="vertical field of view without a calibration")
    p.add_argument(
        "--poll-hz", type=float, default=200.0, help="how often every SDK call is read (the service sends ~100 Hz)"
    )
    p.add_argument(
        "--clock",
        choices=("wall", "virtual"),
        default="wall",
        help="virtual: a sim source's take runs as fast as the CPU allows, on a simulated clock",
    )
    p.add_argument("--no-keyboard", action="store_true", help="do not read commands from stdin")
    p.add_argument(
        "--ui", action="store_true", help="serve the recording page (prepare/start/save/discard, preview, QA)"
    )
    p.add_argument("--ui-port", type=int, default=8765, help="the page's port (0: any free one)")
    p.add_argument("--ui-host", default="127.0.0.1", help="the page's address (loopback unless you mean otherwise)")


def main(args) -> int:
    from egohumanoid.capture.camera import CameraError, open_camera
    from egohumanoid.capture.record import Commands, Recorder, RecordOptions
    from egohumanoid.capture.sim_source import VirtualClock, WallClock
    from egohumanoid.capture.source import CaptureUnavailable, open_source

    if args.clock == "virtual" and not args.source.startswith("sim:"):
        print("egohumanoid record human: --clock virtual needs a sim: source", file=sys.stderr)
        return 2
    if args.duration is not None and args.duration <= 0:
        print("egohumanoid record human: --duration must be > 0", file=sys.stderr)
        return 2
    clock = VirtualClock() if args.clock == "virtual" else WallClock()
    try:
        source = open_source(args.source, clock=clock)
    except (CaptureUnavailable, ValueError) as e:
        print(f"egohumanoid record human: {e}", file=sys.stderr)
        return 2
    camera = None
    if args.camera is not None:
        try:
            camera = open_camera(args.camera, clock, args.camera_sbs, args.camera_calib, args.camera_fov_deg)
        except CameraError as e:
            print(f"egohumanoid record human: {e}", file=sys.stderr)
            source.close()
            return 2
    opts = RecordOptions(
        out=Path(args.out),
        duration_s=args.duration,
        takes=args.takes,
        poll_interval_s=1.0 / args.poll_hz,
        source_name=args.source,
    )
    cmds = Commands()
    rec = Recorder(source, clock, camera, opts, cmds)
    if not args.no_keyboard and args.duration is None and sys.stdin.isatty():
        cmds.keyboard()
        print("Enter: start/save a take, d: discard, q: quit (or A / B on the right controller)", file=sys.stderr)
    server = None
    if args.ui:
        from egohumanoid.capture.ui import serve_ui

        server = serve_ui(rec, args.ui_host, args.ui_port)
        print(f"recording page: http://{args.ui_host}:{server.server_address[1]}/", file=sys.stderr)
    try:
        saved = rec.run()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except TimeoutError as e:
        print(f"egohumanoid record human: {e}", file=sys.stderr)
        return 2
    finally:
        if server is not None:
            server.shutdown()
    for q in saved:
        print(
            f"{q['take']}: {q['samples']} samples, {q['duration_s']:.1f} s, {q['service_rate_hz']:.1f} Hz, "
            f"clock offset {q['clock_offset_ns'] * 1e-9:+.4f} s, problems: {', '.join(q['problems']) or 'none'}"
        )
    return 0
