"""The fake G1 behind Unitree's DDS interface: ``python -m egohumanoid.robot.dds.node [options]``.

The same MuJoCo fake, camera and lock-step protocol as ``egohumanoid.sim.node``, but the robot's
body speaks DDS (``egohumanoid.robot.dds.face``): commands come from ``rt/arm_sdk``, ``rt/dex3/*/cmd``
and the LocoClient RPC (written by ``ego_dds_bridge``), state goes out as ``rt/lowstate`` and
``rt/dex3/*/state``. LCM still carries what is not the robot's: the camera and, in lock-step, the
simulated clock. The LCM joint/locomotion commands are ignored (they are the bridge's input).

Lock-step through the bridge, per step k at simulated time t_k:
  1. publish LowState_(tick = t_k / 1 ms) and the hand states on DDS; wait until the bridge has
     forwarded it as EGO_ROBOT_STATE(t_k) on LCM (so the controller sees state k before clock k);
  2. the policy frame and EGO_SIM_CLOCK(t_k) as in sim.node;
  3. wait for a LowCmd_ whose lock-step stamp (reserve[0..1], written by the bridge with --clock
     sim) is >= t_k, apply it, step. Locomotion requests (RPC) are applied when they arrive: they
     carry no stamp, so the base may follow a velocity change one step later than over LCM.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import time

from egohumanoid.robot.dds.face import DdsFace, parse_fault
from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.node import add_arguments, monitor_kwargs, run_node
from egohumanoid.sim.sim_node import SimNode
from egohumanoid.transport.channels import message_type

log = logging.getLogger(__name__)


class DdsSimNode(SimNode):
    """SimNode whose body is the DDS face: its commands come in through the face (a source of the
    SimLink, applied via CommandInputs.applied_elsewhere), its state goes out through the face."""

    def __init__(self, *args, dds_domain: int = 1, dds_interface: str = "lo", faults=None, **kw):
        super().__init__(*args, lcm_commands=False, **kw)
        # cyclonedds-python serialises a LowState_ in ~1.5 ms and a HandState_ in ~0.8 ms: in real
        # time the hand states go out every 4th step (125 Hz) so that a step fits in 2 ms.
        self.face = DdsFace(
            self.robot, self.scene, dds_domain, dds_interface, faults=faults, hand_state_every=1 if self.lockstep else 4
        )
        self.T_state = message_type("robot_state")
        self.echo_ts = -1  # newest EGO_ROBOT_STATE the bridge forwarded [us]
        self.lcm_commands_ignored = 0
        self.echo_timeouts = 0
        self.link.subscribe("joint_command", self._ignore)  # the bridge's input, not the robot's
        self.link.subscribe("locomotion_command", self._ignore)
        self.link.subscribe("robot_state", self._on_echo)
        self.link.add_source(self._poll_dds)

    def _ignore(self, channel: str, data: bytes) -> None:  # noqa: ARG002
        self.lcm_commands_ignored += 1

    def _on_echo(self, channel: str, data: bytes) -> None:  # noqa: ARG002
        # the controller counts bad states; here it is only a sync point
        with contextlib.suppress(Exception):
            self.echo_ts = max(self.echo_ts, int(self.T_state.decode(data).timestamp_us))

    def _poll_dds(self) -> bool:
        if not self.face.poll(self.now_us()):
            return False
        self.inputs.applied_elsewhere(self.face.last_stamp_us)
        return True

    def publish_state(self, ts: int) -> None:
        """On DDS; in lock-step, wait until the bridge forwarded it (step 1 above)."""
        if not self.face.publish_state(ts, self.robot.time_s):
            return
        if not self.lockstep or self.echo_ts >= ts:
            return
        ls = self.cfg.lockstep
        t0 = time.monotonic()
        limit = ls.startup_timeout_s if not self.inputs.seen_command else ls.command_timeout_s
        last_send = t0
        while self.echo_ts < ts and not self.stop_requested:
            now = time.monotonic()
            if now - t0 > limit:
                self.echo_timeouts += 1
                log.warning("the bridge did not forward the state of t=%.3f s within %.1f s", ts / 1e6, limit)
                return
            if now - last_send > ls.retry_s:  # the bridge may have missed it (best-effort reader)
                self.face.publish_state(ts, self.robot.time_s)
                last_send = now
            self.link.drain(0.005)

    def run(self) -> int:
        """As SimNode.run, after the bridge forwarded a first state (as on the robot, where the
        bridge runs before anything else: a frame must not reach the policy before a state can)."""
        t0 = time.monotonic()
        last = 0.0
        while self.echo_ts < 0 and not self.stop_requested:
            if time.monotonic() - t0 > self.cfg.lockstep.startup_timeout_s:
                log.warning(
                    "the bridge forwarded no state within %.0f s: starting anyway", self.cfg.lockstep.startup_timeout_s
                )
                break
            if time.monotonic() - last > 0.05:
                self.face.publish_state(self.now_us(), self.robot.time_s)
                last = time.monotonic()
            self.link.drain(0.01)
        return super().run()

    def summary(self) -> dict:
        s = super().summary()
        s["dds"] = self.face.summary()
        s["dds"]["lcm_commands_ignored"] = self.lcm_commands_ignored
        s["dds"]["echo_timeouts"] = self.echo_timeouts
        return s

    def close(self) -> None:
        super().close()
        self.face.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.robot.dds.node", description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("--dds-domain", type=int, default=1, help="DDS domain (1: the fake's, never the robot's 0)")
    p.add_argument("--dds-interface", default="lo", help="the only network interface DDS uses")
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND@T_S",
        help="inject a fault from simulated time T_S on: tilt, hot_motor, gyro, stop_state, bad_crc",
    )
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s sim-dds: %(message)s",
        stream=sys.stderr,
    )
    try:
        faults = [parse_fault(f) for f in args.fault]
    except ValueError as e:
        p.error(str(e))
    overrides = list(args.set) + (["camera.depth=true"] if args.depth else [])
    cfg = load_sim_config(args.config, overrides)
    node = DdsSimNode(
        cfg,
        args.scene,
        args.lcm_url,
        args.channel_suffix,
        args.lockstep,
        args.duration,
        args.await_chunk_every,
        args.viewer,
        dds_domain=args.dds_domain,
        dds_interface=args.dds_interface,
        faults=faults,
        monitor=args.monitor,
        monitor_args=monitor_kwargs(args.monitor_arg),
    )

    rc, summ = run_node(node, args)
    d = summ["dds"]
    print(
        f"sim (DDS) done: {summ['sim_time_s']:.2f} s simulated in {summ['wall_time_s']:.2f} s, arm_sdk "
        f"{d['counts'].get('arm_sdk', 0)}, rejected {d['rejected']}",
        file=sys.stderr,
    )
    return rc


if __name__ == "__main__":
    sys.exit(main())
