"""``locomimic-deploy sim2sim POLICY.onnx [--motion CLIP | --command vx=0.5,vy=0,wz=0.3 | --command FILE]
[--seconds 10] [--video out.mp4]``: deployment checks.

``sim2sim`` runs the exported policy in classic MuJoCo (one world, the C engine) from the file's
metadata alone and prints its episode: length, falls, distance and, for tracking and velocity policies, the
tracking errors of every second. It imports neither torch nor MuJoCo Warp. A bad argument (a duration that
is not positive and finite, an output path that cannot be written) is refused before mujoco and onnxruntime
are imported; a command string or schedule file that does not parse before the policy is loaded; a bad policy or
clip before the episode; ``--output`` and ``--video`` are renamed into place
when done, so a failed run leaves neither.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from locomimic.utils.config import ConfigError, report_error, writable_file
from locomimic.utils.files import atomic_path

PROG = "locomimic-deploy"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    sim = commands.add_parser("sim2sim", help="run the policy in plain MuJoCo from its metadata alone")
    sim.add_argument("policy", type=Path, help="the exported policy (.onnx)")
    sim.add_argument("--motion", type=Path, default=None,
                     help="motion clip (NPZ, or a dataset clip FILE[START:END] as the metadata's motion_clips names "
                          "it) for a tracking policy; default: the clip baked into the file")
    sim.add_argument("--command", default=None,
                     help="a velocity policy's command: vx=..,vy=..,wz=.. held throughout, or a schedule file "
                          "(.yaml / .csv of timed entries t,vx,vy,wz); default: stand (all zero)")
    sim.add_argument("--seconds", type=float, default=10.0, help="episode length [s] (default 10)")
    sim.add_argument("--video", type=Path, default=None, help="write an MP4 of the episode")
    sim.add_argument("--mjcf", type=Path, default=None, help="robot MJCF instead of the one in the metadata")
    sim.add_argument("--output", type=Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    try:
        _check_arguments(args)
    except ConfigError as e:
        return report_error(PROG, e)

    from locomimic.deploy import format_report, run_sim2sim

    try:
        report = run_sim2sim(args.policy, args.motion, args.seconds, args.video, args.mjcf, args.command)
    except ConfigError as e:
        return report_error(PROG, e)
    print(format_report(report))
    if args.output is not None:
        with atomic_path(args.output) as tmp:
            tmp.write_text(json.dumps(report, indent=2))
        print(f"wrote {args.output}")
    return 0


def _check_arguments(args: argparse.Namespace) -> None:
    """What can be refused before the policy is loaded: the duration and the output paths (before mujoco and
    onnxruntime are imported), then the command, parsed here into a schedule. (At least one control step is checked
    once the policy's ``step_dt`` is read, the command's columns once its ``command_layout`` is.)"""
    if not (math.isfinite(args.seconds) and args.seconds > 0):
        raise ConfigError(f"--seconds {args.seconds:g}: expected a positive, finite duration [s]")
    if args.video is not None and args.video.suffix.lower() != ".mp4":
        raise ConfigError(f"--video={str(args.video)!r}: expected a .mp4 file")
    for flag, path in (("--output", args.output), ("--video", args.video)):
        if path is not None:
            writable_file(path, flag)
    if args.command is not None:
        if args.motion is not None:
            raise ConfigError("--command with --motion: a policy follows either a motion clip or a command")
        from locomimic.deploy.commands import parse_command

        args.command = parse_command(args.command)


if __name__ == "__main__":
    sys.exit(main())
