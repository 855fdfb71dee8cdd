"""match_many(): each pair equals match(); a bad shape fails only its pairs; Ctrl-C; and the
prepared shapes under it (prepare_shape, match_prepared, pickling, the cache directory)."""
import pickle
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import spectral_corr
from conftest import NETWORK_OPTIONS, interrupt_child, network_shapes


class DuckMesh:
    def __init__(self, vertices, faces):
        self.vertices = vertices
        self.faces = faces


def same_result(a, b):
    assert np.array_equal(a.map, b.map)
    assert np.array_equal(a.base_src, b.base_src)
    assert np.array_equal(a.base_dst, b.base_dst)
    assert np.array_equal(a.base_score, b.base_score)
    assert a.warnings == b.warnings
    assert a.options == b.options


@pytest.mark.parametrize("jobs", [1, 2])
def test_every_pair_equals_match(jobs):
    shapes = network_shapes(4)
    shapes[2] = DuckMesh(*shapes[2])  # any mesh form, as match() takes
    pairs = [(0, 1), (1, 0), (2, 3), (3, 1), (1, 1)]
    results = spectral_corr.match_many(shapes, pairs, jobs=jobs, **NETWORK_OPTIONS)
    assert len(results) == len(pairs)
    for (s, d), r in zip(pairs, results):
        assert isinstance(r, spectral_corr.MatchResult) and r.ok
        same_result(r, spectral_corr.match(shapes[s], shapes[d], **NETWORK_OPTIONS))
    assert np.mean(results[-1].map == np.arange(len(results[-1].map))) > 0.99  # a shape onto itself
    # as an array of pairs, with numpy integer indices
    again = spectral_corr.match_many(shapes, np.array(pairs[:2], dtype=np.int64), **NETWORK_OPTIONS)
    assert np.array_equal(again[1].map, results[1].map)


def test_a_bad_shape_fails_only_its_pairs():
    good = network_shapes(3)
    V, F = good[1]
    nan = V.copy()
    nan[7, 1] = np.nan
    outside = F.copy()
    outside[5, 2] = len(V)
    shapes = [good[0], (nan, F), good[2], (V.astype(str), F), (V, outside)]
    pairs = [(0, 2), (1, 0), (2, 1), (2, 0), (3, 0), (0, 4)]
    results = spectral_corr.match_many(shapes, pairs, **NETWORK_OPTIONS)
    assert [r.ok for r in results] == [True, False, False, True, False, False]
    same_result(results[0], spectral_corr.match(good[0], good[2], **NETWORK_OPTIONS))
    same_result(results[3], spectral_corr.match(good[2], good[0], **NETWORK_OPTIONS))
    # each failure is the error match() raises for the same mesh, naming the shape
    for p, which in [(1, "source"), (2, "target"), (4, "source"), (5, "target")]:
        failure = results[p]
        assert isinstance(failure, spectral_corr.PairFailure) and failure.pair == pairs[p]
        s, d = pairs[p]
        bad = s if which == "source" else d
        with pytest.raises(type(failure.error)) as expected:
            spectral_corr.match(shapes[s], shapes[d], **NETWORK_OPTIONS)
        assert failure.message == str(expected.value).replace(f"{which} mesh", f"shape {bad}"), failure
    assert isinstance(results[1].error, ValueError) and "shape 1: vertex 7" in results[1].message
    assert isinstance(results[4].error, TypeError) and "shape 3" in results[4].message
    assert "shape 4: face 5" in results[5].message
    assert "PairFailure(pair=(1, 0), ValueError" in repr(results[1])


def test_malformed_pairs_and_options_raise_before_any_work():
    shapes = network_shapes(2)
    with pytest.raises(ValueError, match=r"pair 1 \(1, 2\) names a shape outside \[0, 2\)"):
        spectral_corr.match_many(shapes, [(0, 1), (1, 2)])
    with pytest.raises(ValueError, match="names a shape outside"):
        spectral_corr.match_many(shapes, [(-1, 0)])
    with pytest.raises(ValueError, match="#P by 2"):
        spectral_corr.match_many(shapes, [0, 1])
    with pytest.raises(TypeError, match="integer shape indices"):
        spectral_corr.match_many(shapes, [(0.0, 1.0)])
    with pytest.raises(TypeError, match="unexpected keyword argument 'sample'"):
        spectral_corr.match_many(shapes, [(0, 1)], sample=3)
    with pytest.raises(TypeError, match="jobs"):
        spectral_corr.match_many(shapes, [(0, 1)], jobs=-1)
    assert spectral_corr.match_many(shapes, []) == []


def test_the_gil_is_released_while_matching_many(creature):
    done = []
    worker = threading.Thread(
        target=lambda: done.append(spectral_corr.match_many(creature, [(0, 1)], samples=150, threads=1)))
    start = time.perf_counter()
    worker.start()
    spins = 0
    while worker.is_alive():
        spins += 1
    elapsed = time.perf_counter() - start
    worker.join()
    assert done and done[0][0].ok
    assert elapsed > 0.2
    assert spins > 10000, f"the main thread ran only {spins} iterations in {elapsed:.2f} s"


