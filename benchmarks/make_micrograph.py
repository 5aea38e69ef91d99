"""Write data/micrograph.png: a small synthetic binarised 'SEM micrograph' of a sintered body.

Grains are overlapping discs (a 2-D Boolean model, radii 6-14 px) dropped until about 88% of the
field is solid; the rest is pore. The grey image mimics a backscatter micrograph (bright solid,
dark pores, slight blur and noise) so that Otsu thresholding (`vs.read_micrograph`) has work to
do. Pixel size: take 0.05 um. Deterministic (seed 2005).

    python -m benchmarks.make_micrograph [--out PATH]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi

OUT = Path(__file__).resolve().parents[1] / "data" / "micrograph.png"


def make(size: int = 256, solid_fraction: float = 0.88, seed: int = 2005) -> np.ndarray:
    """(size, size) uint8 grey micrograph."""
    rng = np.random.default_rng(seed)
    yy, xx = np.indices((size, size), dtype=float)
    solid = np.zeros((size, size), bool)
    while solid.mean() < solid_fraction:
        cy, cx = rng.uniform(-10, size + 10, 2)
        r = rng.uniform(6, 14)
        solid |= (yy - cy) ** 2 + (xx - cx) ** 2 <= r * r
    grey = np.where(solid, 185.0, 55.0)
    grey = ndi.gaussian_filter(grey, 0.8) + rng.normal(0, 6, grey.shape)
    return np.clip(grey, 0, 255).astype(np.uint8)


def main(argv=None) -> Path:
    from PIL import Image

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    from voxsinter.core.atomic import atomic_path

    with atomic_path(args.out) as tmp:
        Image.fromarray(make()).save(tmp, format="PNG", optimize=True)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")
    return args.out


if __name__ == "__main__":
    main()
