#!/usr/bin/env python3
"""Where is a FAUST map wrong? Mean error per body region, direct and against the mirrored truth.

    bench/.venv/bin/python bench/flip_regions.py SRC DST MAP... [--data DIR]

SRC and DST are faust_r5k mesh names (tr_reg_001); each MAP is a dense map written by
spectral_corr. The regions are cut on the template in the pose of tr_reg_000 (all FAUST meshes
share its rows through corres/*.vts): head (above 85 % of the height), legs (below 45 %), and
between them the torso (within 0.11 of the median x) and the two arms. Errors are Euclidean, in
the mesh's units (FAUST meshes are about 1 high): an experiment's diagnostic, not the benchmark's
score (bench/accuracy.py uses spectral_eval's geodesic errors). A region that is right against the
mirrored truth and wrong against the truth is left/right swapped; one wrong against both is turned
(front to back) or lost.
"""
import argparse
import gzip
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def read_off(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        tokens = f.read().split()
    if tokens[0] != "OFF":
        raise SystemExit(f"{path}: not an OFF file")
    nv = int(tokens[1])
    return np.array(tokens[4:4 + 3 * nv], float).reshape(-1, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("maps", nargs="+")
    ap.add_argument("--data", default=os.path.join(HERE, "..", "..", "shared", "data", "faust_r5k"))
    a = ap.parse_args()
    mesh = lambda n: read_off(os.path.join(a.data, "meshes", n + ".off.gz"))
    rows = lambda n: np.loadtxt(os.path.join(a.data, "corres", n), int) - 1
    target = mesh(a.dst)
    src_rows, dst_rows, dst_mirror_rows = rows(a.src + ".vts"), rows(a.dst + ".vts"), rows(a.dst + ".sym.vts")
    template = mesh("tr_reg_000")[rows("tr_reg_000.vts")]
    height, x = template[:, 1], template[:, 0] - np.median(template[:, 0])
    head, legs = height > 0.85, height < 0.45
    middle = ~head & ~legs
    regions = {"head": head, "torso": middle & (np.abs(x) < 0.11), "arm-": middle & (x <= -0.11),
               "arm+": middle & (x >= 0.11), "legs": legs}
    print(f"{'map':<24} " + " ".join(f"{k:>13}" for k in regions) + "   (direct/mirrored)")
    for path in a.maps:
        m = np.loadtxt(path, int)
        image = target[m[src_rows]]
        direct = np.linalg.norm(image - target[dst_rows], axis=1)
        mirrored = np.linalg.norm(image - target[dst_mirror_rows], axis=1)
        cells = " ".join(f"{direct[r].mean():6.3f}/{mirrored[r].mean():.3f}" for r in regions.values())
        print(f"{os.path.basename(path)[-24:]:<24} {cells}")


if __name__ == "__main__":
    main()
