#!/usr/bin/env python3
"""Quick accuracy check of one spectral_corr build (and optional extra flags) on the shared sets.

    bench/accuracy.py --bin build/bin --set tosca_r5k [--set faust_r5k --faust-pairs 161]
                      [--extra "--zoomout 0"] [--jobs 2] [--out /tmp/acc] [--compare-peer DIR]

Runs every pair, scores it with spectral_eval (direct, and with the left/right flip accepted)
and prints one line per pair and a summary per set: incorrect (direct mean > 0.1), flips
(direct mean > 0.1 but flip-accepted mean <= 0.1), mean direct error, mean flip-accepted error,
fraction of points within 0.25. Maps and scores are kept in --out (reused when the binary, the
flags and the pair are unchanged). --compare-peer DIR scores maps DIR/<set>/<src>-<dst>.map
(e.g. pyFM's, cached by bench/run.sh) with the same scorer and counts the pairs on which this
build is at least as accurate. The full report with pyFM side by side is bench/run.sh.
"""
import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_benchmark as rb  # noqa: E402  (pair lists, paths and ground-truth arguments)


def score(args, dataset, cls, src, dst, map_path):
    cmd = [os.path.join(args.bin, "spectral_eval"), rb.mesh_path(dataset, src), rb.mesh_path(dataset, dst),
           map_path, "--json", "--threads", "1"] + rb.eval_gt_args(dataset, cls, src, dst, args)
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return {"error": p.stderr.strip()[-300:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def run_pair(args, key, dataset, cls, src, dst):
    folder = os.path.join(args.out, dataset)
    os.makedirs(folder, exist_ok=True)
    stem = os.path.join(folder, f"{src}-{dst}")
    cache = stem + ".json"
    if os.path.exists(cache):
        r = json.load(open(cache))
        if r.get("key") == key:
            return r
    t0 = time.perf_counter()
    cmd = [os.path.join(args.bin, "spectral_corr"), rb.mesh_path(dataset, src), rb.mesh_path(dataset, dst),
           "-o", stem + ".map", "-v", "--threads", str(args.threads)] + args.extra.split()
    p = subprocess.run(cmd, capture_output=True, text=True)
    with open(stem + ".log", "w") as log:  # the run's report (hypotheses, verification, flip-free choice)
        log.write(p.stderr)
    r = {"key": key, "dataset": dataset, "cls": cls, "src": src, "dst": dst, "seconds": time.perf_counter() - t0}
    if p.returncode != 0:
        r["error"] = f"exit {p.returncode}: {p.stderr.strip()[-300:]}"
    else:
        r["eval"] = score(args, dataset, cls, src, dst, stem + ".map")
    json.dump(r, open(cache, "w"))
    return r


def direct_and_flip(ev):
    """(direct mean, flip-accepted mean, fraction within 0.25 direct) from spectral_eval's JSON."""
    direct = ev.get("mean_direct", ev.get("mean"))
    flip = ev.get("mean", direct)
    within = ev.get("within_0.25_direct", ev.get("within_0.25"))
    return direct, flip, within


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(rb.ROOT, "build", "bin"))
    ap.add_argument("--set", action="append", dest="sets", choices=rb.DATASETS)
    ap.add_argument("--faust-pairs", type=int, default=161, help="faust_r5k pairs from test_pairs.txt (0 = all)")
    ap.add_argument("--max-pairs-per-class", type=int, default=0, help="tosca pairs per class (0 = all)")
    ap.add_argument("--max-pairs-per-class-full", type=int, default=0)
    ap.add_argument("--samples-full", type=int, default=5000, help="points scored per full-resolution pair")
    ap.add_argument("--extra", default="", help="extra spectral_corr flags")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="/tmp/spectral_corr_accuracy")
    ap.add_argument("--quiet", action="store_true", help="summary only")
    ap.add_argument("--compare-peer", metavar="DIR",
                    help="also score DIR/<set>/<src>-<dst>.map (e.g. pyFM's) and count the pairs this build "
                         "is at least as accurate on (direct error)")
    args = ap.parse_args()
    args.quick = False
    sets = args.sets or ["tosca_r5k"]
    binary = os.path.join(args.bin, "spectral_corr")
    key = hashlib.sha1(open(binary, "rb").read()).hexdigest()[:12] + " " + args.extra
    for dataset in sets:
        pairs = rb.select_pairs(dataset, args)
        with ThreadPoolExecutor(args.jobs) as pool:
            results = list(pool.map(lambda p: run_pair(args, key, dataset, *p), pairs))
        rows = []
        for r in results:
            ev = r.get("eval", {})
            if "error" in r or "error" in ev:
                print(f"{dataset} {r['src']}->{r['dst']}: ERROR {r.get('error') or ev.get('error')}")
                continue
            d, f, w = direct_and_flip(ev)
            rows.append((r, d, f, w))
            if not args.quiet:
                tag = "INCORRECT" if f > rb.INCORRECT else ("FLIP" if d > rb.INCORRECT else "")
                print(f"{dataset} {r['src']:>12}->{r['dst']:<12} direct {d:.4f} flip-accepted {f:.4f} "
                      f"{r['seconds']:.1f}s {tag}")
        if not rows:
            continue
        incorrect = sum(f > rb.INCORRECT for _, d, f, _ in rows)
        flips = sum(d > rb.INCORRECT >= f for _, d, f, _ in rows)
        within = [w for *_, w in rows if w is not None]
        print(f"== {dataset} [{args.extra}] {len(rows)} pairs: incorrect {incorrect}, flips {flips}, "
              f"mean direct {statistics.mean(d for _, d, _, _ in rows):.4f}, "
              f"mean flip-accepted {statistics.mean(f for _, _, f, _ in rows):.4f}, "
              + (f"within 0.25 {statistics.mean(within):.4f}, " if within else "")
              + f"median time {statistics.median(r['seconds'] for r, *_ in rows):.2f}s")
        if args.compare_peer:
            compare_peer(args, dataset, rows)


