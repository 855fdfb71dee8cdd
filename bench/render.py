#!/usr/bin/env python3
"""Color-transfer pictures for the benchmark report.

* transfer_ply(src_ply, dst_mesh, map, out_ply): colors of a `spectral_corr --viz` source PLY
  carried to the target through any dense map file, with the rule of visualization.h
  (transfer_colors): each target vertex takes the mean color of the source vertices mapped onto
  it; unreached target vertices take the color of the nearest reached one. Used for pyFM's map,
  so both methods are drawn the same way.
* figure(panels, out_png): one row per pair: source | target through spectral_corr | target
  through pyFM, rendered with matplotlib's Poly3DCollection (flat Lambert shading).

    render.py OUT.png SRC.ply DST.ply [DST_PEER.ply]     draw one pair from the command line
"""
import sys

import numpy as np


def read_ply(path):
    """ASCII PLY with x y z [red green blue] vertices and triangle faces. Returns V, F, C (0..1 or None)."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline().decode("ascii").strip()
            header.append(line)
            if line == "end_header":
                break
        body = f.read().decode("ascii").split("\n")
    if "format ascii 1.0" not in header:
        raise ValueError(f"{path}: only ASCII PLY is supported")
    nv = nf = 0
    props = []
    current = None
    for h in header:
        t = h.split()
        if t[:2] == ["element", "vertex"]:
            nv, current = int(t[2]), "vertex"
        elif t[:2] == ["element", "face"]:
            nf, current = int(t[2]), "face"
        elif t and t[0] == "property" and current == "vertex":
            props.append(t[-1])
    rows = np.array(" ".join(body[:nv]).split(), dtype=np.float64).reshape(nv, len(props))
    V = rows[:, [props.index("x"), props.index("y"), props.index("z")]]
    C = None
    if "red" in props:
        C = rows[:, [props.index("red"), props.index("green"), props.index("blue")]] / 255.0
    fr = np.array(" ".join(body[nv:nv + nf]).split(), dtype=np.int64).reshape(nf, 4)
    return V, fr[:, 1:], C


def write_ply(path, V, F, C):
    c8 = np.clip(np.round(C * 255), 0, 255).astype(int)
    with open(path, "w") as f:
        f.write(f"ply\nformat ascii 1.0\ncomment written by bench/render.py\nelement vertex {len(V)}\n"
                "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
                f"property uchar green\nproperty uchar blue\nelement face {len(F)}\n"
                "property list uchar int vertex_indices\nend_header\n")
        f.write("\n".join(f"{v[0]:.7g} {v[1]:.7g} {v[2]:.7g} {c[0]} {c[1]} {c[2]}" for v, c in zip(V, c8)))
        f.write("\n")
        f.write("\n".join(f"3 {a} {b} {c}" for a, b, c in F))
        f.write("\n")


def read_map(path):
    return np.array([int(l) for l in open(path) if l.strip() and not l.lstrip().startswith("#")], dtype=np.int64)


def transfer_ply(src_ply, dst_mesh, map_path, out_ply):
    from scipy.spatial import cKDTree

    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from pyfm_match import read_off

    _, _, Cs = read_ply(src_ply)
    Vd, Fd = read_off(dst_mesh)
    m = read_map(map_path)
    if len(m) != len(Cs):
        raise ValueError(f"{map_path}: {len(m)} entries, source has {len(Cs)} vertices")
    good = (m >= 0) & (m < len(Vd))
    s = np.zeros((len(Vd), 3))
    n = np.zeros(len(Vd))
    np.add.at(s, m[good], Cs[good])
    np.add.at(n, m[good], 1)
    hit = np.nonzero(n > 0)[0]
    C = np.full((len(Vd), 3), 0.5)
    C[hit] = s[hit] / n[hit, None]
    miss = np.nonzero(n == 0)[0]
    if len(hit) and len(miss):
        _, j = cKDTree(Vd[hit]).query(Vd[miss])
        C[miss] = C[hit[j]]
    write_ply(out_ply, Vd, Fd, C)


def _draw(ax, V, F, C, title, y_up=False):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    # TOSCA stands on z = 0 (z up, x = left/right); FAUST is y up (x = left/right, z = front/back)
    P = V - V.mean(0)
    if y_up:
        P = np.column_stack([P[:, 0], -P[:, 2], P[:, 1]])
    tri = P[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    light = np.array([0.3, -0.6, 0.75])
    light /= np.linalg.norm(light)
    shade = 0.45 + 0.55 * np.abs(n @ light)
    fc = C[F].mean(1) * shade[:, None]
    ax.add_collection3d(Poly3DCollection(tri, facecolors=np.clip(fc, 0, 1), edgecolors="none", linewidths=0))
    r = np.abs(P).max()
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-r, r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=15, azim=-60)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)


def figure(panels, out_png):
    """panels: list of (label, src_ply, dst_ply, peer_dst_ply or None, our_mean, peer_mean or None)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 3 if any(p[3] for p in panels) else 2
    fig = plt.figure(figsize=(3.4 * cols, 3.4 * len(panels)))
    for i, (label, sp, dp, pp, om, pm) in enumerate(panels):
        yu = label.startswith("faust")
        V, F, C = read_ply(sp)
        _draw(fig.add_subplot(len(panels), cols, i * cols + 1, projection="3d"), V, F, C, f"{label}\nsource", yu)
        V, F, C = read_ply(dp)
        _draw(fig.add_subplot(len(panels), cols, i * cols + 2, projection="3d"), V, F, C,
              f"target via spectral_corr\nmean err {om:.3f}" if om is not None else "target via spectral_corr", yu)
        if pp:
            V, F, C = read_ply(pp)
            _draw(fig.add_subplot(len(panels), cols, i * cols + 3, projection="3d"), V, F, C,
                  f"target via pyFM\nmean err {pm:.3f}" if pm is not None else "target via pyFM", yu)
    fig.tight_layout()
    fig.savefig(out_png, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    figure([("pair", sys.argv[2], sys.argv[3], sys.argv[4] if len(sys.argv) > 4 else None, None, None)], sys.argv[1])
