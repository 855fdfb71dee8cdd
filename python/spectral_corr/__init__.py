"""spectral_corr: dense point-to-point correspondences between near-isometric triangle meshes
by spectral assignment (Pan & Shapiro), the C++ library's Python package.

    import spectral_corr
    V1, F1 = spectral_corr.read_mesh("data/creature_a.off")
    V2, F2 = spectral_corr.read_mesh("data/creature_b.off")
    result = spectral_corr.match(V1, F1, V2, F2, seed=0)
    result.map        # #V1 int32: target vertex of each source vertex (-1 = unmatched)

Meshes are numpy arrays (V #V by 3, F #F by 3 0-based), a (V, F) pair, or any object with
``.vertices`` and ``.faces`` (a trimesh.Trimesh, for instance). Keyword options are the CLI's long
flag names with '-' as '_' (``samples``, ``k``, ``refine``, ``paper``, ...) with the CLI's
defaults (both come from the library's ``PipelineOptions{}``: see ``default_options()``); the
same inputs, options and seed give the CLI's map. Matching runs without the GIL; Ctrl-C stops
it at the next stage with KeyboardInterrupt.

Errors: a bad mesh or option value raises ValueError with the library's message (the CLI's),
a value of the wrong type TypeError, an unreadable file OSError (FileNotFoundError when it
does not exist), a numerical failure RuntimeError.

Many pairs: ``match_many(shapes, pairs, **options)`` does each shape's own work once and runs
the pairs on all cores; ``prepare_shape`` and ``match_prepared`` split the same work for other
schedulers (a :class:`PreparedShape` pickles), and ``spectral_corr.dask.match_network`` runs a
map network on a Dask cluster (``pip install "dask[distributed]"``; imported only when used).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import _core

__version__ = _core.version
__all__ = ["read_mesh", "match", "match_many", "prepare_shape", "match_prepared", "evaluate", "default_options",
           "MatchResult", "PairFailure", "PreparedShape", "Evaluation", "MeshWarning"]

#: One shape's own work (solver-free, picklable: its state is a checked shape cache entry);
#: made by :func:`prepare_shape`, used by :func:`match_prepared`.
PreparedShape = _core.PreparedShape

_INT32_MAX = np.iinfo(np.int32).max


class MeshWarning(UserWarning):
    """What the reader repaired or noticed in a mesh file (the CLI prints these as warnings)."""


@dataclass(frozen=True)
class MatchResult:
    """The result of :func:`match`.

    ``map``: #V(src) int32, the target vertex of each source vertex (-1 = unmatched).
    ``base_src``, ``base_dst``: the matched base vertex pairs (vertex ids; #B each), ``base_score``
    their eigenvector entries (``base_pairs`` gives them as one #B by 2 array).
    ``timings``: seconds per stage (geodesic_setup, sampling, embedding, assignment, verification, refinement,
    dense, spectral_refinement, flip_free, extrinsic, proxy, total). ``warnings``: what the CLI would print as warnings. ``hypotheses``: one dict per
    hypothesis tried (chamfer, mirror, scores, ...), ``chosen_hypothesis`` the index of the one used.
    ``options``: the options line the CLI writes into the map header.
    """

    map: np.ndarray
    base_src: np.ndarray
    base_dst: np.ndarray
    base_score: np.ndarray
    timings: dict
    warnings: list
    hypotheses: list
    chosen_hypothesis: int = 0
    num_src_samples: int = 0
    num_dst_samples: int = 0
    src_radius: float = 0.0
    dst_radius: float = 0.0
    options: str = ""
    ok: ClassVar[bool] = True  #: a map (a :class:`PairFailure` has ok False)

    def __repr__(self):
        return (
            f"MatchResult(map of {len(self.map)} vertices, {len(self.base_src)} base pairs, "
            f"{self.timings.get('total', 0.0):.2f} s, warnings={self.warnings!r})"
        )

    @property
    def base_pairs(self) -> np.ndarray:
        """#B by 2 int32: (source vertex, target vertex) of each matched base pair."""
        return np.stack([self.base_src, self.base_dst], axis=1)


@dataclass(frozen=True)
class PairFailure:
    """A pair of :func:`match_many` (or ``spectral_corr.dask.match_network``) without a map.

    ``pair``: its (source, target) shape indices. ``error``: the exception :func:`match` raises
    for the same meshes (ValueError for a bad mesh, naming it "shape i"; TypeError for a
    non-array; RuntimeError for a numerical failure; OSError for an unreadable file; MemoryError).
    """

    pair: tuple
    error: BaseException
    ok: ClassVar[bool] = False

    @property
    def message(self) -> str:
        return str(self.error)

    def __repr__(self):
        return f"PairFailure(pair={self.pair!r}, {type(self.error).__name__}: {self.error})"


_ERRORS = {"invalid input": ValueError, "io": OSError, "numerical failure": RuntimeError,
           "out of memory": MemoryError}


@dataclass(frozen=True)
class Evaluation:
    """The Princeton measure of a map (:func:`evaluate`; apps/spectral_eval's numbers).

    Errors are geodesic distances on the target between predicted and true image, divided by
    sqrt(area(target)). ``errors``: per ground-truth pair, of the reported variant (direct, or
    mirrored when a symmetry is given and fits better: then ``flipped``). ``within_005`` etc.:
    fraction of pairs with error <= 0.05, 0.10, 0.25. ``curve``: N by 2 (threshold, fraction) of
    the cumulative error curve, thresholds 0 to 0.25 in steps of 0.005.
    """

    points: int
    mean: float
    median: float
    within_005: float
    within_010: float
    within_025: float
    flipped: bool
    symmetry_used: bool
    mean_direct: float
    mean_mirrored: float
    errors: np.ndarray = field(repr=False)
    curve: np.ndarray = field(repr=False)


def default_options() -> dict:
    """The keyword options of :func:`match` with their defaults (the CLI's and the library's)."""
    return _core.default_options()


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh file (.off .obj .ply .stl, optionally .gz) as the CLI reads it.

    Returns (V, F): V #V by 3 float64, F #F by 3 int32 (0-based), vertices in the file's order,
    polygons fan-triangulated, winding made consistent and outward. What the reader repaired is
    reported as a :class:`MeshWarning`.
    Raises FileNotFoundError (missing file), OSError (unreadable or garbled file), ValueError
    (invalid mesh: non-finite coordinates, bad indices, non-manifold, ...).
    """
    path = os.fspath(path)
    if not isinstance(path, str):
        raise TypeError(f"read_mesh: path must be a str or os.PathLike, got {type(path).__name__}")
    V, F, notes = _core.read_mesh(path)
    for note in notes:
        warnings.warn(f"{path}: {note}", MeshWarning, stacklevel=2)
    return V, F


def match(*meshes, progress=None, **options) -> MatchResult:
    """Dense correspondence from a source mesh to a target mesh (the CLI's ``spectral_corr``).

    ``match(V_src, F_src, V_dst, F_dst, **options)`` or ``match(src, dst, **options)`` where each
    mesh is a (V, F) pair or an object with ``.vertices`` and ``.faces``. V: #V by 3 of any float
    or int dtype, F: #F by 3 integer vertex indices (0-based); both are copied.
    Options, by keyword (the CLI's names and defaults, see :func:`default_options`): samples,
    radius, k, c, relative_tolerance, area_scale, neighbourhood, geodesics ("heat",
    "heat-direct", "exact", "fast-heat"), hypotheses, reassign, orient_rounds, improve_hypotheses,
    symmetry_maps, opposite_rounds, self_alignments, improve_compositions, refine, refine_neighbours, refine_unweighted, zoomout,
    zoomout_start, zoomout_step, zoomout_global, polish, polish_start, polish_step, polish_global, extrinsic, verify, verify_size, verify_residual_size, verify_twin_separation,
    verify_twin_margin, verify_twin_curvature (bool), verify_joint (bool), verify_joint_margin,
    verify_margin, flip_free (bool),
    flip_free_size, flip_free_margin, flip_free_curvature, flip_free_veto (bool),
    dense_anchors, orient_neighbours, orient_skip, proxy_above, proxy_vertices, seed, threads, paper.
    ``progress``: optional callable, called with a short line at the start of each stage.
    Returns a :class:`MatchResult`. Raises TypeError (unknown option, wrong type), ValueError
    (option out of the CLI's range; a mesh that is empty, has non-finite coordinates, indices
    out of range, repeated or non-manifold, zero-area faces: the CLI's messages, naming "source
    mesh" or "target mesh"), RuntimeError (numerical failure), KeyboardInterrupt (Ctrl-C).
    """
    if len(meshes) == 2:
        (V_src, F_src), (V_dst, F_dst) = _as_mesh(meshes[0], "source mesh"), _as_mesh(meshes[1], "target mesh")
    elif len(meshes) == 4:
        V_src, F_src, V_dst, F_dst = meshes
    else:
        raise TypeError(
            f"match() takes 2 meshes or 4 arrays (V_src, F_src, V_dst, F_dst), got {len(meshes)} positional arguments"
        )
    if progress is not None and not callable(progress):
        raise TypeError(f"match: progress must be callable or None, got {type(progress).__name__}")
    V_src, V_dst = _vertices(V_src, "source mesh"), _vertices(V_dst, "target mesh")
    F_src, F_dst = _faces(F_src, "source mesh", len(V_src)), _faces(F_dst, "target mesh", len(V_dst))
    result = _core.match(V_src, F_src, V_dst, F_dst, options, progress)
    return MatchResult(**result)


def match_many(shapes, pairs, *, jobs=0, **options) -> list:
    """Match many pairs over one list of shapes, each shape's own work done once.

    ``shapes``: a sequence of meshes, each a (V, F) pair or an object with ``.vertices`` and
    ``.faces`` (converted and validated as :func:`match` does; errors name "shape i").
    ``pairs``: (source, target) indices into ``shapes``, a #P by 2 integer array or a list of
    pairs; a shape may be in any number of pairs, also as both. ``jobs``: pairs matched at the
    same time (0 = one per thread of ``threads``); no map depends on it. ``options``: those of
    :func:`match`, for every pair.

    Returns one entry per pair, in order: a :class:`MatchResult` equal to ``match(shapes[s],
    shapes[d], **options)`` (its timings hold the pair's own stages: geodesic_setup and sampling
    are per shape, 0 here), or a :class:`PairFailure` when the pair cannot be matched: a bad
    shape fails exactly the pairs that use it, with the error ``match`` would raise, and the
    other pairs go on. The GIL is released; Ctrl-C stops the running pairs at their next stage
    and raises KeyboardInterrupt. Raises ValueError/TypeError (before any work) for malformed
    pairs, an index outside the shapes, or a bad option.
    """
    shapes = list(shapes)
    P = _pairs(pairs, len(shapes), "match_many")
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 0:
        raise TypeError(f"match_many: jobs must be an int >= 0, got {jobs!r}")
    converted, failed = {}, {}
    for i in sorted(set(P.ravel().tolist())):
        try:
            converted[i] = _mesh_arrays(shapes[i], f"shape {i}")
        except (TypeError, ValueError) as e:
            failed[i] = e
    good = sorted(converted)
    index = {i: k for k, i in enumerate(good)}
    run = [p for p, (s, d) in enumerate(P.tolist()) if s not in failed and d not in failed]
    sub = np.array([[index[P[p, 0]], index[P[p, 1]]] for p in run], dtype=np.int32).reshape(-1, 2)
    out = _core.match_many([converted[i][0] for i in good], [converted[i][1] for i in good], good, sub, options,
                           int(jobs))
    results = [None] * len(P)
    for p, r in zip(run, out):
        results[p] = _pair_result(r, (int(P[p, 0]), int(P[p, 1])))
    for p, (s, d) in enumerate(P.tolist()):
        if results[p] is None:
            results[p] = PairFailure((s, d), failed[s] if s in failed else failed[d])
    return results


def prepare_shape(mesh, *, where="mesh", cache_dir=None, **options) -> PreparedShape:
    """One shape's own work (validate, orient, factor, sample, MDS, normals, eigenbasis), done once.

    ``mesh``: a (V, F) pair or an object with ``.vertices`` and ``.faces``. ``options``: the
    per-shape ones matter (samples, radius, seed, geodesics, zoomout), every one is checked.
    ``cache_dir``: a directory (e.g. on a shared filesystem) holding the shape cache entries of
    ``spectral_corr batch --cache``'s format, keyed by a hash of the arrays and the per-shape
    options: an entry is loaded when it is there and passes its checks, else computed and written
    atomically (a rejected entry is recomputed, never trusted; the reason is in ``notes``).
    The result pickles (as the checked cache entry's bytes) and serves any number of pairs through
    :func:`match_prepared`. Raises as :func:`match` for a bad mesh or option.
    """
    V, F = _mesh_arrays(mesh, where)
    if not isinstance(where, str):
        raise TypeError(f"prepare_shape: where must be a str, got {type(where).__name__}")
    cache_dir = "" if cache_dir is None else os.fspath(cache_dir)
    return _core.prepare_shape(V, F, options, where, cache_dir)


def match_prepared(src: PreparedShape, dst: PreparedShape, *, progress=None, **options) -> MatchResult:
    """The pair's part of :func:`match` on two prepared shapes: the same map as ``match`` on their
    meshes with the same options (which must have the per-shape values the shapes were prepared
    with: else ValueError). Timings hold the pair's stages only. The GIL is released; Ctrl-C
    raises KeyboardInterrupt at the next stage."""
    for s, which in ((src, "src"), (dst, "dst")):
        if not isinstance(s, PreparedShape):
            raise TypeError(f"match_prepared: {which} must be a PreparedShape, got {type(s).__name__}")
    if progress is not None and not callable(progress):
        raise TypeError(f"match_prepared: progress must be callable or None, got {type(progress).__name__}")
    return MatchResult(**_core.match_prepared(src, dst, options, progress))


def _pair_result(r, pair):
    """A MatchResult or PairFailure from the binding's dict of one pair."""
    if "error" in r:
        return PairFailure(pair, _ERRORS.get(r["error"], RuntimeError)(r["message"]))
    return MatchResult(**r)


def _pairs(pairs, num_shapes, where):
    """#P by 2 int32 array of shape indices in [0, num_shapes)."""
    P = _array(pairs, where, "pairs")
    if P.size == 0:
        return np.zeros((0, 2), dtype=np.int32)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"{where}: pairs must be #P by 2 (source, target) shape indices, got shape {P.shape}")
    if P.dtype.kind not in "iu":
        raise TypeError(f"{where}: pairs must be integer shape indices, got dtype {P.dtype}")
    bad = np.argwhere((P < 0) | (P >= num_shapes))
    if len(bad):
        p = bad[0][0]
        raise ValueError(f"{where}: pair {p} ({P[p, 0]}, {P[p, 1]}) names a shape outside [0, {num_shapes})")
    return np.ascontiguousarray(P, dtype=np.int32)


def _mesh_arrays(mesh, where):
    """(V, F) of a mesh-like object as the binding's arrays, validated as match() validates."""
    V, F = _as_mesh(mesh, where)
    V = _vertices(V, where)
    return V, _faces(F, where, len(V))


def evaluate(map, dst, F_dst=None, *, ground_truth=None, ground_truth_sym=None, sym=None, geodesics="heat",
             threads=0) -> Evaluation:
    """Score a dense map with the Princeton measure (the CLI's ``spectral_eval``).

    ``map``: #V(src) target vertex per source vertex (a :class:`MatchResult` is taken as its map).
    ``dst``: the target mesh, as V_dst with ``F_dst``, a (V, F) pair or an object with
    ``.vertices`` and ``.faces``.
    ``ground_truth``: pairs (source vertex, true target vertex) as a #G by 2 array or a pair of
    #G arrays (0-based); None = the identity on the map's vertices (meshes with the same vertex
    order, as the bundled creature pair). ``ground_truth_sym``: #G mirrored true images
    (spectral_eval's --gt-dst-sym), or ``sym``: the target's per-vertex symmetry map (#V(dst),
    0-based; --sym): then a map that fits the mirror better is reported as ``flipped``.
    ``geodesics``: "heat", "heat-direct" or "exact" (slow). ``threads``: 0 = all cores.
    Unmatched or out-of-range map entries count as error 1.
    """
    if isinstance(map, MatchResult):
        map = map.map
    V_dst, F_dst = _as_mesh(dst, "target mesh") if F_dst is None else (dst, F_dst)
    V_dst = _vertices(V_dst, "target mesh")
    F_dst = _faces(F_dst, "target mesh", len(V_dst))
    map = _indices(map, "evaluate: map")
    if ground_truth is None:
        if len(map) > len(V_dst):
            raise ValueError("identity ground truth needs #V(SRC) <= #V(DST); give ground_truth")
        gt_src = gt_dst = np.arange(len(map), dtype=np.int32)
    else:
        gt = ground_truth
        if isinstance(gt, np.ndarray) and gt.ndim == 2:
            if gt.shape[1] != 2:
                raise ValueError(f"evaluate: ground_truth must be #G by 2 or a pair of arrays, got shape {gt.shape}")
            gt = (gt[:, 0], gt[:, 1])
        if not (isinstance(gt, (tuple, list)) and len(gt) == 2):
            raise TypeError("evaluate: ground_truth must be a #G by 2 array or a pair (src, dst) of #G arrays")
        gt_src, gt_dst = _indices(gt[0], "evaluate: ground_truth source"), _indices(gt[1], "evaluate: ground_truth target")
        if len(gt_src) != len(gt_dst):
            raise ValueError(f"evaluate: ground_truth lists differ in length ({len(gt_src)} and {len(gt_dst)})")
    gt_sym = np.zeros(0, dtype=np.int32)
    if ground_truth_sym is not None and sym is not None:
        raise TypeError("evaluate: give ground_truth_sym or sym, not both")
    if ground_truth_sym is not None:
        gt_sym = _indices(ground_truth_sym, "evaluate: ground_truth_sym")
        if len(gt_sym) != len(gt_src):
            raise ValueError(f"evaluate: ground_truth_sym has {len(gt_sym)} entries, ground_truth {len(gt_src)}")
    if sym is not None:
        s = _indices(sym, "evaluate: sym")
        if len(s) != len(V_dst):
            raise ValueError(f"evaluate: sym has {len(s)} entries, DST has {len(V_dst)} vertices")
        if len(gt_dst) and (gt_dst.min() < 0 or gt_dst.max() >= len(s)):
            raise ValueError("evaluate_map: ground-truth target vertex out of range")
        gt_sym = np.ascontiguousarray(s[gt_dst])
    if not isinstance(geodesics, str):
        raise TypeError(f"evaluate: geodesics must be a str, got {type(geodesics).__name__}")
    d = _core.evaluate(map, V_dst, F_dst, gt_src, gt_dst, gt_sym, geodesics, int(threads))
    curve = np.stack([d.pop("curve_thresholds"), d.pop("curve_fractions")], axis=1)
    return Evaluation(curve=curve, **d)


# ---- input conversion: any float/int array to the binding's layouts, with clear errors ----------


def _as_mesh(mesh, where):
    """(V, F) of a mesh-like object: .vertices/.faces (trimesh and the like) or a (V, F) pair."""
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        return mesh.vertices, mesh.faces
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return mesh[0], mesh[1]
    raise TypeError(
        f"{where}: expected a mesh (an object with .vertices and .faces, or a (V, F) pair), got {type(mesh).__name__}"
    )


def _array(a, where, what):
    try:
        return np.asarray(a)
    except (ValueError, TypeError) as e:  # ragged nested lists and the like
        raise ValueError(f"{where}: {what} cannot be read as an array ({e})") from None


def _vertices(V, where):
    """#V by 3 C-contiguous float64 copy-or-view of any float or int array."""
    V = _array(V, where, "vertices")
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{where}: vertices must be a #V by 3 array, got shape {V.shape}")
    if V.dtype.kind not in "fiu":
        raise TypeError(f"{where}: vertices must be a float or int array, got dtype {V.dtype}")
    return np.ascontiguousarray(V, dtype=np.float64)


def _faces(F, where, num_vertices):
    """#F by 3 C-contiguous int32 of any int array (or float array of whole numbers)."""
    F = _array(F, where, "faces")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"{where}: faces must be a #F by 3 array, got shape {F.shape}")
    if F.dtype.kind == "f":
        bad = np.argwhere(~np.isfinite(F) | (F != np.round(F)))
        if len(bad):
            f, c = bad[0]
            raise ValueError(f"{where}: face {f} has vertex index {float(F[f, c])!r}, not a whole number")
    elif F.dtype.kind not in "iu":
        raise TypeError(f"{where}: faces must be an integer array, got dtype {F.dtype}")
    # indices beyond int32 are out of range for any mesh: say so in the library's words before
    # the conversion could wrap them
    outside = np.argwhere((F < -_INT32_MAX) | (F > _INT32_MAX))
    if len(outside):
        f, c = outside[0]
        raise ValueError(f"{where}: face {f} has vertex index {int(F[f, c])} outside [0, {num_vertices})")
    return np.ascontiguousarray(F, dtype=np.int32)


def _indices(a, where):
    """1-d C-contiguous int32 array of vertex indices."""
    a = _array(a, where, "indices")
    if a.ndim != 1:
        raise ValueError(f"{where}: must be a 1-d array, got shape {a.shape}")
    if a.dtype.kind not in "iu" and not (a.dtype.kind == "f" and np.all(a == np.round(a))) and a.size:
        raise TypeError(f"{where}: must be an integer array, got dtype {a.dtype}")
    if a.size and (a.min() < -_INT32_MAX or a.max() > _INT32_MAX):
        raise ValueError(f"{where}: index out of range")
    return np.ascontiguousarray(a, dtype=np.int32)