def compare_peer(args, dataset, rows):
    """Score the peer's cached maps of the same pairs with the same scorer; per-pair comparison."""
    peer, both = [], []
    for r, d, f, _ in rows:
        stem = os.path.join(args.compare_peer, dataset, f"{r['src']}-{r['dst']}")
        if not os.path.exists(stem + ".map"):
            continue
        cache = stem + ".score.json"
        ev = json.load(open(cache)) if os.path.exists(cache) else None
        if ev is None:
            ev = score(args, dataset, r["cls"], r["src"], r["dst"], stem + ".map")
            if "error" not in ev:
                json.dump(ev, open(cache, "w"))
        if "error" in ev:
            print(f"{dataset} peer {r['src']}->{r['dst']}: ERROR {ev['error']}")
            continue
        pd, pf, _ = direct_and_flip(ev)
        peer.append((pd, pf))
        both.append((d, pd))
    if not peer:
        print(f"== {dataset} peer: no maps in {args.compare_peer}")
        return
    incorrect = sum(pf > rb.INCORRECT for _, pf in peer)
    flips = sum(pd > rb.INCORRECT >= pf for pd, pf in peer)
    at_least = sum(d <= pd for d, pd in both)
    print(f"== {dataset} peer ({args.compare_peer}) {len(peer)} pairs: incorrect {incorrect}, flips {flips}, "
          f"mean direct {statistics.mean(pd for pd, _ in peer):.4f}, "
          f"mean flip-accepted {statistics.mean(pf for _, pf in peer):.4f}; this build at least as accurate "
          f"(direct) on {at_least} of {len(both)} pairs, within 10% on "
          f"{sum(d <= 1.1 * pd for d, pd in both)}; mean direct on the same pairs: this build "
          f"{statistics.mean(d for d, _ in both):.4f}, peer {statistics.mean(pd for _, pd in both):.4f}")


if __name__ == "__main__":
    main()
