#!/usr/bin/env python3
"""Wall time and peak memory of spectral_corr against the vertex count #V and the sample count N.

    bench/scaling.py [--bin build/bin/spectral_corr] [--runs 3] [--threads 2] [--big]

#V: TOSCA pairs at 5k (tosca_r5k cat0->cat1), 15.8k (centaur0->centaur1), 27.9k (cat0->cat1),
52.6k (michael0->michael1), and with --big a ~210k pair made by one 1-to-4 midpoint subdivision
of michael0 and michael1 (same connectivity, so still the identity ground truth; written to a
temporary folder, never into the project). N: 100 ... 1000 base vertices on the 5k pair.
Medians of --runs cold runs (1 run for the subdivided pair); wall and peak RSS from
/usr/bin/time, stages from -v.
"""
import argparse
import gzip
import os
import re
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.environ.get("SC_SHARED_DATA", os.path.join(HERE, "..", "..", "shared", "data"))
STAGES = ["sampling", "assignment", "verification", "refinement", "dense", "spectral refinement", "flip-free choice", "extrinsic refinement", "proxy", "total"]


def read_off_gz(path):
    with gzip.open(path, "rt") as f:
        tokens = [t for line in f for t in line.split("#")[0].split()]
    nv, nf = int(tokens[1]), int(tokens[2])
    vals = tokens[4:]
    V = [tuple(map(float, vals[3 * i:3 * i + 3])) for i in range(nv)]
    rest = vals[3 * nv:]
    F = [tuple(map(int, rest[4 * i + 1:4 * i + 4])) for i in range(nf)]
    return V, F


def subdivide(V, F):
    """One 1-to-4 midpoint subdivision; new vertices numbered by first appearance (same for every
    mesh with the same face list, so correspondence stays the identity)."""
    V = list(V)
    mid = {}
    out = []

    def m(a, b):
        key = (a, b) if a < b else (b, a)
        if key not in mid:
            mid[key] = len(V)
            V.append(tuple((x + y) / 2 for x, y in zip(V[a], V[b])))
        return mid[key]

    for a, b, c in F:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
    return V, out


def write_off(path, V, F):
    with open(path, "w") as f:
        f.write(f"OFF\n{len(V)} {len(F)} 0\n")
        f.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in V)
        f.writelines(f"3 {a} {b} {c}\n" for a, b, c in F)


def run(binary, src, dst, threads, extra=()):
    out = tempfile.mktemp(suffix=".map")
    cmd = ["/usr/bin/time", "-f", "__wall %e __rss %M", binary, src, dst, "-o", out, "-v", "-t", str(threads), *extra]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stderr[-2000:]}")
    os.unlink(out)
    m = re.search(r"__wall ([\d.]+) __rss (\d+)", p.stderr)
    r = {"wall": float(m.group(1)), "rss_mb": int(m.group(2)) / 1024.0}
    line = re.search(r"time \(s\): (.*)", p.stderr).group(1)
    for s in STAGES:
        m = re.search(r"(?:^|, )" + re.escape(s) + r" ([\d.]+)", line)
        r[s] = float(m.group(1)) if m else 0.0  # a stage an older binary does not have
    r["nv"] = int(re.search(r"\((\d+) vertices, \d+ base pairs\)", p.stderr).group(1))
    return r


def median_row(rs):
    return {k: statistics.median(r[k] for r in rs) for k in rs[0]}


def table(title, key_name, rows):
    cols = ["wall", "rss_mb"] + STAGES
    print(f"\n{title}\n\n| {key_name} | #V | " + " | ".join(cols) + " |\n|" + "---|" * (len(cols) + 2))
    for key, r in rows:
        print(f"| {key} | {r['nv']} | " + " | ".join(f"{r[c]:.2f}" for c in cols) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(HERE, "..", "build", "bin", "spectral_corr"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--big", action="store_true", help="also the ~210k subdivided pair")
    a = ap.parse_args()
    mesh = lambda d, n: os.path.join(DATA, d, "meshes", n + ".off.gz")
    pairs = [("tosca_r5k cat0->cat1", mesh("tosca_r5k", "cat0"), mesh("tosca_r5k", "cat1")),
             ("tosca centaur0->centaur1", mesh("tosca", "centaur0"), mesh("tosca", "centaur1")),
             ("tosca cat0->cat1", mesh("tosca", "cat0"), mesh("tosca", "cat1")),
             ("tosca michael0->michael1", mesh("tosca", "michael0"), mesh("tosca", "michael1"))]
    rows = [(name, median_row([run(a.bin, s, d, a.threads) for _ in range(a.runs)])) for name, s, d in pairs]
    if a.big:
        tmp = tempfile.mkdtemp(prefix="sc_scaling_")
        paths = []
        for n in ("michael0", "michael1"):
            V, F = subdivide(*read_off_gz(mesh("tosca", n)))
            paths.append(os.path.join(tmp, n + "_sub.off"))
            write_off(paths[-1], V, F)
        rows.append(("michael0->michael1 subdivided once", run(a.bin, paths[0], paths[1], a.threads)))
    table(f"Against #V (default 400 base vertices, --threads {a.threads}, medians of {a.runs} runs)", "pair", rows)
    src, dst = pairs[0][1], pairs[0][2]
    n_rows = [(n, median_row([run(a.bin, src, dst, a.threads, ["-n", str(n)]) for _ in range(a.runs)]))
              for n in (100, 200, 400, 700, 1000)]
    table(f"Against the sample count N (tosca_r5k cat0->cat1, --threads {a.threads})", "N", n_rows)


if __name__ == "__main__":
    main()
