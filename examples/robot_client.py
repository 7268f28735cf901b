"""Robot-side example: ask a running `graspclip serve` where to grasp, then move there.

    graspclip serve --model runs/my_model --host 0.0.0.0      # on the GPU/CPU box
    python examples/robot_client.py --url http://graspbox:8000 --image rgb.png --depth depth.png \
        --calibration calibration.yaml --instruction "use the knife to cut the apple"

Needs only the Python standard library (graspclip/client.py can be copied on its own). Replace
``move_gripper`` with your robot's motion API.
"""

from __future__ import annotations

import argparse
import math
import sys

try:
    from graspclip.client import GraspClient, GraspServiceError
except ImportError:  # client.py copied next to this script
    from client import GraspClient, GraspServiceError


def move_gripper(position, quaternion_wxyz, opening_m, pregrasp_position) -> None:
    """Stand-in for the robot: approach from the pre-grasp, open, descend, close, lift."""
    print(f"  pre-grasp at {[round(v, 4) for v in pregrasp_position]} m")
    print(f"  open to {opening_m * 1000:.1f} mm, descend to {[round(v, 4) for v in position]} m, "
          f"orientation (w, x, y, z) {[round(v, 4) for v in quaternion_wxyz]}, close, lift")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default="http://127.0.0.1:8000")
    p.add_argument("--image", required=True, help="RGB image from the robot's camera (PNG/JPEG)")
    p.add_argument("--depth", help="registered depth image (16-bit PNG in the calibration's units, or .npy)")
    p.add_argument("--calibration", help="camera-robot calibration YAML (docs/calibration.md)")
    p.add_argument("--instruction", required=True)
    p.add_argument("--top-k", type=int, default=3)
    p.add_argument("--dry-run", action="store_true", help="print the plan, do not call move_gripper")
    args = p.parse_args(argv)

    client = GraspClient(args.url)
    try:
        health = client.health()
        print(f"service: graspclip {health['version']}, {health['encoder']} encoder, {health['workers']} worker(s)")
        grasps = client.predict(args.image, args.instruction, top_k=args.top_k, depth=args.depth,
                                calibration=args.calibration)
    except GraspServiceError as exc:
        print(f"the service refused the request: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # connection refused, timeout, unreadable file
        print(f"cannot reach {args.url} or read the inputs: {exc}", file=sys.stderr)
        return 1

    for rank, g in enumerate(grasps, 1):
        print(f"{rank}. pixel ({g['x']:.1f}, {g['y']:.1f}), {math.degrees(g['theta']):.1f} deg, "
              f"{g['width']:.1f} px wide, score {g['score']:.3f}")
    usable = [g for g in grasps if "pose" in g]
    if not usable:
        print("no robot pose (send --depth and --calibration for poses)" if args.depth is None else
              f"no grasp has depth under it: {[g.get('pose_error') for g in grasps]}")
        return 0 if args.depth is None else 1
    pose = usable[0]["pose"]
    print(f"best grasp in the robot frame: yaw {math.degrees(pose['yaw']):.1f} deg"
          + (" (opening clipped to the stroke)" if pose["clipped"] else ""))
    if not args.dry_run:
        move_gripper(pose["position"], pose["quaternion_wxyz"], pose["width"], pose["pregrasp_position"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
