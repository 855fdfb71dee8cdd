#!/usr/bin/env python3
"""The peer method for the benchmark: pyFM (PyPI `pyfmaps`) functional maps.

    pyfm_match.py SRC DST OUT_MAP [--timing-json FILE] [--k 30] [--zo-nit 16] [--zo-step 5]

Setup = the pyfmaps 1.3.1 quickstart (its README): both meshes area-normalized and centered,
WKS descriptors (subsample_step=2), fit with K=30, w_descr=1, w_lap=0.1, w_dcomm=1, w_orient=1
(the orientation-preserving term), then ZoomOut refinement (nit=16, step=5, i.e. up to 110
eigenfunctions) and the point-to-point map of the refined functional map. No landmarks.
Only deviation: the Laplacian spectrum is computed for k_process=128 eigenpairs (the WKS
default k_descr) instead of 200, since nothing after the descriptors uses more than 110.

OUT_MAP is in spectral_corr's dense map format: '#' comment lines, then #V(SRC) lines, line i =
0-based DST vertex of SRC vertex i. pyFM's p2p_21 maps mesh2 -> mesh1, so mesh1 = DST and
mesh2 = SRC.

Meshes (.off or .off.gz) are parsed here with numpy (no decompressed copies). Face winding is
made consistent (breadth-first over shared edges) and outward (positive signed volume) before
pyFM sees the mesh, because the orientation term needs consistently oriented triangles and some
full-resolution TOSCA meshes have patches of flipped faces; spectral_corr re-orients too.

Timing: --timing-json writes {"load_s", "compute_s", "total_s"}: load = reading and orienting
the meshes; compute = everything from TriMesh construction to the final map (spectrum,
descriptors, fit, ZoomOut, p2p); total = load + compute + writing the map. Python start-up and
imports are not inside any of them (the benchmark runner also measures the process wall time).
"""
import argparse
import gzip
import json
import os
import sys
import time
from collections import deque

import numpy as np


