#!/usr/bin/env python3
"""Dataset benchmark of spectral_corr against the pyFM peer (issue 5).

Orchestration only: every map comes from `spectral_corr` or `bench/pyfm_match.py`, every error
from `spectral_eval` (the same scorer for both methods). Run it through `bench/run.sh`, which
sets up the Python environment and the build first. See bench/README.md ("Dataset benchmark").

Writes bench/results/<YYYY-MM-DD>/: report.md, results.json, curves.png, color_transfer.png,
viz/*.ply; scratch files (maps, curves, logs, per-pair caches) go to work/ below it.
Finished pairs are cached in work/ (keyed by the binary's mtime and the options), so a rerun
on the same day only does what is missing; --fresh ignores the cache.
"""
import argparse
import datetime
import json
import os
import platform
import re
import shlex
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DATA = os.path.normpath(os.path.join(ROOT, "..", "shared", "data"))
INCORRECT = 0.1  # a pair is incorrect when its flip-accepted mean error exceeds this
DATASETS = ("tosca_r5k", "faust_r5k", "tosca")
CLASSES = ("cat", "centaur", "david", "dog", "horse", "michael", "victoria", "wolf")


# ---------------------------------------------------------------------------------------------
# pairs


def _num(name):
    m = re.search(r"(\d+)$", name)
    return int(m.group(1)) if m else -1


def tosca_pairs(folder):
    """The paper's protocol: <class>0 -> every other mesh of its class present in folder."""
    names = sorted((f[:-len(".off.gz")] for f in os.listdir(os.path.join(DATA, folder, "meshes"))
                    if f.endswith(".off.gz")), key=lambda n: (re.sub(r"\d+$", "", n), _num(n)))
    pairs = []
    for cls in CLASSES:
        members = [n for n in names if re.sub(r"\d+$", "", n) == cls]
        if cls + "0" not in members:
            continue
        pairs += [(cls, cls + "0", n) for n in members if n != cls + "0"]
    return pairs


def faust_pairs(count):
    """`count` pairs spread evenly over faust_r5k/test_pairs.txt (every k-th line, in file order).

    Class = 'intra-subject' (same person, other pose) or 'inter-subject'; subject = XXX // 10."""
    lines = [l.split() for l in open(os.path.join(DATA, "faust_r5k", "test_pairs.txt")) if l.strip()]
    if count and count < len(lines):
        step = len(lines) / count
        lines = [lines[int(i * step)] for i in range(count)]
    out = []
    for a, b in lines:
        cls = "intra-subject" if _num(a) // 10 == _num(b) // 10 else "inter-subject"
        out.append((cls, a, b))
    return out


def select_pairs(dataset, args):
    if dataset == "faust_r5k":
        pairs = faust_pairs(3 if args.quick else args.faust_pairs)
    else:
        pairs = tosca_pairs(dataset)
        limit = args.max_pairs_per_class if dataset == "tosca_r5k" else args.max_pairs_per_class_full
        if args.quick:
            limit = 1
        if limit:
            kept, seen = [], {}
            for p in pairs:
                seen[p[0]] = seen.get(p[0], 0) + 1
                if seen[p[0]] <= limit:
                    kept.append(p)
            pairs = kept
        if args.quick:
            want = ("cat", "wolf") if dataset == "tosca_r5k" else ("wolf", "centaur")
            pairs = [p for p in pairs if p[0] in want]
    return pairs


def mesh_path(dataset, name):
    return os.path.join(DATA, dataset, "meshes", name + ".off.gz")


def eval_gt_args(dataset, cls, src, dst, args):
    if dataset == "tosca":
        return ["--sym", os.path.join(DATA, "tosca", "sym", cls + ".sym"), "--one-based",
                "--samples", str(args.samples_full)]
    c = os.path.join(DATA, dataset, "corres")
    return ["--gt-src", os.path.join(c, src + ".vts"), "--gt-dst", os.path.join(c, dst + ".vts"),
            "--gt-dst-sym", os.path.join(c, dst + ".sym.vts")]


def vertex_count(path):
    import gzip
    with gzip.open(path, "rt") as f:
        for line in f:
            t = line.split("#")[0].split()
            if t and t[0] != "OFF":
                return int(t[0])
    return -1


# ---------------------------------------------------------------------------------------------
# running a child


