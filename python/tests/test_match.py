"""match(): the call forms, the result, progress, the released GIL."""
import threading
import time

import numpy as np
import pytest

import spectral_corr

FAST = {"samples": 60}  # small base sets: a match of the 642-vertex pair in well under a second


def test_through_a_proxy_the_map_covers_the_given_meshes(small_pair):
    (V, F), (W, G) = small_pair
    r = spectral_corr.match(V, F, W, G, proxy_above=500, proxy_vertices=400, **FAST)
    assert r.map.shape == (len(V),) and r.map.min() >= 0 and r.map.max() < len(W)
    assert np.mean(r.map == np.arange(len(V))) > 0.8  # a rigid copy, up to the lift's rounding
    assert r.timings["proxy"] > 0
    assert "proxy=500:400" in r.options
    with pytest.raises(ValueError, match="proxy_vertices"):
        spectral_corr.match(V, F, W, G, proxy_vertices=10, **FAST)


def test_rigid_copy_maps_to_itself(small_pair):
    (V, F), (W, G) = small_pair
    r = spectral_corr.match(V, F, W, G, **FAST)
    assert r.map.dtype == np.int32 and r.map.shape == (len(V),)
    assert np.mean(r.map == np.arange(len(V))) > 0.99
    assert len(r.base_src) == len(r.base_dst) == len(r.base_score) > 0
    assert r.base_pairs.shape == (len(r.base_src), 2)
    assert np.array_equal(r.base_pairs[:, 0], r.base_src)
    assert np.all(np.diff(r.base_score) <= 0)  # best pairs first
    assert set(r.timings) == {"geodesic_setup", "sampling", "embedding", "assignment", "verification", "refinement",
                              "dense", "spectral_refinement", "flip_free", "extrinsic", "proxy", "total"}
    assert r.timings["proxy"] == 0  # 642 vertices: matched directly
    assert r.timings["total"] >= r.timings["assignment"] >= 0
    assert r.warnings == []
    assert r.num_src_samples == r.num_dst_samples == 60
    assert 0 <= r.chosen_hypothesis < len(r.hypotheses)
    assert {"chamfer", "mirror", "matched", "consistency"} <= set(r.hypotheses[0])
    assert "samples=60" in r.options and "seed=0" in r.options
    assert "base pairs" in repr(r)


class DuckMesh:
    """A stand-in for trimesh.Trimesh: anything with .vertices and .faces."""

    def __init__(self, vertices, faces):
        self.vertices = vertices
        self.faces = faces


def test_call_forms_give_the_same_map(small_pair):
    (V, F), (W, G) = small_pair
    four = spectral_corr.match(V, F, W, G, **FAST).map
    assert np.array_equal(spectral_corr.match((V, F), (W, G), **FAST).map, four)
    assert np.array_equal(spectral_corr.match(DuckMesh(V, F), DuckMesh(W, G), **FAST).map, four)
    # any layout and dtype: Fortran order, float32 coordinates, uint16 faces, strided views, lists
    Vf = np.asfortranarray(V.astype(np.float32).astype(np.float64))
    assert np.array_equal(
        spectral_corr.match(Vf, F.astype(np.uint16), np.repeat(W, 2, axis=0)[::2], G.tolist(), **FAST).map, four
    )


def test_float32_and_int_coordinates_are_accepted(small_pair):
    (V, F), _ = small_pair
    r = spectral_corr.match(V.astype(np.float32), F, V, F, **FAST)
    assert np.mean(r.map == np.arange(len(V))) > 0.99
    scaled = np.round(V * 10000).astype(np.int64)  # integer coordinates
    r = spectral_corr.match(V, F, scaled, F, **FAST)
    assert np.mean(r.map == np.arange(len(V))) > 0.99


def test_inconsistent_winding_is_repaired_with_a_warning(small_pair):
    (V, F), (W, G) = small_pair
    G = G.copy()
    G[:5] = G[:5, ::-1]
    r = spectral_corr.match(V, F, W, G, **FAST)
    assert r.warnings == ["target mesh: 5 faces were flipped to a consistent, outward winding"]
    assert np.mean(r.map == np.arange(len(V))) > 0.99


def test_same_seed_same_map_and_seed_matters(small_pair):
    (V, F), (W, G) = small_pair
    a = spectral_corr.match(V, F, W, G, seed=3, **FAST)
    b = spectral_corr.match(V, F, W, G, seed=3, threads=1, **FAST)
    assert np.array_equal(a.map, b.map)
    assert np.array_equal(a.base_src, b.base_src)
    c = spectral_corr.match(V, F, W, G, seed=4, **FAST)
    assert not np.array_equal(a.base_src, c.base_src)


def test_progress_callable_sees_each_stage(small_pair):
    (V, F), (W, G) = small_pair
    lines = []
    spectral_corr.match(V, F, W, G, progress=lines.append, **FAST)
    assert lines[0].startswith("building geodesic solvers")
    assert "dense map" in lines[-5] and "ZoomOut" in lines[-4] and "flip-free" in lines[-3] and "polish" in lines[-2]
    assert "extrinsic" in lines[-1]
    assert any("sampling" in s for s in lines)


def test_an_exception_in_progress_stops_the_match(small_pair):
    (V, F), (W, G) = small_pair

    def fail(line):
        if "embedding" in line:
            raise LookupError("stop here")

    with pytest.raises(LookupError, match="stop here"):
        spectral_corr.match(V, F, W, G, progress=fail, **FAST)
    # the module is still usable afterwards
    assert len(spectral_corr.match(V, F, W, G, **FAST).map) == len(V)


def test_the_gil_is_released_while_matching(creature):
    (V, F), (W, G) = creature
    done = []
    worker = threading.Thread(target=lambda: done.append(spectral_corr.match(V, F, W, G, samples=150, threads=1)))
    start = time.perf_counter()
    worker.start()
    spins = 0
    while worker.is_alive():
        spins += 1  # pure Python: runs only while the match does not hold the GIL
    elapsed = time.perf_counter() - start
    worker.join()
    assert done and len(done[0].map) == len(V)
    assert elapsed > 0.2
    assert spins > 10000, f"the main thread ran only {spins} iterations in {elapsed:.2f} s"
