#!/usr/bin/env python3
"""Per-stage speed and peak memory of spectral_corr, against a baseline binary in the same run.

    bench/speed.py --bin build/bin/spectral_corr --baseline OLD_BINARY [--runs 3] [--threads 2]
                   [--pairs tosca_r5k:cat0:cat1 tosca:michael0:michael3 ...] [--peer PYTHON]

Each pair is run `--runs` times by each binary, the binaries interleaved run by run (the machine
is shared and noisy: interleaving exposes both to the same load). Every run is a cold process
(reading the meshes and writing the map included): wall time and peak RSS from /usr/bin/time, the
per-stage times from `-v`. Prints medians per binary and stage, the baseline/new ratio, and
whether the two binaries' maps agree (comment lines aside). With --peer PYTHON (a Python with
pyfmaps, e.g. bench/.venv/bin/python after bench/run.sh set it up) the peer, bench/pyfm_match.py,
runs interleaved with them too, and the table gets its wall time and the peer/new ratio.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.environ.get("SC_SHARED_DATA", os.path.join(HERE, "..", "..", "shared", "data"))
STAGES = ["geodesic setup", "sampling", "MDS+align", "assignment", "verification", "refinement", "dense", "spectral refinement", "flip-free choice", "extrinsic refinement", "proxy", "total"]
DEFAULT_PAIRS = ["tosca_r5k:cat0:cat1", "tosca_r5k:michael0:michael1", "tosca_r5k:horse0:horse5"]


def mesh(dataset, name):
    return os.path.join(DATA, dataset, "meshes", name + ".off.gz")


def run_once(binary, src, dst, out, threads):
    cmd = ["/usr/bin/time", "-f", "__wall %e __rss %M", binary, src, dst, "-o", out, "-v", "-t", str(threads)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{binary} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    r = {}
    m = re.search(r"__wall ([\d.]+) __rss (\d+)", p.stderr)
    r["wall"], r["rss_mb"] = float(m.group(1)), int(m.group(2)) / 1024.0
    line = re.search(r"time \(s\): (.*)", p.stderr).group(1)
    for stage in STAGES:
        m = re.search(r"(?:^|, )" + re.escape(stage) + r" ([\d.]+)", line)
        r[stage] = float(m.group(1)) if m else 0.0  # a stage an older binary does not have
    return r


def run_peer(python, src, dst, out):
    cmd = ["/usr/bin/time", "-f", "__wall %e __rss %M", python, os.path.join(HERE, "pyfm_match.py"), src, dst, out]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"pyfm_match.py failed ({p.returncode}):\n{p.stderr[-2000:]}")
    m = re.search(r"__wall ([\d.]+) __rss (\d+)", p.stderr)
    return {"wall": float(m.group(1)), "rss_mb": int(m.group(2)) / 1024.0}


def map_rows(path):
    with open(path) as f:
        return [l for l in f if not l.startswith("#")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--baseline", required=True)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--pairs", nargs="*", default=DEFAULT_PAIRS, help="dataset:src:dst")
    ap.add_argument("--peer", help="Python interpreter with pyfmaps: also time bench/pyfm_match.py")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="sc_speed_")
    cols = ["wall", "rss_mb"] + STAGES
    print(f"| pair | binary | {' | '.join(cols)} |")
    print("|" + "---|" * (len(cols) + 2))
    for spec in a.pairs:
        dataset, s, d = spec.split(":")
        res = {"new": [], "baseline": []}
        peer = []
        for run in range(a.runs):
            for tag, binary in (("baseline", a.baseline), ("new", a.bin)):
                res[tag].append(run_once(binary, mesh(dataset, s), mesh(dataset, d),
                                         os.path.join(tmp, f"{tag}.map"), a.threads))
            if a.peer:
                peer.append(run_peer(a.peer, mesh(dataset, s), mesh(dataset, d), os.path.join(tmp, "peer.map")))
        same = map_rows(os.path.join(tmp, "new.map")) == map_rows(os.path.join(tmp, "baseline.map"))
        med = {tag: {c: statistics.median(r[c] for r in rs) for c in cols} for tag, rs in res.items()}
        for tag in ("baseline", "new"):
            print(f"| {dataset} {s}->{d} | {tag} | " + " | ".join(f"{med[tag][c]:.2f}" for c in cols) + " |")
        ratio = {c: med["baseline"][c] / med["new"][c] if med["new"][c] > 0 else float("nan") for c in cols}
        print(f"| {dataset} {s}->{d} | ratio baseline/new (maps {'identical' if same else 'DIFFER'}) | "
              + " | ".join(f"{ratio[c]:.2f}x" for c in cols) + " |")
        if peer:
            pw = statistics.median(r["wall"] for r in peer)
            pr = statistics.median(r["rss_mb"] for r in peer)
            print(f"| {dataset} {s}->{d} | peer (pyFM) | {pw:.2f} | {pr:.0f} |" + " |" * len(STAGES))
            print(f"| {dataset} {s}->{d} | ratio peer/new | {pw / med['new']['wall']:.2f}x | |" + " |" * len(STAGES))
    print(f"\nmedians of {a.runs} interleaved runs per binary, --threads {a.threads}; wall and peak RSS (MB) "
          f"of the whole process, stage times from -v (s)")


if __name__ == "__main__":
    main()