def run_measured(cmd, log_path):
    """Run cmd, return (returncode, wall seconds, peak RSS in MB, stdout, stderr).

    Peak memory = ru_maxrss of the child from wait4 (the child's own peak resident set)."""
    t0 = time.perf_counter()
    with open(log_path + ".out", "w") as out, open(log_path + ".err", "w") as err:
        p = subprocess.Popen(cmd, stdout=out, stderr=err)
        _, status, ru = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    with open(log_path + ".out") as f:
        so = f.read()
    with open(log_path + ".err") as f:
        se = f.read()
    return p.returncode, wall, ru.ru_maxrss / 1024.0, so, se


def evaluate(args, dataset, cls, src, dst, map_path, tag, work):
    curve = os.path.join(work, tag + ".curve.csv")
    cmd = [args.spectral_eval, mesh_path(dataset, src), mesh_path(dataset, dst), map_path, "--json",
           "--curve", curve, "--threads", str(args.threads)] + eval_gt_args(dataset, cls, src, dst, args)
    rc, wall, _, so, se = run_measured(cmd, os.path.join(work, tag + ".eval"))
    if rc != 0:
        return {"error": f"spectral_eval exit {rc}: {se.strip()[-400:]}", "command": shlex.join(cmd)}
    ev = json.loads(so.strip().splitlines()[-1])
    ev["eval_wall_s"] = wall
    ev["curve"] = [[float(a), float(b)] for a, b in
                   (l.split(",") for l in open(curve).read().split("\n")[1:] if l.strip())]
    ev["incorrect"] = ev["mean"] > INCORRECT
    ev["command"] = shlex.join(cmd)
    return ev


def run_ours(args, dataset, src, dst, work, tag, repeats):
    m = os.path.join(work, tag + ".ours.map")
    cmd = [args.spectral_corr, mesh_path(dataset, src), mesh_path(dataset, dst), "-o", m, "-v",
           "--threads", str(args.threads)]
    walls, rss, pipeline = [], [], []
    for r in range(repeats):
        rc, wall, peak, _, se = run_measured(cmd, os.path.join(work, tag + ".ours"))
        if rc != 0:
            return {"error": f"spectral_corr exit {rc}: {se.strip()[-400:]}", "command": shlex.join(cmd)}, None
        walls.append(wall)
        rss.append(peak)
        t = re.search(r"total ([0-9.]+)\n", se)
        if t:
            pipeline.append(float(t.group(1)))
    version = ""
    with open(m) as f:
        first = f.readline()
        mv = re.match(r"# (spectral_corr \S+)", first)
        version = mv.group(1) if mv else ""
    return {"wall_s": walls, "wall_median_s": statistics.median(walls), "pipeline_s": pipeline,
            "pipeline_median_s": statistics.median(pipeline) if pipeline else None,
            "peak_rss_mb": max(rss), "version": version, "command": shlex.join(cmd)}, m


def run_peer(args, dataset, src, dst, work, tag):
    m = os.path.join(work, tag + ".pyfm.map")
    tj = os.path.join(work, tag + ".pyfm.timing.json")
    cmd = [sys.executable, os.path.join(HERE, "pyfm_match.py"), mesh_path(dataset, src), mesh_path(dataset, dst),
           m, "--timing-json", tj]
    rc, wall, peak, _, se = run_measured(cmd, os.path.join(work, tag + ".pyfm"))
    if rc != 0:
        return {"error": f"pyfm_match exit {rc}: {se.strip()[-600:]}", "command": shlex.join(cmd)}, None
    t = json.load(open(tj))
    return {"wall_s": [wall], "wall_median_s": wall, "pipeline_s": [t["compute_s"]],
            "pipeline_median_s": t["compute_s"], "load_s": t["load_s"], "peak_rss_mb": peak,
            "command": shlex.join(cmd)}, m


def peer_files_reusable(work, tag):
    """A pyFM map and its timing in work/, written after the current pyfm_match.py."""
    m, tj = os.path.join(work, tag + ".pyfm.map"), os.path.join(work, tag + ".pyfm.timing.json")
    return (os.path.exists(m) and os.path.exists(tj)
            and os.path.getmtime(m) > os.path.getmtime(os.path.join(HERE, "pyfm_match.py")))


