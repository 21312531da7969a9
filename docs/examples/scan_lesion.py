"""A lesion from a voxel scan: write a scan NPZ, then run the planner and perpendicular pulses on it.

The scan voxelises a lesion margin that slopes 30 deg into the tissue (a plane meeting the
surface 3 mm left of the raster centre, under a 0.5 mm superficial layer), on a 0.1 mm grid in
the tissue frame (x, y on the surface, raster centre at the origin, z < 0 into the tissue),
with a small critical structure (a sphere) carried along for the resection tasks. The episode
config names the scan relative to itself; ``lasersim episode --config DIR/episode.json
--compare --out DIR/run`` runs the same thing from the command line.

Run: ``python docs/examples/scan_lesion.py [DIR]`` (default: a temporary folder), about 10 s.
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from lasersim import SlopedMargin, save_scan
from lasersim.envs import LaserSurgery, episode_metrics, run_episode

SPACING = 1e-4  # 0.1 mm voxels
LOWER, UPPER = np.array([-5e-3, -4e-3, -4e-3]), np.array([5e-3, 4e-3, 0.0])  # metres, tissue frame


def write_scan(path: Path) -> None:
    """Voxelise the sloped margin (True above the plane) and a critical sphere below it."""
    axes = [np.arange(lo, hi + SPACING / 2, SPACING) for lo, hi in zip(LOWER, UPPER)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    margin = SlopedMargin(slope=np.radians(30.0), offset=-3e-3, floor=5e-4)
    target = margin.signed_distance(nodes.reshape(-1, 3)).reshape(nodes.shape[:3]) > 0.0
    critical = np.linalg.norm(nodes - [-3e-3, 0.0, -3e-3], axis=-1) < 5e-4
    save_scan(path, target, spacing=(SPACING,) * 3, origin=LOWER, critical=critical & ~target)


def main(folder: Path) -> None:
    write_scan(folder / "lesion.npz")
    config = {
        "boundary": {"kind": "scan", "path": "lesion.npz"},  # relative to the config file
        "raster_size": [0.0024, 0.0012],
        "raster_spacing": 0.0012,
    }
    (folder / "episode.json").write_text(json.dumps(config, indent=2))
    surgery = LaserSurgery(folder / "episode.json", arm="kinematic")
    scan = surgery.lesion.scan
    print(f"scan: {scan.target.shape} voxels, {int(scan.target.sum())} target, {int(scan.critical.sum())} critical")
    for policy in ("perpendicular", "planner"):
        metrics = episode_metrics(run_episode(surgery, policy), surgery.config, surgery.tissue.cell_area)
        print(f"{policy:>13}: {metrics['n_pulses']} pulses, removed target {metrics['removed_target_mm3']:.2f} mm^3, "
              f"over-cut {metrics['overcut_mm3']:.3f} mm^3")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp))
