"""Bad input is a Python exception with the library's (the CLI's) message, never a crash."""
import numpy as np
import pytest

import spectral_corr

from conftest import icosphere

V, F = icosphere(1)  # 42 vertices, 80 faces


def match(V_src, F_src, V_dst=V, F_dst=F, **options):
    return spectral_corr.match(V_src, F_src, V_dst, F_dst, samples=20, **options)


@pytest.mark.parametrize(
    "vertices, message",
    [
        (V[:, :2], r"source mesh: vertices must be a #V by 3 array, got shape \(42, 2\)"),
        (V.ravel(), r"source mesh: vertices must be a #V by 3 array, got shape \(126,\)"),
        (V[None], r"source mesh: vertices must be a #V by 3 array, got shape \(1, 42, 3\)"),
        (np.zeros((0,)), r"source mesh: vertices must be a #V by 3 array, got shape \(0,\)"),
        ([[0, 0, 0], [1, 0]], r"source mesh: vertices cannot be read as an array"),
    ],
)
def test_wrong_vertex_shape(vertices, message):
    with pytest.raises(ValueError, match=message):
        match(vertices, F)


@pytest.mark.parametrize(
    "faces, message",
    [
        (F[:, :2], r"source mesh: faces must be a #F by 3 array, got shape \(80, 2\)"),
        (np.zeros((0,), int), r"source mesh: faces must be a #F by 3 array, got shape \(0,\)"),
        (F + 0.5, r"source mesh: face 0 has vertex index 0.5, not a whole number"),
    ],
)
def test_wrong_face_shape_or_values(faces, message):
    with pytest.raises(ValueError, match=message):
        match(V, faces)


@pytest.mark.parametrize("dtype", [object, complex, bool, "U3"])
def test_wrong_vertex_dtype(dtype):
    with pytest.raises(TypeError, match="source mesh: vertices must be a float or int array, got dtype"):
        match(V.astype(dtype), F)


@pytest.mark.parametrize("dtype", [object, complex, bool])
def test_wrong_face_dtype(dtype):
    with pytest.raises(TypeError, match="source mesh: faces must be an integer array, got dtype"):
        match(V, F.astype(dtype))


def test_whole_float_faces_are_accepted():
    assert len(match(V, F.astype(np.float64)).map) == len(V)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates(bad):
    W = V.copy()
    W[7, 1] = bad
    with pytest.raises(ValueError, match=rf"target mesh: vertex 7 has non-finite coordinate {bad}".replace("nan", "nan")):
        match(V, F, W, F)


@pytest.mark.parametrize("index", [42, 1000, -1, 2**31, -(2**40)])
def test_face_index_out_of_range(index):
    G = F.copy()
    G[5, 2] = index
    with pytest.raises(ValueError, match=rf"target mesh: face 5 has vertex index {index} outside \[0, 42\)"):
        match(V, F, V, G)


def test_empty_arrays():
    with pytest.raises(ValueError, match="source mesh: mesh has no faces"):
        match(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="source mesh: mesh has no faces"):
        match(V, np.zeros((0, 3), int))
    with pytest.raises(ValueError, match=r"source mesh: face 0 has vertex index \d+ outside \[0, 0\)"):
        match(np.zeros((0, 3)), F)


def test_repeated_vertex_in_a_face():
    G = F.copy()
    G[3] = [1, 1, 2]
    with pytest.raises(ValueError, match=r"source mesh: face 3 repeats a vertex \(1, 1, 2\)"):
        match(V, G)


def test_non_manifold_edge():
    extra = np.vstack([V, [[2.0, 2.0, 2.0]]])
    a, b = F[0, 0], F[0, 1]
    G = np.vstack([F, [[a, b, len(V)]]])  # a third face on edge (a, b)
    with pytest.raises(ValueError, match=r"source mesh: non-manifold edge \(\d+, \d+\) is shared by more than two faces"):
        match(extra, G)


def test_degenerate_face():
    W = V.copy()
    a, b, c = F[10]
    W[c] = 0.5 * (W[a] + W[b])  # collinear corners: zero area
    with pytest.raises(ValueError, match=rf"source mesh: face 10 \({a}, {b}, {c}\) has zero area"):
        match(W, F)


def test_all_faces_degenerate():
    with pytest.raises(ValueError, match="zero area"):
        match(np.zeros_like(V), F)


def test_non_orientable_surface():
    # a Möbius strip: a band of 8 quads whose ends are joined with a half twist
    n = 8
    top = [(np.cos(2 * np.pi * i / n), np.sin(2 * np.pi * i / n), 0.3) for i in range(n)]
    bottom = [(np.cos(2 * np.pi * i / n), np.sin(2 * np.pi * i / n), -0.3) for i in range(n)]
    Vm = np.array(top + bottom)
    faces = []
    for i in range(n - 1):
        faces += [[i, i + 1, n + i], [i + 1, n + i + 1, n + i]]
    faces += [[n - 1, n, 2 * n - 1], [n, 0, 2 * n - 1]]  # the twisted joint
    with pytest.raises(ValueError, match="source mesh: .*orient"):
        match(Vm, np.array(faces))


def test_not_a_mesh():
    with pytest.raises(TypeError, match=r"source mesh: expected a mesh \(an object with .vertices and .faces"):
        spectral_corr.match(object(), (V, F))
    with pytest.raises(TypeError, match="match\\(\\) takes 2 meshes or 4 arrays"):
        spectral_corr.match(V, F, V)


def test_read_mesh_missing_file(tmp_path):
    missing = tmp_path / "nope.off"
    with pytest.raises(FileNotFoundError, match=r"nope\.off.*does not exist") as info:
        spectral_corr.read_mesh(missing)
    assert str(info.value) == f"read_mesh: {missing}: file does not exist"


def test_read_mesh_garbled_file(tmp_path):
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    with pytest.raises(OSError, match=r"bad\.off") as info:
        spectral_corr.read_mesh(bad)
    assert not isinstance(info.value, FileNotFoundError)


def test_read_mesh_unknown_extension(tmp_path):
    f = tmp_path / "mesh.xyz"
    f.write_text("1 2 3\n")
    with pytest.raises(OSError, match="unknown extension"):
        spectral_corr.read_mesh(f)


def test_read_mesh_invalid_mesh_is_value_error(tmp_path):
    f = tmp_path / "range.off"
    f.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    with pytest.raises(ValueError, match=r"range\.off"):
        spectral_corr.read_mesh(f)


def test_read_mesh_wrong_path_type():
    with pytest.raises(TypeError):
        spectral_corr.read_mesh(42)