CHILD = textwrap.dedent(
    """
    import signal, sys, time
    import spectral_corr
    signal.signal(signal.SIGINT, signal.default_int_handler)  # as in test_interrupt.py
    a = spectral_corr.read_mesh(sys.argv[1])
    b = spectral_corr.read_mesh(sys.argv[2])
    print("started", flush=True)
    start = time.monotonic()
    try:
        spectral_corr.match_many([a, b], [(0, 1), (1, 0)] * 4, refine=20)
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted after", round(time.monotonic() - start, 1), flush=True)
    r = spectral_corr.match_many([a, b], [(0, 1)], samples=40, hypotheses=1, symmetry_maps=0, refine=0)
    print("next match", len(r[0].map), flush=True)
    """
)


def test_ctrl_c_interrupts_match_many():
    # 3 s after the start: the shapes are prepared, the first pairs under way (8 pairs take minutes)
    returncode, lines, latency = interrupt_child(CHILD, ready=lambda line: line.strip() == "started", delay=3)
    assert lines[0] == "started", lines
    assert returncode == 0, lines
    assert any(s.startswith("interrupted") for s in lines) and "finished" not in lines, lines
    assert "next match 2562" in lines, lines
    assert latency < 60, latency


# ---- prepared shapes ---------------------------------------------------------------------------


def test_prepared_shapes_give_match_and_pickle():
    a, b = network_shapes(2)
    A = spectral_corr.prepare_shape(a, **NETWORK_OPTIONS)
    B = spectral_corr.prepare_shape(DuckMesh(*b), where="b", **NETWORK_OPTIONS)
    assert (A.num_vertices, A.num_samples, A.basis_size) == (162, 40, 40)
    assert "samples=40" in A.options and "basis=40" in A.options
    direct = spectral_corr.match(a, b, **NETWORK_OPTIONS)
    same_result(spectral_corr.match_prepared(A, B, **NETWORK_OPTIONS), direct)
    # through pickle (the bytes of a checked shape cache entry), without the solver: rebuilt
    A2, B2 = pickle.loads(pickle.dumps(A)), pickle.loads(pickle.dumps(B))
    same_result(spectral_corr.match_prepared(A2, B2, **NETWORK_OPTIONS), direct)
    same_result(spectral_corr.match_prepared(B2, A2, **NETWORK_OPTIONS), spectral_corr.match(b, a, **NETWORK_OPTIONS))
    # a corrupted pickle is an error, never a wrong shape
    data = bytearray(pickle.dumps(A))
    data[len(data) // 2] ^= 0x10
    with pytest.raises(OSError, match="pickled prepared shape: shape cache entry is corrupt"):
        pickle.loads(bytes(data))
    # the per-shape options of the pair must be those the shapes were prepared with
    with pytest.raises(ValueError, match="prepared with other options"):
        spectral_corr.match_prepared(A, B, **dict(NETWORK_OPTIONS, samples=41))
    with pytest.raises(TypeError, match="PreparedShape"):
        spectral_corr.match_prepared(a, B, **NETWORK_OPTIONS)
    with pytest.raises(ValueError, match="vertex 7"):
        V, F = a
        V = V.copy()
        V[7, 0] = np.inf
        spectral_corr.prepare_shape((V, F))


def test_prepared_shapes_through_a_cache_directory(tmp_path):
    a, b = network_shapes(2)
    cache = tmp_path / "cache"
    A = spectral_corr.prepare_shape(a, cache_dir=cache, **NETWORK_OPTIONS)
    assert not A.from_cache and (cache / A.cache_file_name).is_file()
    A_again = spectral_corr.prepare_shape(a, cache_dir=cache, **NETWORK_OPTIONS)
    assert A_again.from_cache and A_again.notes == []
    B = spectral_corr.prepare_shape(b, **NETWORK_OPTIONS)
    same_result(spectral_corr.match_prepared(A_again, B, **NETWORK_OPTIONS),
                spectral_corr.match(a, b, **NETWORK_OPTIONS))
    # other per-shape options: another entry
    other = spectral_corr.prepare_shape(a, cache_dir=cache, **dict(NETWORK_OPTIONS, seed=1))
    assert not other.from_cache and other.cache_file_name != A.cache_file_name
    # a corrupt entry is recomputed (and rewritten), never used
    entry = cache / A.cache_file_name
    data = bytearray(entry.read_bytes())
    data[len(data) // 2] ^= 0x10
    entry.write_bytes(bytes(data))
    fixed = spectral_corr.prepare_shape(a, cache_dir=cache, **NETWORK_OPTIONS)
    assert not fixed.from_cache and any("cache entry rejected" in n and "corrupt" in n for n in fixed.notes)
    assert spectral_corr.prepare_shape(a, cache_dir=cache, **NETWORK_OPTIONS).from_cache


def test_the_base_package_does_not_import_dask():
    code = "import sys, spectral_corr; print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
