"""spectral_corr.dask.match_network on a 2-worker LocalCluster (processes, 1 thread each): every
map equals the single-pair match(); a bad shape fails only its pairs; a worker killed mid-run
loses and corrupts nothing (Dask recomputes what it held and reruns its tasks)."""
import itertools
import logging
import os

import numpy as np
import pytest

import spectral_corr
from conftest import NETWORK_OPTIONS, network_shapes

distributed = pytest.importorskip("distributed")  # python/requirements.txt installs it
from spectral_corr.dask import match_network  # noqa: E402


@pytest.fixture(scope="module")
def shapes():
    return network_shapes(6)


@pytest.fixture(scope="module")
def reference(shapes):
    """match() of every ordered pair, one at a time in this process."""
    return {(s, d): spectral_corr.match(shapes[s], shapes[d], **NETWORK_OPTIONS).map
            for s, d in itertools.permutations(range(len(shapes)), 2)}


def local_cluster(tmp_path):
    # processes, so that a worker can die; no dashboard (no port to bind, no bokeh needed); the
    # workers' scratch space in the test's directory (not in $HOME or a shared /tmp path)
    return distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                    local_directory=str(tmp_path / "dask"), silence_logs=logging.ERROR)


def test_network_maps_equal_match(shapes, reference, tmp_path):
    log = tmp_path / "tasks.log"

    class LogTasks(distributed.WorkerPlugin):
        """Appends "<pid> <key>" to the log whenever a worker starts a task."""

        def transition(self, key, start, finish, **kwargs):
            if finish == "executing":
                with open(log, "a") as f:
                    f.write(f"{os.getpid()} {key}\n")

    with local_cluster(tmp_path) as cluster, distributed.Client(cluster) as client:
        client.register_plugin(LogTasks())
        results = match_network(client, shapes, **NETWORK_OPTIONS)
        assert list(results) == list(itertools.permutations(range(6), 2))
        for pair, r in results.items():
            assert isinstance(r, spectral_corr.MatchResult), r
            assert np.array_equal(r.map, reference[pair]), pair
        # each shape was prepared once (not once per pair), and both workers took part
        started = [line.split() for line in log.read_text().splitlines()]
        prepares = sorted(key.split("-")[2] for _, key in started if "prepare" in key)
        assert prepares == [str(i) for i in range(6)], prepares
        assert sum("match" in key for _, key in started) == 30
        assert len({pid for pid, _ in started}) == 2
        # a bad shape (and a path that does not exist) fails only its pairs
        V, F = shapes[1]
        bad = V.copy()
        bad[3, 2] = np.nan
        few = match_network(client, [shapes[0], (bad, F), shapes[2], str(tmp_path / "missing.off")],
                            [(0, 2), (1, 0), (2, 1), (3, 0), (2, 0)], **NETWORK_OPTIONS)
        assert [r.ok for r in few.values()] == [True, False, False, False, True]
        assert np.array_equal(few[(0, 2)].map, reference[(0, 2)])
        assert np.array_equal(few[(2, 0)].map, reference[(2, 0)])
        assert isinstance(few[(1, 0)].error, ValueError) and "shape 1: vertex 3" in few[(1, 0)].message
        assert isinstance(few[(3, 0)].error, FileNotFoundError)


def test_a_worker_killed_mid_run_loses_nothing(shapes, reference, tmp_path):
    marker = tmp_path / "killed"

    class KillOnce(distributed.WorkerPlugin):
        """Terminates its worker process when the worker starts its third pair, once per run."""

        def setup(self, worker):
            self.started = 0

        def transition(self, key, start, finish, **kwargs):
            if finish == "executing" and "spectral_corr-match" in str(key):
                self.started += 1
                if self.started == 3 and not marker.exists():
                    marker.write_text(f"worker {os.getpid()} killed at {key}\n")
                    os._exit(1)

    with local_cluster(tmp_path) as cluster, distributed.Client(cluster) as client:
        client.register_plugin(KillOnce())
        results = match_network(client, shapes, **NETWORK_OPTIONS)
        assert marker.exists(), "no worker was killed"
        assert len(results) == 30
        for pair, r in results.items():
            assert isinstance(r, spectral_corr.MatchResult), r
            assert np.array_equal(r.map, reference[pair]), pair
