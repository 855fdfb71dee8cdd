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
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import _core

__version__ = _core.version
__all__ = ["read_mesh", "match", "evaluate", "default_options", "MatchResult", "Evaluation", "MeshWarning"]

_INT32_MAX = np.iinfo(np.int32).max


class MeshWarning(UserWarning):
    """What the reader repaired or noticed in a mesh file (the CLI prints these as warnings)."""


@dataclass(frozen=True)
class MatchResult:
    """The result of :func:`match`.

    ``map``: #V(src) int32, the target vertex of each source vertex (-1 = unmatched).
    ``base_src``, ``base_dst``: the matched base vertex pairs (vertex ids; #B each), ``base_score``
    their eigenvector entries (``base_pairs`` gives them as one #B by 2 array).
    ``timings``: seconds per stage (geodesic_setup, sampling, embedding, assignment, refinement,
    dense, spectral_refinement, total). ``warnings``: what the CLI would print as warnings. ``hypotheses``: one dict per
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
    symmetry_maps, self_alignments, refine, refine_neighbours, refine_unweighted, zoomout,
    zoomout_start, zoomout_step, zoomout_global, dense_anchors, orient_neighbours, orient_skip, seed, threads, paper.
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
