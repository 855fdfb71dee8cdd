"""Wall time of one map network (all ordered pairs of a few shapes) three ways: a loop of
spectral_corr.match, spectral_corr.match_many, and spectral_corr.dask.match_network on a local
cluster; checks that the three give the same maps.

    python bench/network_timing.py                       # the Python tests' six 162-vertex shapes
    python bench/network_timing.py MESH [MESH ...]       # mesh files, e.g. six TOSCA 5k cats

Options: --workers N (LocalCluster processes, 1 thread each; default 2), --threads N (threads of
match and match_many; default 0 = all cores), any other --name=value is a match option
(--samples=40). Run from the repository root with the package installed (scripts/setup_python.sh).
"""
import argparse
import itertools
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import spectral_corr

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python" / "tests"))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("meshes", nargs="*")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads", type=int, default=0)
    args, rest = parser.parse_known_args()
    options = {}
    for item in rest:
        name, _, value = item.lstrip("-").partition("=")
        options[name.replace("-", "_")] = int(value) if value.lstrip("-").isdigit() else float(value)
    if args.meshes:
        shapes = [spectral_corr.read_mesh(m) for m in args.meshes]
        names = [Path(m).name for m in args.meshes]
    else:
        from conftest import NETWORK_OPTIONS, network_shapes

        shapes, names = network_shapes(6), [f"bumpy{k}" for k in range(6)]
        options = {**{k: v for k, v in NETWORK_OPTIONS.items() if k != "threads"}, **options}
    pairs = list(itertools.permutations(range(len(shapes)), 2))
    print(f"{len(shapes)} shapes ({', '.join(names)}; {len(shapes[0][0])} vertices first), {len(pairs)} pairs, "
          f"options {options}")

    # wall time, and CPU time (user + sys of every thread: the steadier measure on a shared machine)
    t, c = time.perf_counter(), time.process_time()
    loop = {(s, d): spectral_corr.match(shapes[s], shapes[d], threads=args.threads, **options).map for s, d in pairs}
    t_loop, c_loop = time.perf_counter() - t, time.process_time() - c
    print(f"loop of match (threads={args.threads}): wall {t_loop:.1f} s, CPU {c_loop:.1f} s")

    t, c = time.perf_counter(), time.process_time()
    many = spectral_corr.match_many(shapes, pairs, threads=args.threads, **options)
    t_many, c_many = time.perf_counter() - t, time.process_time() - c
    assert all(np.array_equal(r.map, loop[p]) for p, r in zip(pairs, many))
    print(f"match_many (threads={args.threads}): wall {t_many:.1f} s, CPU {c_many:.1f} s, same maps")

    from distributed import Client, LocalCluster

    from spectral_corr.dask import match_network

    with tempfile.TemporaryDirectory() as scratch:
        t = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                          local_directory=scratch, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            t_start = time.perf_counter() - t
            c = sum(client.run(_cpu_seconds).values()) + time.process_time()
            t = time.perf_counter()
            net = match_network(client, shapes, pairs, **options)
            t_net = time.perf_counter() - t
            c_net = sum(client.run(_cpu_seconds).values()) + time.process_time() - c
    assert all(np.array_equal(net[p].map, loop[p]) for p in pairs)
    print(f"match_network on a LocalCluster ({args.workers} workers x 1 thread): wall {t_net:.1f} s "
          f"(+ {t_start:.1f} s cluster start-up), CPU {c_net:.1f} s (workers and client), same maps")


def _cpu_seconds():
    """User + sys CPU seconds of this (worker) process so far."""
    import psutil

    times = psutil.Process().cpu_times()
    return times.user + times.system


if __name__ == "__main__":
    main()