def reused_peer(work, tag):
    """The record of a pyFM run from its files (--reuse-peer-maps). Wall time = pyfm_match's own
    load + compute timing (the process start-up is not in it); the peak RSS was not kept."""
    m, tj = os.path.join(work, tag + ".pyfm.map"), os.path.join(work, tag + ".pyfm.timing.json")
    t = json.load(open(tj))
    wall = t["load_s"] + t["compute_s"]
    return {"wall_s": [wall], "wall_median_s": wall, "pipeline_s": [t["compute_s"]],
            "pipeline_median_s": t["compute_s"], "load_s": t["load_s"], "peak_rss_mb": None,
            "reused": True, "timed_at": os.path.getmtime(tj), "command": "(reused from work/)"}, m


def cached_pair(args, job):
    """The cached record of a pair (any key), or None."""
    dataset, cls, src, dst = job[:4]
    cache = os.path.join(args.work, dataset, f"{src}-{dst}.result.json")
    return json.load(open(cache)) if os.path.exists(cache) else None


def do_pair(args, job):
    dataset, cls, src, dst, want_peer, repeats = job
    work = os.path.join(args.work, dataset)
    os.makedirs(work, exist_ok=True)
    tag = f"{src}-{dst}"
    cache = os.path.join(work, tag + ".result.json")
    key = {"bin_mtime": os.path.getmtime(args.spectral_corr), "eval_mtime": os.path.getmtime(args.spectral_eval),
           "peer_mtime": os.path.getmtime(os.path.join(HERE, "pyfm_match.py")),
           "samples_full": args.samples_full if dataset == "tosca" else None, "threads": args.threads}
    old = None
    if not args.fresh and os.path.exists(cache):
        old = json.load(open(cache))
        if old.get("key") != key:
            old = None
    rec = {"dataset": dataset, "class": cls, "src": src, "dst": dst, "key": key,
           "vertices_src": vertex_count(mesh_path(dataset, src)), "vertices_dst": vertex_count(mesh_path(dataset, dst))}
    if old and "ours" in old and "error" not in old["ours"] and len(old["ours"].get("wall_s", [])) >= repeats:
        rec["ours"] = old["ours"]
    else:
        print(f"[bench] {dataset} {tag}: spectral_corr" + (f" x{repeats}" if repeats > 1 else ""), flush=True)
        ours, m = run_ours(args, dataset, src, dst, work, tag, repeats)
        if m:
            ours["eval"] = evaluate(args, dataset, cls, src, dst, m, tag + ".ours", work)
        rec["ours"] = ours
    if want_peer:
        if old and "peer" in old and "error" not in old["peer"]:
            rec["peer"] = old["peer"]
        elif args.reuse_peer_maps and peer_files_reusable(work, tag):
            print(f"[bench] {dataset} {tag}: pyFM map reused from work/, re-scored", flush=True)
            peer, m = reused_peer(work, tag)
            peer["eval"] = evaluate(args, dataset, cls, src, dst, m, tag + ".pyfm", work)
            rec["peer"] = peer
        else:
            print(f"[bench] {dataset} {tag}: pyFM", flush=True)
            peer, m = run_peer(args, dataset, src, dst, work, tag)
            if m:
                peer["eval"] = evaluate(args, dataset, cls, src, dst, m, tag + ".pyfm", work)
            rec["peer"] = peer
    elif old and "peer" in old:
        rec["peer"] = old["peer"]  # keep a peer result computed earlier today
    with open(cache, "w") as f:
        json.dump(rec, f)
    o = rec["ours"]
    line = f"[bench] {dataset} {tag}: ours " + (
        f"mean {o['eval']['mean']:.4f}{' flip' if o['eval']['flipped'] else ''} {o['wall_median_s']:.1f} s"
        if "eval" in o and "error" not in o["eval"] else f"ERROR {o.get('error') or o['eval'].get('error')}")
    if "peer" in rec:
        p = rec["peer"]
        line += "; pyFM " + (f"mean {p['eval']['mean']:.4f}{' flip' if p['eval']['flipped'] else ''} "
                             f"{p['wall_median_s']:.1f} s" if "eval" in p and "error" not in p["eval"]
                             else f"ERROR {p.get('error') or p['eval'].get('error')}")
    print(line, flush=True)
    return rec


# ---------------------------------------------------------------------------------------------
# report


def ok(method_rec):
    return method_rec is not None and "eval" in method_rec and "error" not in method_rec["eval"]