def read_off(path):
    """Read an ASCII OFF file (optionally gzipped). Returns V (#V x 3 float64), F (#F x 3 int64)."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        tokens = []
        for line in f:
            hash_at = line.find("#")
            if hash_at >= 0:
                line = line[:hash_at]
            tokens.extend(line.split())
    if not tokens or not tokens[0].endswith("OFF"):
        raise ValueError(f"{path}: not an OFF file")
    pos = 1
    if tokens[0] != "OFF" and len(tokens[0]) > 3:  # e.g. 'OFF5000' glued, unusual
        raise ValueError(f"{path}: unsupported OFF variant {tokens[0]!r}")
    nv, nf = int(tokens[pos]), int(tokens[pos + 1])
    pos += 3
    V = np.array(tokens[pos:pos + 3 * nv], dtype=np.float64).reshape(nv, 3)
    pos += 3 * nv
    rest = np.array(tokens[pos:], dtype=np.int64)
    if rest.size < 4 * nf or not np.all(rest[: 4 * nf].reshape(nf, 4)[:, 0] == 3):
        raise ValueError(f"{path}: only triangle faces are supported")
    F = rest[: 4 * nf].reshape(nf, 4)[:, 1:].copy()
    if F.min() < 0 or F.max() >= nv:
        raise ValueError(f"{path}: face index out of range")
    return V, F


def orient_faces(V, F):
    """Consistent winding per connected component (BFS over edge-adjacent faces), then outward.

    Returns (F_oriented, number of faces flipped)."""
    F = F.copy()
    nf = len(F)
    # undirected edge -> faces using it
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fid = np.tile(np.arange(nf), 3)
    key = np.minimum(e[:, 0], e[:, 1]) * (len(V) + 1) + np.maximum(e[:, 0], e[:, 1])
    order = np.argsort(key, kind="stable")
    key_s, fid_s = key[order], fid[order]
    adj = [[] for _ in range(nf)]
    start = 0
    n = len(key_s)
    while start < n:
        end = start + 1
        while end < n and key_s[end] == key_s[start]:
            end += 1
        if end - start == 2:  # manifold interior edge
            a, b = fid_s[start], fid_s[start + 1]
            adj[a].append(b)
            adj[b].append(a)
        start = end

    def directed(f):
        a, b, c = F[f]
        return {(a, b), (b, c), (c, a)}

    seen = np.zeros(nf, dtype=bool)
    flipped = 0
    comp = np.full(nf, -1)
    ncomp = 0
    for seed in range(nf):
        if seen[seed]:
            continue
        seen[seed] = True
        comp[seed] = ncomp
        q = deque([seed])
        while q:
            f = q.popleft()
            df = directed(f)
            for g in adj[f]:
                if seen[g]:
                    continue
                seen[g] = True
                comp[g] = ncomp
                a, b, c = F[g]
                if (a, b) in df or (b, c) in df or (c, a) in df:  # same direction = inconsistent
                    F[g] = (a, c, b)
                    flipped += 1
                q.append(g)
        ncomp += 1
    # outward: positive signed volume per component
    vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]]))
    for c in range(ncomp):
        m = comp == c
        if vol[m].sum() < 0:
            F[m] = F[m][:, [0, 2, 1]]
    return F, flipped


def write_map(path, p2p, comments):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        for c in comments:
            f.write("# " + c + "\n")
        f.write("\n".join(str(int(x)) for x in p2p))
        f.write("\n")
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("out_map")
    ap.add_argument("--timing-json", help="write load/compute/total seconds here")
    ap.add_argument("--k", type=int, default=30, help="functional map size before ZoomOut")
    ap.add_argument("--zo-nit", type=int, default=16, help="ZoomOut iterations")
    ap.add_argument("--zo-step", type=int, default=5, help="ZoomOut size increase per iteration")
    ap.add_argument("--k-process", type=int, default=128, help="Laplacian eigenpairs computed")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args()

    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    t0 = time.perf_counter()
    Vs, Fs = read_off(args.src)
    Vd, Fd = read_off(args.dst)
    Fs, flip_s = orient_faces(Vs, Fs)
    Fd, flip_d = orient_faces(Vd, Fd)
    t1 = time.perf_counter()

    mesh_dst = TriMesh(Vd, Fd, area_normalize=True, center=True)  # mesh1
    mesh_src = TriMesh(Vs, Fs, area_normalize=True, center=True)  # mesh2
    model = FunctionalMapping(mesh_dst, mesh_src)
    model.preprocess(descr_type="WKS", subsample_step=2, k_process=args.k_process, verbose=args.verbose)
    model.fit(K=args.k, w_descr=1e0, w_lap=1e-1, w_dcomm=1e0, w_orient=1e0, verbose=args.verbose)
    fm_zo = model.zoomout_refine(nit=args.zo_nit, step=args.zo_step, verbose=args.verbose)
    p2p_21 = np.asarray(model.get_p2p(fm_zo), dtype=np.int64)  # SRC vertex -> DST vertex
    t2 = time.perf_counter()
    if p2p_21.shape != (len(Vs),):
        sys.exit(f"pyfm_match: unexpected map shape {p2p_21.shape}, expected ({len(Vs)},)")

    write_map(args.out_map, p2p_21, [
        "pyFM (pyfmaps) dense map: line i = DST vertex of SRC vertex i (0-based)",
        f"src {args.src} ({len(Vs)} vertices)",
        f"dst {args.dst} ({len(Vd)} vertices)",
        f"options WKS subsample_step=2 K={args.k} w_descr=1 w_lap=0.1 w_dcomm=1 w_orient=1 "
        f"zoomout nit={args.zo_nit} step={args.zo_step} k_process={args.k_process}",
    ])
    t3 = time.perf_counter()
    timing = {"load_s": t1 - t0, "compute_s": t2 - t1, "total_s": t3 - t0,
              "faces_reoriented_src": flip_s, "faces_reoriented_dst": flip_d}
    if args.timing_json:
        with open(args.timing_json, "w") as f:
            json.dump(timing, f)
    print(f"pyfm_match: {len(Vs)} -> {len(Vd)} vertices, load {t1 - t0:.2f} s, compute {t2 - t1:.2f} s",
          file=sys.stderr)


if __name__ == "__main__":
    main()
