"""Shared test data: the bundled creature pair, small procedural spheres, the built CLI."""
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import spectral_corr

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"


def icosphere(subdivisions=2):
    """Unit icosphere: V #V by 3 float64, F #F by 3 int64 (outward winding); 162 vertices at 2."""
    t = (1 + 5**0.5) / 2
    V = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    F = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    V = [np.array(v, float) / np.linalg.norm(v) for v in V]
    for _ in range(subdivisions):
        midpoint = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                m = V[a] + V[b]
                V.append(m / np.linalg.norm(m))
                midpoint[key] = len(V) - 1
            return midpoint[key]

        F = [g for a, b, c in F for g in
             ([a, mid(a, b), mid(c, a)], [b, mid(b, c), mid(a, b)], [c, mid(c, a), mid(b, c)],
              [mid(a, b), mid(b, c), mid(c, a)])]
    return np.array(V), np.array(F, dtype=np.int64)


def bumpy_sphere(subdivisions=2):
    """An icosphere with three bumps, without symmetry (a match has one right answer)."""
    V, F = icosphere(subdivisions)
    V = V * (1 + 0.3 * np.exp(-8 * np.sum((V - [0.6, 0.8, 0.0]) ** 2, axis=1)))[:, None]
    V = V * (1 + 0.15 * np.exp(-8 * np.sum((V - [0.0, -0.6, 0.8]) ** 2, axis=1)))[:, None]
    V = V * (1 + 0.2 * np.exp(-8 * np.sum((V - [-0.7, 0.1, -0.7]) ** 2, axis=1)))[:, None]  # no mirror plane
    return V, F


@pytest.fixture(scope="session")
def creature():
    """The bundled pair: ((V_a, F_a), (V_b, F_b)), same vertex order (identity ground truth)."""
    return spectral_corr.read_mesh(DATA / "creature_a.off"), spectral_corr.read_mesh(DATA / "creature_b.off")


@pytest.fixture(scope="session")
def small_pair():
    """A bumpy sphere (642 vertices) and a rotated, shifted copy with the same vertex order."""
    V, F = bumpy_sphere(3)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return (V, F), (V @ R.T + [0.5, -1.0, 2.0], F)


def _binary(env_name, name):
    """A built tool: $env_name (set by scripts/test.sh, then required), else build/bin/name."""
    path = os.environ.get(env_name)
    if path:
        assert Path(path).is_file(), f"{env_name}={path} does not exist"
        return path
    candidate = ROOT / "build" / "bin" / name
    if candidate.is_file():
        return str(candidate)
    found = shutil.which(name)
    if not found:
        pytest.skip(f"{name} not built (set {env_name})")
    return found


@pytest.fixture(scope="session")
def cli():
    """Path of the built spectral_corr CLI."""
    return _binary("SPECTRAL_CORR_CLI", "spectral_corr")


@pytest.fixture(scope="session")
def eval_cli():
    """Path of the built spectral_eval CLI."""
    return _binary("SPECTRAL_EVAL_CLI", "spectral_eval")


def network_shapes(count=6, subdivisions=2):
    """``count`` bumpy spheres (162 vertices at 2 subdivisions), each with its own bump heights,
    rotation and shift: a small map network whose pairs each have one right answer."""
    V, F = icosphere(subdivisions)
    shapes = []
    for k in range(count):
        W = V * (1 + (0.25 + 0.03 * k) * np.exp(-8 * np.sum((V - [0.6, 0.8, 0.0]) ** 2, axis=1)))[:, None]
        W = W * (1 + (0.15 - 0.01 * k) * np.exp(-8 * np.sum((V - [0.0, -0.6, 0.8]) ** 2, axis=1)))[:, None]
        W = W * (1 + 0.2 * np.exp(-8 * np.sum((V - [-0.7, 0.1, -0.7]) ** 2, axis=1)))[:, None]
        c, s = np.cos(0.5 * k), np.sin(0.5 * k)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        shapes.append((W @ R.T + [0.3 * k, 0.0, -0.1 * k], F.copy()))
    return shapes


#: match options of the network tests: small base sets and basis (a pair of 162-vertex shapes in
#: a fraction of a second), the refinement and the spectral refinement on
# verify_residual_size 0: the verification's residual in the refinement's 40 functions (its default,
# 150, would make these small shapes' bases 150 wide)
NETWORK_OPTIONS = {"samples": 40, "zoomout": 40, "polish": 40, "verify_size": 40, "verify_residual_size": 0, "threads": 1}


def interrupt_child(script, ready, delay=0.0):
    """Run `script` in a child Python on the bundled creature pair (argv[1], argv[2]), read its
    output until `ready(line)` holds for a line, wait `delay` seconds, send SIGINT and collect the
    rest. Returns (return code, stripped output lines, seconds from SIGINT to exit)."""
    import signal
    import subprocess
    import sys
    import time

    child = subprocess.Popen(
        [sys.executable, "-c", script, str(DATA / "creature_a.off"), str(DATA / "creature_b.off")],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        lines = []
        for line in child.stdout:
            lines.append(line.strip())
            if ready(line):
                break
        time.sleep(delay)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        rest, _ = child.communicate(timeout=120)
        latency = time.monotonic() - sent
    finally:
        if child.poll() is None:
            child.kill()
    return child.returncode, lines + rest.split("\n"), latency