def summarize(recs, method):
    rs = [r[method] for r in recs if ok(r.get(method))]
    if not rs:
        return None
    ev = [r["eval"] for r in rs]
    return {
        "pairs": len(rs),
        "failed": sum(1 for r in recs if method in r and not ok(r[method])),
        "incorrect": sum(e["incorrect"] for e in ev),
        "flips": sum(e["flipped"] for e in ev),
        "mean": statistics.fmean(e["mean"] for e in ev),
        "mean_direct": statistics.fmean(e["mean_direct"] for e in ev),
        "within_025": statistics.fmean(e["within_0.25"] for e in ev),
        "time_median_s": statistics.median(r["wall_median_s"] for r in rs),
        "compute_median_s": statistics.median(r["pipeline_median_s"] for r in rs if r.get("pipeline_median_s")),
        "peak_rss_mb": max((r["peak_rss_mb"] for r in rs if r.get("peak_rss_mb") is not None), default=None),
    }


def pair_cell(so, sp, f):
    """'ours / pyFM' for one statistic (f formats a summary; '–' where a method has none)."""
    return f"{f(so) if so else '–'} / {f(sp) if sp else '–'}"


STATS = [
    ("pairs", lambda s: f"{s['pairs']}" + (f" ({s['failed']} failed)" if s["failed"] else "")),
    ("incorrect", lambda s: str(s["incorrect"])),
    ("flips", lambda s: str(s["flips"])),
    ("mean err, flips accepted", lambda s: f"{s['mean']:.4f}"),
    ("mean err, direct", lambda s: f"{s['mean_direct']:.4f}"),
    ("within 0.25", lambda s: f"{100 * s['within_025']:.1f}%"),
    ("time/pair (s)", lambda s: f"{s['time_median_s']:.2f}"),
    ("peak mem (MB)", lambda s: f"{s['peak_rss_mb']:.0f}" if s["peak_rss_mb"] is not None else "–"),
]


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def ratio(a, b):
    return f"{a / b:.2f}" if a is not None and b else "–"


