#!/usr/bin/env python3
"""Replay the dense verification's choice with other judges, offline, from every hypothesis' map.

    bench/.venv/bin/python bench/judge_replay.py collect --bin build/bin --out DIR [--jobs 2] [--extra "--verify 8"]
    bench/.venv/bin/python bench/judge_replay.py score DIR
    bench/.venv/bin/python bench/judge_replay.py replay DIR [--threshold 0.06] [--max-candidates 6]

collect: runs `spectral_corr -v --hypothesis-maps` on the FAUST 5k test pairs (all 161) and the
48 TOSCA 5k pairs of bench/accuracy.py, one directory per pair (DIR/SET/SRC_DST: the log and
every hypothesis' screened map with its verification score in the header). --extra passes more
options (with "--verify 8" every distinct solution is verified, and replay's --max-candidates
replays a smaller limit: the verification takes the selection's choice first, then the rest by
consistency, so the first N verified are the ones a limit of N would verify).
score: for each pair, the Euclidean error (direct and against the mirrored truth, over the
corres/*.vts rows, divided by sqrt(target area)) of every hypothesis' map, and the residual of the
maps in 30 ... 200 eigenfunctions of pyFM's cotan basis (200 functions per mesh,
cached in DIR/basis); written to res.json beside the maps.
replay: the verification's rule (orientation filter, then the lowest residual, a challenger
replacing the incumbent only when lower by the margin) with the residual in k eigenfunctions, for
each k and margin, and with a guard (a challenger must also be within a factor 1 + g of the
incumbent's residual in the 30 functions the maps were refined in); prints the pairs whose chosen hypothesis is wrong (direct error above the
threshold: Euclidean, so lower than the benchmark's geodesic 0.1) per set. The first line replays
the pipeline's own residual (30 functions of its basis, from the map headers) and must reproduce
its choice on every pair.

An experiment's tool: the benchmark's scores come from bench/accuracy.py (geodesic errors).
"""
import argparse
import glob
import gzip
import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "shared", "data")
KS = [30, 60, 90, 120, 150, 200]


def pairs():
    out = [("faust_r5k", *l.split()) for l in open(os.path.join(DATA, "faust_r5k", "test_pairs.txt")) if l.strip()]
    sys.path.insert(0, HERE)
    from run_benchmark import tosca_pairs  # the paper protocol's 48 TOSCA pairs

    out += [("tosca_r5k", s, t) for _, s, t in tosca_pairs("tosca_r5k")]
    return out


def collect(a):
    def run(p):
        set_, s, t = p
        d = os.path.join(a.out, set_, f"{s}_{t}")
        if os.path.exists(os.path.join(d, "final.txt")):
            return
        os.makedirs(d, exist_ok=True)
        m = os.path.join(DATA, set_, "meshes")
        with open(os.path.join(d, "log"), "w") as log:
            subprocess.run([os.path.join(a.bin, "spectral_corr"), f"{m}/{s}.off.gz", f"{m}/{t}.off.gz", "-o",
                            os.path.join(d, "final.txt"), "-v", "-t", "1", "--hypothesis-maps", d, *a.extra.split()],
                           stderr=log, check=True)

    with ThreadPoolExecutor(a.jobs) as ex:
        list(ex.map(run, pairs()))


def read_map(path):
    return np.array([int(l) for l in open(path) if not l.startswith("#")])


def score(a):
    from pyFM.mesh import TriMesh

    cache = os.path.join(a.dir, "basis")
    os.makedirs(cache, exist_ok=True)

    def basis(set_, name):
        c = os.path.join(cache, f"{set_}_{name}.npz")
        if not os.path.exists(c):
            off = os.path.join(cache, f"{set_}_{name}.off")
            with gzip.open(os.path.join(DATA, set_, "meshes", name + ".off.gz")) as f:
                open(off, "wb").write(f.read())
            m = TriMesh(off)
            m.process(k=200, intrinsic=False, verbose=False)
            np.savez(c, phi=m.eigenvectors, a=m.vertex_areas, X=m.vertlist)
            os.remove(off)
        z = np.load(c)
        return z["phi"], z["a"], z["X"]

    def vts(set_, name, sym=False):
        return np.loadtxt(os.path.join(DATA, set_, "corres", name + (".sym" if sym else "") + ".vts"), dtype=int) - 1

    for d in sorted(glob.glob(os.path.join(a.dir, "*", "*_*"))):
        if os.path.exists(os.path.join(d, "res.json")) or not os.path.exists(os.path.join(d, "final.txt")):
            continue
        set_ = os.path.basename(os.path.dirname(d))
        s, t = re.match(r"(.*?\d+)_(.*)", os.path.basename(d)).groups()
        log = open(os.path.join(d, "log")).read()
        verified = [int(x) - 1 for x in re.findall(r"verified hypothesis (\d+)", log)]
        chosen = [int(x) - 1 for x in re.findall(r"hypothesis (\d+) \(chosen\)", log)]
        phs, area, _ = basis(set_, s)
        pht, area_t, Xt = basis(set_, t)
        W = np.sqrt(area)[:, None]
        # pyFM's eigenfunctions are orthonormal in the lumped mass: W * phs has orthonormal columns,
        # so the least-squares fit is a projection and the residual is what the projection misses.
        Ws = W * phs
        assert np.allclose(Ws.T @ Ws, np.eye(Ws.shape[1]), atol=1e-6), "basis not mass-orthonormal"
        gs, gt, gm = vts(set_, s), vts(set_, t), vts(set_, t, True)
        unit = np.sqrt(area_t.sum())
        out = {"verified": verified, "chosen": chosen, "maps": {}}
        images = {}
        for f in glob.glob(os.path.join(d, "hypothesis_*.txt")):
            name = os.path.basename(f)[:-4]
            m = read_map(f)
            images[name] = Xt[m]
            e = {"err": [float(np.linalg.norm(Xt[m[gs]] - Xt[g], axis=1).mean() / unit) for g in (gt, gm)]}
            header = [l for l in open(f) if l.startswith("# screened")][0]
            res30, ratio = re.findall(r"[0-9.]+(?:e-?\d+)?|nan", header)[:2]
            e["res30"], e["ratio"] = float(res30), float(ratio)
            e["res"] = []
            for k in KS:
                T = W * pht[m, :k]
                C = Ws[:, :k].T @ T
                e["res"].append(float(((T ** 2).sum() - (C ** 2).sum()) / area.sum() / k))
            out["maps"][name] = e
        # how far apart two hypotheses' maps are: the mean distance between the images of each
        # source vertex, over sqrt(target area)
        for a_, e in out["maps"].items():
            e["apart"] = {b: float(np.linalg.norm(images[a_] - images[b], axis=1).mean() / unit) for b in images}
        json.dump(out, open(os.path.join(d, "res.json"), "w"))
        print(d, flush=True)


