"""``locomimic-motion``: convert, fetch, synthesize, render and inspect motion clips.

    locomimic-motion convert clip.csv -o clip.npz --input-fps 30 --output-fps 50
    locomimic-motion convert gmr_clip.pkl -o clip.npz --output-fps 50   # GMR's pickle, read without running code
    locomimic-motion fetch lafan1 dance1_subject2 [--cache DIR] [--url URL]
    locomimic-motion synth walk -o walk.npz --duration 10
    locomimic-motion retarget walk.npz -o walk_myofullbody.npz     # G1 NPZ or CSV -> MyoFullBody
    locomimic-motion render clip.npz -o clip.mp4
    locomimic-motion info clip.npz                                      # or a GMR .pkl

A bad input (missing or malformed file, failed download) prints one line and exits with status 2; an
output (``-o``, ``--cache``) that cannot be written is refused before the work, and outputs are written
beside themselves and renamed when done.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from locomimic.motions.fetch import MotionFetchError
from locomimic.utils.config import report_error, writable_file, writable_folder

PROG = "locomimic-motion"
CSV_FPS = 30.0
"""The frame rate of a retargeted LAFAN1 CSV, which does not state it."""


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, found {text}")
    return value


def _convert(args: argparse.Namespace) -> None:
    from locomimic.motions.formats import MotionFormatError
    from locomimic.motions.gmr import is_gmr_file

    if not Path(args.input).is_file():  # before the converter's imports (torch, the model)
        raise MotionFormatError(f"{args.input}: motion file not found")
    out = writable_file(args.output or Path(args.input).with_suffix(".npz"), "--output")
    if is_gmr_file(args.input):
        from locomimic.motions.gmr import convert_gmr

        clip = convert_gmr(args.input, out, output_fps=args.output_fps, input_fps=args.input_fps,
                           quat_order=args.quat_order or "xyzw", check=not args.no_check, progress=True)
    else:
        if args.quat_order not in (None, "xyzw"):
            raise MotionFormatError(f"{args.input}: --quat-order {args.quat_order}: a CSV's root quaternion is "
                                    f"xyzw; the option is for GMR pickles")
        from locomimic.motions.convert import convert_csv

        clip = convert_csv(args.input, out, input_fps=args.input_fps or CSV_FPS, output_fps=args.output_fps,
                           progress=True)
    print(f"wrote {out}: {clip.num_frames} frames at {clip.fps:g} fps ({clip.duration:.2f} s)")


def _fetch(args: argparse.Namespace) -> None:
    from locomimic.motions.fetch import default_cache_dir, fetch_lafan1

    writable_folder(args.cache or default_cache_dir(), "--cache")
    print(fetch_lafan1(args.name, cache_dir=args.cache, base_url=args.url, output_fps=args.output_fps))


def _synth(args: argparse.Namespace) -> None:
    from locomimic.motions.formats import save_npz
    from locomimic.motions.synth import synthesize_walk_clip

    writable_file(args.output, "--output")
    clip = synthesize_walk_clip(duration_s=args.duration)
    save_npz(clip, args.output)
    print(f"wrote {args.output}: {clip.num_frames} frames at {clip.fps:g} fps ({clip.duration:.2f} s)")


def _retarget(args: argparse.Namespace) -> None:
    from locomimic.motions.retarget import retarget_file

    out = writable_file(args.output or Path(args.input).with_name(Path(args.input).stem + "_myofullbody.npz"),
                        "--output")
    clip = retarget_file(args.input, out, input_fps=args.input_fps, output_fps=args.output_fps, progress=True)
    print(f"wrote {out}: {clip.num_frames} frames at {clip.fps:g} fps ({clip.duration:.2f} s), "
          f"{len(clip.joint_names)} MyoFullBody joints")


def _render(args: argparse.Namespace) -> None:
    from locomimic.motions.render import output_is_folder, render_clip

    out = args.output or Path(args.clip).with_suffix(".mp4")
    (writable_folder if output_is_folder(out) else writable_file)(out, "--output")
    render_clip(args.clip, out)
    print(f"wrote {out}")


def _info(args: argparse.Namespace) -> None:
    from locomimic.motions.formats import MotionFormatError, read_arrays
    from locomimic.motions.gmr import describe_gmr, is_gmr_file

    if is_gmr_file(args.clip):
        lines, failure = describe_gmr(args.clip, "xyzw" if args.quat_order == "auto" else args.quat_order,
                                      check=not args.no_check)
        print("\n".join(lines), flush=True)
        if failure:  # the one-line error and status 2, after the report
            raise MotionFormatError(failure)
        return
    from locomimic.motions.layout import enforce, read_layout

    arrays, layout = read_layout(read_arrays(args.clip), args.clip, args.quat_order, check=not args.no_check)
    fps, frames = float(arrays["fps"].reshape(())), arrays["joint_pos"].shape[0]
    names = {k: ", ".join(arrays[k].tolist()) if k in arrays else "(no names stored)" for k in ("joint_names", "body_names")}
    print(f"file:     {args.clip}")
    print(f"fps:      {fps:g}")
    print(f"frames:   {frames}")
    print(f"duration: {(frames - 1) / fps:.3f} s")
    print("\n".join(layout.describe()))
    print(f"joints ({layout.num_joints}): {names['joint_names']}")
    print(f"bodies ({layout.num_bodies}): {names['body_names']}", flush=True)
    enforce(layout, args.clip, notify=False)  # a failed check: the one-line error and status 2, after the report


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG,
                                     description="Convert, fetch, synthesize, render and inspect motion clips.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("convert", help="retargeted G1 CSV or GMR pickle -> motion NPZ")
    p.add_argument("input", help="CSV (root xyz, root quat xyzw, 29 G1 joint angles per row) or GMR pickle "
                                 "(.pkl: fps, root_pos, root_rot xyzw, dof_pos, local_body_pos, link_body_list)")
    p.add_argument("-o", "--output", type=Path, help="NPZ to write (default: the input with .npz)")
    p.add_argument("--input-fps", type=_positive,
                   help=f"a CSV's frame rate (default {CSV_FPS:g}); a GMR file states its own")
    p.add_argument("--output-fps", type=_positive, default=50.0)
    p.add_argument("--quat-order", choices=["xyzw", "wxyz"],
                   help="a GMR file's root_rot order (default xyzw, GMR's; wxyz for files of older GMR scripts)")
    p.add_argument("--no-check", action="store_true",
                   help="skip the check of a GMR file's local_body_pos against the G1's forward kinematics")
    p.set_defaults(run=_convert)

    p = sub.add_parser("fetch", help="download a public clip into the cache and convert it")
    p.add_argument("dataset", choices=["lafan1"])
    p.add_argument("name", help="clip name, e.g. dance1_subject2")
    p.add_argument("--cache", type=Path,
                   help="cache folder (default: $LOCOMIMIC_CACHE/lafan1, else ~/.cache/locomimic/lafan1)")
    p.add_argument("--url", help="base URL (default: $LOCOMIMIC_LAFAN1_URL or the Hugging Face dataset)")
    p.add_argument("--output-fps", type=_positive, default=50.0)
    p.set_defaults(run=_fetch)

    p = sub.add_parser("synth", help="synthesize a clip")
    p.add_argument("kind", choices=["walk"])
    p.add_argument("-o", "--output", type=Path, default=Path("walk.npz"))
    p.add_argument("--duration", type=_positive, default=10.0,
                   help="seconds (default 10; at least 3: a 1 s stand at each end and two 0.5 s steps)")
    p.set_defaults(run=_synth)

    p = sub.add_parser("retarget", help="G1 clip (NPZ, or retargeted LAFAN1 CSV) -> MyoFullBody motion NPZ")
    p.add_argument("input", help="a G1 motion NPZ, or a CSV as for convert")
    p.add_argument("-o", "--output", type=Path, help="NPZ to write (default: <input stem>_myofullbody.npz)")
    p.add_argument("--input-fps", type=_positive, default=30.0, help="a CSV's frame rate")
    p.add_argument("--output-fps", type=_positive, default=50.0, help="a CSV is resampled to this")
    p.set_defaults(run=_retarget)

    p = sub.add_parser("render", help="render a clip to a video")
    p.add_argument("clip", help="motion NPZ")
    p.add_argument("-o", "--output", type=Path, help="video to write (default: the clip with .mp4)")
    p.set_defaults(run=_render)

    p = sub.add_parser("info", help="print a clip's fps, length, names, layout and kinematic check")
    p.add_argument("clip", help="motion NPZ or GMR pickle")
    p.add_argument("--quat-order", choices=["auto", "wxyz", "xyzw"], default="auto",
                   help="how the file stores quaternions when it does not say (auto: found by the check; a GMR "
                        "file's root_rot: xyzw)")
    p.add_argument("--no-check", action="store_true", help="skip the forward-kinematics check")
    p.set_defaults(run=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (ValueError, OSError, MotionFetchError) as e:
        # a user error (MotionFormatError is a ValueError): one line, no traceback
        return report_error(f"{PROG} {args.command}", e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