def write_report(args, recs, out_dir, meta, figures):
    lines = [f"# spectral_corr dataset benchmark, {meta['date']}", ""]
    lines += [f"* Command: `{meta['command']}` (started {meta['started']}, "
              f"{meta['run_elapsed_s'] / 60:.0f} min)"
              + (f"; report rewritten from the cached pair results with `{meta['report_command']}`"
                 if meta.get("report_command") else ""),
              f"* Machine: {meta['machine']} ({meta['cores']} cores, **shared with other engineers' jobs**: "
              f"load average {meta['load_start']} at start, {meta['load_end']} at the end; times are noisy, "
              "compare ratios measured in the same run rather than absolute seconds)",
              f"* spectral_corr: `{meta['spectral_corr']}` ({meta['version']}, binary built {meta['bin_time']} "
              f"from the shared working tree at git {meta['git']}{meta.get('dirty', '')}); `--threads {args.threads}`, "
              "all other options default",
              f"* Peer: pyFM (pyfmaps {meta['pyfmaps']}), WKS + orientation term + ZoomOut, "
              "setup in `bench/pyfm_match.py`",
              f"* Scorer for both: `spectral_eval` (Princeton protocol, heat geodesics on the target, error / "
              f"sqrt(area)); a pair is *incorrect* when its flip-accepted mean error > {INCORRECT}; "
              "*flips* = pairs whose map fits the mirrored ground truth better; *within 0.25* = fraction of "
              "points with flip-accepted error <= 0.25, averaged over pairs",
              "* Time = median over pairs of the wall time of the whole process (reading the meshes included; "
              f"pyFM's includes Python start-up and imports). One pair per class of the 5k datasets ran "
              f"spectral_corr {args.repeats} times and counts with its median (results.json has every run). "
              "Peak memory = max over pairs of the child's peak RSS (wait4 ru_maxrss)."]
    if meta.get("note"):
        lines += [f"* Note: {meta['note']}"]
    lines += [""]
    summary = {}
    body = []
    for ds in [d for d in DATASETS if any(r["dataset"] == d for r in recs)]:
        rs = [r for r in recs if r["dataset"] == ds]
        classes = []
        for r in rs:
            if r["class"] not in classes:
                classes.append(r["class"])
        body += [f"## {ds}", "", DATASET_NOTES[ds](args), ""]
        npeer = sum(1 for r in rs if "peer" in r)
        if npeer < len(rs):
            body += [f"pyFM ran on {npeer} of the {len(rs)} pairs" +
                     (" (--no-peer)." if args.no_peer else "."), ""]
        rows = []
        for c in classes + [None]:
            sub = [r for r in rs if c is None or r["class"] == c]
            so, sp = summarize(sub, "ours"), summarize([r for r in sub if "peer" in r], "peer")
            rows.append(["**all**" if c is None else c] + [pair_cell(so, sp, f) for _, f in STATS])
        summary[ds] = {"ours": summarize(rs, "ours"), "peer": summarize([r for r in rs if "peer" in r], "peer")}
        body += ["Each cell: spectral_corr / pyFM.", "", md_table(["class"] + [n for n, _ in STATS], rows), ""]
        both = [r for r in rs if ok(r.get("ours")) and ok(r.get("peer"))]
        if both:
            so, sp = summarize(both, "ours"), summarize(both, "peer")
            summary[ds]["both"] = {"pairs": len(both), "ours": so, "peer": sp}
        body += ["<details><summary>per pair</summary>", "",
                 md_table(["pair", "#V", "ours mean", "ours direct", "ours flip", "ours s", "pyFM mean",
                           "pyFM direct", "pyFM flip", "pyFM s"],
                          [[f"{r['src']}→{r['dst']}", f"{r['vertices_src']}/{r['vertices_dst']}"]
                           + cells(r.get("ours")) + cells(r.get("peer")) for r in rs]), "", "</details>", ""]
    # summary first: one row per dataset, and the ratios on the pairs both methods ran
    srows = []
    for ds, s in summary.items():
        srows.append([ds] + [pair_cell(s["ours"], s["peer"], f) for _, f in STATS])
    lines += ["## Summary", "", "Each cell: spectral_corr / pyFM (all pairs each method ran).", "",
              md_table(["dataset"] + [n for n, _ in STATS], srows), ""]
    rrows = []
    for ds, s in summary.items():
        if "both" in s:
            so, sp = s["both"]["ours"], s["both"]["peer"]
            rrows.append([ds, str(s["both"]["pairs"]), ratio(so["mean"], sp["mean"]),
                          ratio(so["mean_direct"], sp["mean_direct"]), ratio(so["time_median_s"], sp["time_median_s"]),
                          ratio(so["compute_median_s"], sp["compute_median_s"]),
                          ratio(so["peak_rss_mb"], sp["peak_rss_mb"])])
    # the per-pair criterion: on how many pairs is our direct error at most pyFM's
    hrows = []
    for ds in summary:
        both = [r for r in recs if r["dataset"] == ds and ok(r.get("ours")) and ok(r.get("peer"))]
        if not both:
            continue
        d = [(r["ours"]["eval"]["mean_direct"], r["peer"]["eval"]["mean_direct"]) for r in both]
        n = len(d)
        at_most = sum(o <= p for o, p in d)
        within10 = sum(o <= 1.1 * p for o, p in d)
        summary[ds]["head_to_head"] = {"pairs": n, "at_least_as_accurate": at_most, "within_10_percent": within10}
        hrows.append([ds, str(n), f"{at_most} ({100.0 * at_most / n:.0f}%)", f"{within10} ({100.0 * within10 / n:.0f}%)",
                      str(sum(o > 0.1 for o, _ in d)), str(sum(p > 0.1 for _, p in d))])
    if hrows:
        lines += ["Per pair, direct errors (flips not accepted), on the pairs both ran:", "",
                  md_table(["dataset", "pairs", "spectral_corr at least as accurate as pyFM",
                            "within 10% of pyFM or better", "spectral_corr direct > 0.1", "pyFM direct > 0.1"],
                           hrows), ""]
    if rrows:
        lines += ["Ratios spectral_corr ÷ pyFM on the pairs both ran (error: mean over pairs; time: median "
                  "over pairs; compute = without I/O and start-up):", "",
                  md_table(["dataset", "pairs", "error (flips accepted)", "error (direct)", "wall time",
                            "compute time", "peak memory"], rrows), ""]
    lines += body
    lines += ["## Figures", ""]
    for f, cap in figures:
        lines += [f"![{cap}]({f})", "", cap, ""]
    lines += ["## Files", "",
              "* `results.json`: every pair (both methods: commands, wall times of every repeat, compute time, "
              "peak RSS, spectral_eval's JSON and its cumulative curve), plus the summaries above.",
              "* `curves.png`: Princeton cumulative curves (fraction of points with flip-accepted error <= t, "
              "averaged over the pairs of a dataset).",
              "* `color_transfer.png` and `viz/`: position colors of the source carried to the target by each "
              "map (`spectral_corr --viz`; pyFM's with the same transfer rule in `bench/render.py`).", ""]
    open(os.path.join(out_dir, "report.md"), "w").write("\n".join(lines))
    return summary


