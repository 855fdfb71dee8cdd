"""Map networks on Dask (``pip install "dask[distributed]"``): each shape's own work done once
per shape, on some worker, and shared through the scheduler by the pair tasks that need it.

    from distributed import Client, LocalCluster
    from spectral_corr.dask import match_network

    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        results = match_network(client, shapes)          # all ordered pairs
    results[(0, 1)].map                                    # a MatchResult, or a PairFailure

The graph: one ``prepare`` task per shape (:func:`spectral_corr.prepare_shape`: validation,
geodesic factorization, sampling, MDS, normals, Laplace–Beltrami basis), one ``match`` task per
pair depending on its two shapes' tasks (:func:`spectral_corr.match_prepared`). A prepared shape
travels between workers pickled as a shape cache entry (versioned, hash-checked: a worker of
another version or a corrupted transfer fails loudly, never matches a wrong shape). A worker
lost mid-run costs only its tasks: Dask recomputes the prepared shapes it held and reruns its
pairs (every task is deterministic, so the maps are those of an uninterrupted run). With
``cache_dir`` on a filesystem all workers share, each shape is prepared once across runs too.

This module imports ``distributed`` only when :func:`match_network` is called; the base package
never imports it.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import uuid
import warnings

from . import PairFailure, _mesh_arrays, _pairs, match_prepared, prepare_shape, read_mesh
from . import _core

__all__ = ["match_network"]


@dataclasses.dataclass(frozen=True)
class _Prepared:
    """What a prepare task returns: the prepared shape and the reader's warnings (path inputs)."""

    shape: object
    notes: tuple = ()


@dataclasses.dataclass(frozen=True)
class _ShapeFailed:
    """What a prepare task returns for a bad shape: its pairs fail with this error (not retried)."""

    error: BaseException


def _prepare_task(shape, index, options, cache_dir):
    """Prepare shape ``index`` on a worker: a path is read there, arrays come with the task."""
    where = f"shape {index}"
    try:
        notes = ()
        if isinstance(shape, str):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                shape = read_mesh(shape)
            notes = tuple(str(w.message) for w in caught)
        return _Prepared(prepare_shape(shape, where=where, cache_dir=cache_dir, **options), notes)
    except (TypeError, ValueError, OSError, RuntimeError, MemoryError) as e:
        return _ShapeFailed(e)


def _match_task(src, dst, pair, options):
    """Match one pair on a worker from its two prepared shapes (or pass a shape's failure on)."""
    for s in (src, dst):
        if isinstance(s, _ShapeFailed):
            return PairFailure(pair, s.error)
    try:
        r = match_prepared(src.shape, dst.shape, **options)
    except (ValueError, OSError, RuntimeError, MemoryError) as e:
        return PairFailure(pair, e)
    notes = list(src.notes) + (list(dst.notes) if dst is not src else [])
    return dataclasses.replace(r, warnings=notes + list(r.warnings)) if notes else r


def _shape_input(shape, index):
    """A path (read on the worker) or validated arrays; a bad shape as its _ShapeFailed."""
    if isinstance(shape, os.PathLike) or isinstance(shape, str):
        return os.fspath(shape)
    try:
        return _mesh_arrays(shape, f"shape {index}")
    except (TypeError, ValueError) as e:
        return _ShapeFailed(e)


def match_network(client, shapes, pairs=None, *, cache_dir=None, retries=1, **options) -> dict:
    """Match a network of shapes on a Dask cluster, each shape's own work done once.

    ``client``: a ``distributed.Client`` (a LocalCluster, or any scheduler address: on Slurm,
    ``dask_jobqueue.SLURMCluster``). ``shapes``: a sequence of meshes, each a (V, F) pair, an
    object with ``.vertices`` and ``.faces``, or a mesh file path (read on the worker: the file
    must be visible there). ``pairs``: (source, target) shape indices; None = every ordered pair
    (n (n - 1) of n shapes). ``cache_dir``: optional directory visible to every worker where
    prepared shapes are kept between runs (:func:`spectral_corr.prepare_shape`). ``retries``:
    reruns of a task whose function raised unexpectedly (a lost worker is handled by Dask
    itself, see ``distributed.scheduler.allowed-failures``). ``options``: those of
    :func:`spectral_corr.match`, for every pair; ``threads`` defaults to 1 here (a Dask worker
    runs one task per thread).

    Returns ``{(s, d): result}`` in pair order (a pair listed twice is matched once): a :class:`spectral_corr.MatchResult` with the map
    ``spectral_corr.match(shapes[s], shapes[d], **options)`` gives, or a
    :class:`spectral_corr.PairFailure` (a bad shape fails exactly its pairs, with the error
    ``match`` raises; the other pairs go on). Raises ValueError/TypeError before any work for
    malformed pairs or a bad option; ImportError when ``distributed`` is not installed.
    """
    try:
        import distributed  # noqa: F401  (the client's package; imported only here)
    except ImportError as e:
        raise ImportError('spectral_corr.dask needs Dask: pip install "dask[distributed]"') from e
    shapes = list(shapes)
    options = dict(options)
    options.setdefault("threads", 1)
    _core.describe_options(options)  # an unknown or out-of-range option fails here, not on a worker
    if pairs is None:
        pairs = list(itertools.permutations(range(len(shapes)), 2))
    P = _pairs(pairs, len(shapes), "match_network")
    cache_dir = None if cache_dir is None else os.fspath(cache_dir)
    token = uuid.uuid4().hex[:12]  # this call's keys: two calls never share tasks by accident
    prepared = {}
    for i in sorted(set(P.ravel().tolist())):  # only the shapes some pair uses
        prepared[i] = client.submit(_prepare_task, _shape_input(shapes[i], i), i, options, cache_dir,
                                    key=f"spectral_corr-prepare-{i}-{token}", retries=retries)
    order = list(dict.fromkeys((int(s), int(d)) for s, d in P.tolist()))  # a repeated pair runs once
    futures = [client.submit(_match_task, prepared[s], prepared[d], (s, d), options,
                             key=f"spectral_corr-match-{s}-{d}-{p}-{token}", retries=retries)
               for p, (s, d) in enumerate(order)]
    results = client.gather(futures)
    return dict(zip(order, results))
