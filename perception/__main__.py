"""``python -m perception draw|info``: look at what perception makes of a frame (no robot, no simulator)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from perception.errors import PerceptionError


def _segment(path: str):
    from perception.frames import load_frame
    from perception.segmentation import SegmentParams, segment_observation

    obs = load_frame(path)
    real = not path.endswith(".npz")
    # Real website frames: the robot's white arms reach into the last ~8 rows of the network view.
    params = SegmentParams(exclude_bottom_rows=8) if real else SegmentParams()
    return obs, segment_observation(obs, params)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m perception", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("draw", help="draw mask, registered template, fold lines, picks and places to a PNG")
    d.add_argument("--image", required=True, help="authors' 1032x772 JPEG/PNG, or a saved sim frame .npz")
    d.add_argument("--instruction", default=None, help="instruction name (trees/instructions or the authors' "
                                                        "files) or a .yaml/.json path")
    d.add_argument("--out", default="out.png")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--scale", type=int, default=3)
    i = sub.add_parser("info", help="print segmentation, coverage and registration as JSON")
    i.add_argument("--image", required=True)
    i.add_argument("--instruction", default=None)
    i.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        import cv2

        from perception.draw import draw, plan_instruction
        from perception.instructions import load_instruction
        from perception.segmentation import coverage

        if not Path(args.image).exists():
            raise PerceptionError(f"{args.image}: no such file")
        obs, seg = _segment(args.image)
        ins = load_instruction(args.instruction) if args.instruction else None
        seq = plan_instruction(seg, ins, args.seed) if ins is not None and not seg.empty else None
        if args.cmd == "draw":
            img = draw(obs.gray, seg, ins, seq, args.scale, Path(args.image).name)
            if not cv2.imwrite(args.out, img):
                raise PerceptionError(f"{args.out}: cannot write the image")
            print(f"wrote {args.out} ({img.shape[1]}x{img.shape[0]})")
        else:
            out = {"area_px": seg.area_px, "centroid": seg.centroid, "bbox": seg.bbox}
            if ins is not None:
                out["coverage"] = coverage(seg, ins.flat_area_net_px) if not seg.empty else 0.0
            if seq is not None:
                out["iou"] = seq.registration.iou
                out["alternative"] = seq.alternative_index
                out["folds"] = [{"reason": p.reason, "picks": p.picks, "places": p.places, "angles": p.angles,
                                 "single_arm": p.single_arm} for p in seq.plans]
            print(json.dumps(out))
    except PerceptionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