def cells(m):
    if not ok(m):
        return ["error" if m else "–"] + [""] * 3
    e = m["eval"]
    return [f"{e['mean']:.4f}", f"{e['mean_direct']:.4f}", "yes" if e["flipped"] else "", f"{m['wall_median_s']:.2f}"]


DATASET_NOTES = {
    "tosca_r5k": lambda a: (
        "TOSCA remeshed to ~5k vertices (BCICP), `<class>0` → every other mesh of its class (the paper's "
        "protocol). Ground truth: `corres/<name>.vts` (5000 points), flips against `<dst>.sym.vts`; all 5000 "
        "points scored."),
    "faust_r5k": lambda a: (
        f"FAUST remeshed to ~5k vertices (BCICP). Pairs: {a.faust_pairs if not a.quick else 3} spread evenly "
        "over `test_pairs.txt` (every k-th line), split into intra-subject (same person, other pose) and "
        "inter-subject pairs. Ground truth `.vts`/`.sym.vts`, all 5000 points scored."),
    "tosca": lambda a: (
        f"TOSCA full resolution (4k-53k vertices), `<class>0` → the first "
        f"{1 if a.quick else a.max_pairs_per_class_full} other mesh(es) of each class by number; identity "
        f"ground truth, flips against `sym/<class>.sym`; {a.samples_full} random points scored per pair "
        f"(`spectral_eval --samples {a.samples_full}`, seed 0). pyFM on the {a.peer_full_res} smallest of these pairs only."),
}


