"""``python -m services.sim``: run a simulated asset, or export training and evaluation data.

python -m services.sim world --asset uav1      # live UAV (or uav2, mast1) on the bus
python -m services.sim harbour                 # the two live USVs of the harbour
python -m services.sim export --out DIR        # frames + annotations + telemetry of the world
python -m services.sim export --harbour --out DIR   # LiDAR scan pairs with per-point ids
"""

from __future__ import annotations

import argparse
import sys


def _export(args: argparse.Namespace) -> int:
    if args.harbour:
        from services.sim.harbour.export import export_scans

        scans = export_scans(args.out, args.seed, args.n, progress=True)
        print(f"wrote {scans.pairs} scan pairs ({scans.points} points) to {scans.out_dir}")
        return 0
    from services.sim.world.export import export_dataset

    world = export_dataset(
        args.out,
        seed=args.seed,
        n_frames=args.n,
        cameras=tuple(args.camera),
        variants=tuple(args.variant),
        start_s=args.start,
        frame_interval_s=args.interval,
    )
    print(f"wrote {world.frames} frames in {len(world.sequences)} sequences to {world.out_dir}")
    return 0


def _prepare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from services.sim.basemap import write_basemaps
    from services.sim.world.export import write_localization_inputs

    written = write_localization_inputs(args.out, args.seed)
    written.update(write_basemaps(Path(args.out) / "basemaps", world_seed=args.seed))
    for what, path in written.items():
        print(f"{what}: {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the world asset, the harbour asset or an export."""
    args_in = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m services.sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("world", help="a live camera asset of the simulated world", add_help=False)
    sub.add_parser("harbour", help="the live USVs of the simulated harbour", add_help=False)
    export = sub.add_parser("export", help="export simulated data for training and evaluation")
    export.add_argument("--out", required=True, help="output folder")
    export.add_argument("--seed", type=int, default=7, help="world seed")
    export.add_argument("-n", type=int, default=100, help="frames per camera and variant, or scan pairs")
    export.add_argument("--camera", action="append", default=None, help="camera preset (repeatable)")
    export.add_argument("--variant", action="append", default=None, help="day or night (repeatable)")
    export.add_argument("--start", type=float, default=0.0, help="world time of the first frame (s)")
    export.add_argument("--interval", type=float, default=None, help="seconds between frames (default: frame period)")
    export.add_argument("--harbour", action="store_true", help="export harbour LiDAR scans instead")
    prepare = sub.add_parser(
        "prepare", help="write the world's ground and camera calibrations for localization, and the demo's base layers"
    )
    prepare.add_argument("--out", required=True, help="output folder")
    prepare.add_argument("--seed", type=int, default=7, help="world seed")
    if args_in[:1] == ["world"]:
        from services.sim.world.asset import main as world_main

        world_main(args_in[1:])
        return 0
    if args_in[:1] == ["harbour"]:
        from services.sim.harbour.asset import main as harbour_main

        harbour_main()
        return 0
    args = parser.parse_args(args_in)
    if args.what == "prepare":
        return _prepare(args)
    args.camera = args.camera or ["uav1/rgb", "mast1/thermal"]
    args.variant = args.variant or ["day", "night"]
    return _export(args)


if __name__ == "__main__":
    raise SystemExit(main())