def choose(d, k_index, margin, max_candidates=None, guard=None, apart=None):
    """The verification's rule (verification.h, map_choice.h) on the stored scores. With a guard g a
    challenger must also have res30 <= (1 + g) * the chosen one's res30. With apart D the residual
    in k functions (and the margin) judges only a challenger whose map is more than D from the
    chosen one's (a twin: another branch of the body's near-symmetries); a nearer one is judged as
    the pipeline judges it (res30, margin 0.1)."""
    ver = d["verified"][:max_candidates]
    if len(ver) <= 1:
        return d["chosen"][0]
    maps = d["maps"]
    m = lambda h: maps[f"hypothesis_{h + 1}"]
    residual = lambda h: m(h)["res30"] if k_index is None else m(h)["res"][k_index]
    res30 = lambda h: m(h)["res30"]
    reverses = lambda h: m(h)["ratio"] > 1
    any_preserving = any(not reverses(h) for h in ver)
    eligible = [h for h in ver if not any_preserving or not reverses(h)]
    chosen = ver[0] if ver[0] in eligible else None
    for h in ver[1:]:
        if h not in eligible:
            continue
        if chosen is None:
            chosen = h
            continue
        far = apart is None or m(h)["apart"][f"hypothesis_{chosen + 1}"] > apart
        judge, mg = (residual, margin) if far else (res30, 0.1)
        if judge(h) >= (1 - (mg if chosen == ver[0] else 0)) * judge(chosen):
            continue
        if guard is not None and res30(h) > (1 + guard) * res30(chosen):
            continue
        chosen = h
    return chosen


def replay(a):
    rows = [(f.split(os.sep)[-3], f.split(os.sep)[-2], json.load(open(f)))
            for f in sorted(glob.glob(os.path.join(a.dir, "*", "*", "res.json")))]
    mc = a.max_candidates
    mismatches = [p for _, p, d in rows if choose(d, None, 0.1, mc) != d["chosen"][0]]
    print(f"{len(rows)} pairs; the pipeline's own rule reproduced on all but {len(mismatches)} {mismatches}")

    def line(label, k_index, margin, guard=None, apart=None):
        per_set = {}
        for set_, pair, d in rows:
            e = d["maps"][f"hypothesis_{choose(d, k_index, margin, mc, guard, apart) + 1}"]["err"][0]
            r = per_set.setdefault(set_, [0, 0.0, []])
            r[0] += 1
            r[1] += e
            if e > a.threshold:
                r[2].append(pair)
        print(label + "  " + "  ".join(f"{s}: {len(r[2])} wrong of {r[0]}, mean {r[1] / r[0]:.4f} {r[2]}"
                                        for s, r in sorted(per_set.items())))

    line("pipeline (30 functions of its own basis), margin 0.10", None, 0.1)
    for ki, k in enumerate(KS):
        for margin in (0.0, 0.05, 0.1, 0.15):
            line(f"k={k:3d} margin {margin:.2f}", ki, margin)
    for ki, k in enumerate(KS):
        for margin in (0.0, 0.05, 0.1):
            for guard in a.guards:
                line(f"k={k:3d} margin {margin:.2f} guard {guard:.2f}", ki, margin, guard)
            for apart in a.aparts:
                line(f"k={k:3d} margin {margin:.2f} apart {apart:.2f}", ki, margin, None, apart)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--bin", required=True)
    c.add_argument("--out", required=True)
    c.add_argument("--jobs", type=int, default=2)
    c.add_argument("--extra", default="", help="more spectral_corr options, e.g. \"--verify 8\"")
    s = sub.add_parser("score")
    s.add_argument("dir")
    r = sub.add_parser("replay")
    r.add_argument("dir")
    r.add_argument("--threshold", type=float, default=0.06)
    r.add_argument("--max-candidates", type=int, default=None, help="replay a verification of at most N candidates")
    r.add_argument("--guards", type=float, nargs="*", default=[0.0, 0.1, 0.25, 0.5])
    r.add_argument("--aparts", type=float, nargs="*", default=[0.1, 0.15, 0.2, 0.3])
    a = ap.parse_args()
    {"collect": collect, "score": score, "replay": replay}[a.cmd](a)


if __name__ == "__main__":
    main()