def plot_curves(recs, out_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dss = [d for d in DATASETS if any(r["dataset"] == d for r in recs)]
    fig, axes = plt.subplots(1, len(dss), figsize=(5 * len(dss), 4.2), squeeze=False)
    for ax, ds in zip(axes[0], dss):
        for method, name, color in (("ours", "spectral_corr", "tab:blue"), ("peer", "pyFM", "tab:orange")):
            rs = [r[method]["eval"] for r in recs if r["dataset"] == ds and ok(r.get(method))]
            if not rs:
                continue
            t = [p[0] for p in rs[0]["curve"]]
            y = [statistics.fmean(e["curve"][i][1] for e in rs) for i in range(len(t))]
            ax.plot(t, y, color=color, label=f"{name} ({len(rs)} pairs)")
        ax.set_title(ds)
        ax.set_xlabel("geodesic error / sqrt(area)")
        ax.set_ylabel("fraction of points (flips accepted)")
        ax.set_xlim(0, 0.25)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------


def machine():
    cpu = platform.processor()
    try:
        for l in open("/proc/cpuinfo"):
            if l.startswith("model name"):
                cpu = l.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {platform.system()} {platform.release()}"


def main():
    ap = argparse.ArgumentParser(description="spectral_corr vs pyFM on TOSCA / FAUST (see bench/README.md)")
    ap.add_argument("--quick", action="store_true", help="a few pairs per dataset (debugging)")
    ap.add_argument("--no-peer", action="store_true", help="skip pyFM")
    ap.add_argument("--datasets", default=",".join(DATASETS), help="comma-separated subset of " + ",".join(DATASETS))
    ap.add_argument("--jobs", type=int, default=1, help="pairs run concurrently (keep 1 for honest timings)")
    ap.add_argument("--threads", type=int, default=2, help="--threads of spectral_corr and spectral_eval")
    ap.add_argument("--max-pairs-per-class", type=int, default=0, help="tosca_r5k pairs per class (0 = all)")
    ap.add_argument("--max-pairs-per-class-full", type=int, default=1, help="full-resolution tosca pairs per class")
    ap.add_argument("--faust-pairs", type=int, default=10, help="faust_r5k pairs taken from test_pairs.txt")
    ap.add_argument("--peer-full-res", type=int, default=2, help="full-res tosca pairs that also run pyFM (smallest first)")
    ap.add_argument("--samples-full", type=int, default=1000, help="points scored per full-resolution pair")
    ap.add_argument("--repeats", type=int, default=3, help="timing runs of spectral_corr on the repeat subset")
    ap.add_argument("--repeat-pairs-per-class", type=int, default=1,
                    help="pairs per class (5k datasets) timed --repeats times; the others run once")
    ap.add_argument("--viz-pairs", default="tosca_r5k:cat0-cat1,tosca_r5k:centaur0-centaur1,faust_r5k:first",
                    help="pairs drawn in color_transfer.png (dataset:src-dst; 'first' = first pair)")
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--out", help="results folder (default bench/results/<today>)")
    ap.add_argument("--fresh", action="store_true", help="ignore cached pair results in work/")
    ap.add_argument("--reuse-peer-maps", action="store_true",
                    help="score pyFM maps already in work/ (written after the current pyfm_match.py) instead of "
                         "re-running pyFM; their wall time is pyFM's own load+compute timing, peak RSS unknown")
    ap.add_argument("--note", default="", help="a line added to the report header")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: write the report from the pair results cached in work/")
    args = ap.parse_args()

    args.spectral_corr = os.path.join(args.bin_dir, "spectral_corr")
    args.spectral_eval = os.path.join(args.bin_dir, "spectral_eval")
    for b in (args.spectral_corr, args.spectral_eval):
        if not os.access(b, os.X_OK):
            sys.exit(f"run_benchmark: {b} not found (run ./scripts/setup.sh)")
    date = datetime.date.today().isoformat()
    out_dir = args.out or os.path.join(HERE, "results", date)
    args.work = os.path.join(out_dir, "work")
    os.makedirs(args.work, exist_ok=True)
    datasets = [d.strip() for d in args.datasets.split(",") if d.strip()]
    for d in datasets:
        if d not in DATASETS:
            sys.exit(f"run_benchmark: unknown dataset {d!r} (choose from {', '.join(DATASETS)})")

    jobs = []
    for ds in datasets:
        pairs = select_pairs(ds, args)
        peer_set = set()
        if not args.no_peer:
            if ds == "tosca":
                by_size = sorted(pairs, key=lambda p: vertex_count(mesh_path(ds, p[1])))
                peer_set = {p for p in by_size[: (1 if args.quick else args.peer_full_res)]}
            else:
                peer_set = set(pairs)
        seen = {}
        for p in pairs:
            seen[p[0]] = seen.get(p[0], 0) + 1
            reps = args.repeats if (ds != "tosca" and seen[p[0]] <= args.repeat_pairs_per_class) else 1
            jobs.append((ds, p[0], p[1], p[2], p in peer_set, reps))
    print(f"[bench] {len(jobs)} pairs ({', '.join(f'{d}: {sum(j[0] == d for j in jobs)}' for d in datasets)}), "
          f"results in {out_dir}", flush=True)
    load_start = " ".join(f"{x:.1f}" for x in os.getloadavg())
    git_head_at_start = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                                       text=True).stdout.strip()
    t0 = time.time()
    # Phase 1: spectral_corr on every pair; phase 2: the (much slower) peer. So an interrupted
    # run still has all of our numbers; --report-only then reports what the cache holds.
    phases = [[j[:4] + (False, j[5]) for j in jobs], jobs] if any(j[4] for j in jobs) else [jobs]
    if args.report_only:
        recs = [r for r in (cached_pair(args, j) for j in jobs) if r]
    else:
        for phase in phases:
            if args.jobs > 1:
                with ThreadPoolExecutor(args.jobs) as ex:
                    recs = list(ex.map(lambda j: do_pair(args, j), phase))
            else:
                recs = [do_pair(args, j) for j in phase]
    elapsed = time.time() - t0
    run_meta_path = os.path.join(args.work, "run_meta.json")
    run_meta = {"command": "bench/run.sh " + shlex.join(sys.argv[1:]), "load_start": load_start,
                "load_end": " ".join(f"{x:.1f}" for x in os.getloadavg()), "elapsed_s": elapsed,
                "started": datetime.datetime.fromtimestamp(t0).isoformat(" ", "minutes"),
                "git": git_head_at_start}
    if args.report_only:
        if os.path.exists(run_meta_path):
            run_meta = json.load(open(run_meta_path))
            run_meta["report_command"] = "bench/run.sh " + shlex.join(sys.argv[1:])
    else:
        json.dump(run_meta, open(run_meta_path, "w"))

    # figures
    figures = []
    plot_curves(recs, os.path.join(out_dir, "curves.png"))
    figures.append(("curves.png", "Princeton cumulative error curves, one panel per dataset."))
    viz = []
    for item in [v for v in args.viz_pairs.split(",") if v]:
        ds, pair = item.split(":", 1)
        cand = [r for r in recs if r["dataset"] == ds and (pair == "first" or f"{r['src']}-{r['dst']}" == pair)]
        if cand and ok(cand[0].get("ours")):
            viz.append(cand[0])
    if viz:
        import render
        vdir = os.path.join(out_dir, "viz")
        os.makedirs(vdir, exist_ok=True)
        panels = []
        for r in viz:
            tag = f"{r['dataset']}_{r['src']}-{r['dst']}"
            prefix = os.path.join(vdir, tag)
            m = os.path.join(args.work, tag + ".viz.map")
            subprocess.run([args.spectral_corr, mesh_path(r["dataset"], r["src"]), mesh_path(r["dataset"], r["dst"]),
                            "-o", m, "--viz", prefix, "--threads", str(args.threads), "-q"], check=True)
            peer_ply = None
            if ok(r.get("peer")):
                pm = os.path.join(args.work, r["dataset"], f"{r['src']}-{r['dst']}.pyfm.map")
                peer_ply = prefix + "_dst_pyfm.ply"
                render.transfer_ply(prefix + "_src.ply", mesh_path(r["dataset"], r["dst"]), pm, peer_ply)
            label = f"{r['dataset']} {r['src']}→{r['dst']}"
            panels.append((label, prefix + "_src.ply", prefix + "_dst.ply", peer_ply,
                           r["ours"]["eval"]["mean"], r["peer"]["eval"]["mean"] if ok(r.get("peer")) else None))
        render.figure(panels, os.path.join(out_dir, "color_transfer.png"))
        figures.append(("color_transfer.png",
                        "Color transfer: source colored by position (left), the target colored through "
                        "spectral_corr's map (middle) and through pyFM's (right). Same colors at the same body "
                        "part = a good map; mirrored colors = a left/right flip."))

    try:
        git = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True).stdout.strip()
    except OSError:
        git = "?"
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip().splitlines()
    try:
        from importlib.metadata import version
        pyfmaps = version("pyfmaps")
    except Exception:
        pyfmaps = "?"
    versions = [r["ours"].get("version") for r in recs if r.get("ours", {}).get("version")]
    git = run_meta.get("git", git)  # the HEAD recorded when the run started
    meta = {"date": date, "command": run_meta["command"], "machine": machine(),
            "cores": os.cpu_count(), "load_start": run_meta["load_start"],
            "load_end": run_meta["load_end"], "spectral_corr": args.spectral_corr,
            "report_command": run_meta.get("report_command"), "started": run_meta.get("started"),
            "note": args.note,
            "version": versions[0] if versions else "?",
            "bin_time": datetime.datetime.fromtimestamp(os.path.getmtime(args.spectral_corr)).isoformat(" ", "minutes"),
            "git": git, "run_elapsed_s": run_meta["elapsed_s"], "dirty": f" + {len(dirty)} modified tracked files" if dirty else "",
            "pyfmaps": pyfmaps}
    meta["spectral_corr"] = os.path.relpath(args.spectral_corr, ROOT)
    summary = write_report(args, recs, out_dir, meta, figures)
    for r in recs:
        r.pop("key", None)
    json.dump({"meta": meta, "options": {k: v for k, v in vars(args).items() if k not in ("work",)},
               "summary": summary, "pairs": recs}, open(os.path.join(out_dir, "results.json"), "w"), indent=1)
    print(f"[bench] done in {elapsed / 60:.1f} min: {os.path.join(out_dir, 'report.md')}", flush=True)
    for ds, s in summary.items():
        for method in ("ours", "peer"):
            if method in s and s[method]:
                x = s[method]
                print(f"[bench] {ds:10s} {method:5s} pairs {x['pairs']:3d} incorrect {x['incorrect']:2d} flips "
                      f"{x['flips']:2d} mean {x['mean']:.4f} direct {x['mean_direct']:.4f} time {x['time_median_s']:.2f} s")


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    main()
