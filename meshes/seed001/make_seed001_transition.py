"""Write ``seed001_transition.msh``: the substructure of seed 001's bridge–embankment transition.

Seed 001 (Park et al. 2020, "Analysis of Dynamic Characteristics of Deformed Concrete Slab Track
on Transition Zone in High-Speed Train Line According to Train Speeds", Appl. Sci. 10, 7174)
models a Rheda-2000-type slab track running from a bridge abutment onto an embankment: track
concrete layer (TCL) on a hydraulically stabilised base (HSB) on a reinforced trackbed, upper
and lower trackbed, and behind the abutment wedges of cement-treated gravel and gravel (its
Table 2; its Figs. 15–16 show the model, not dimensioned). Run
``python meshes/seed001/make_seed001_transition.py`` to regenerate the mesh (numpy and meshio
only, not fetrack, so that fetrack's reader is checked against an independent writer).

Geometry (m; x along the track from the bridge–earthwork boundary, the abutment's back face at
x = 0; y across, the track centreline at y = 0; z up, z = 0 at the TCL top). From the seed:
the 120 m model length, the upper trackbed 3 m and the lower trackbed 2 m thick. Assumed (the
seed gives no dimension; typical Rheda 2000 / Korean high-speed values):

* TCL 0.24 m thick, 2.8 m wide; HSB 0.30 m thick, 3.4 m wide (Rheda 2000 slab on its HSB);
* reinforced trackbed 0.30 m thick;
* model: 10 m over the abutment and 110 m of earthwork, ``−10 ≤ x ≤ 110``; half-width 5 m
  (vertical sides: the seed puts infinite elements on its lateral and bottom boundaries);
* abutment: a concrete block ``−10 ≤ x ≤ 0`` from the model's bottom to the HSB's underside
  (the TCL and HSB run on over it);
* cement-treated gravel wedge behind the abutment, over the whole trackbed height
  ``z_b = −5.84 ≤ z ≤ z_r = −0.84`` (under the reinforced trackbed): ``0 ≤ x ≤ 2 + (z − z_b)``
  (2 m at the bottom, back face inclined 1:1, 7 m at the top);
* gravel wedge behind it, 3 m wide along x: ``2 + (z − z_b) ≤ x ≤ 5 + (z − z_b)``.

Physical groups (volumes) named after the seed's Table 2 layers: ``TCL``, ``HSB``,
``abutment``, ``cement_treated_gravel``, ``gravel``, ``reinforced_trackbed``,
``upper_trackbed``, ``lower_trackbed``. Surfaces: ``bottom`` (z = z_b), ``x_min`` (x = −10),
``x_max`` (x = 110), ``y_min``, ``y_max`` (y = ∓5), ``top`` (every upward boundary face: the TCL
top, the HSB's shoulders beside it, the trackbed's beside that). 8-node hexahedra in gmsh (=
VTK) node order; boundary quads counter-clockwise seen from outside. The structured columns of
nodes follow the wedges' inclined faces, so every cell lies in one layer.

Volumes (closed form, for the test): TCL 120 · 0.24 · 2.8 = 80.64 m³; HSB 120 · 0.3 · 3.4 =
122.4 m³; abutment 10 · 5.3 · 10 = 530 m³; cement-treated gravel 10 · 5 · (2 + 5/2) = 225 m³;
gravel 10 · 5 · 3 = 150 m³; reinforced trackbed 110 · 0.3 · 10 = 330 m³.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import meshio
import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "seed001_transition.msh"

T_TCL, T_HSB, T_REINF, T_UPPER, T_LOWER = 0.24, 0.30, 0.30, 3.0, 2.0
W_TCL, W_HSB, HALF = 2.8, 3.4, 5.0
X_MIN, X_MAX = -10.0, 110.0
CTG_BOTTOM, GRAVEL_WIDTH, SLOPE = 2.0, 3.0, 1.0  # wedge: x = CTG_BOTTOM + SLOPE (z − z_b)
X_ADAPT = 20.0  # where the columns are vertical again

Z_TCL_BOTTOM = -T_TCL
Z_HSB_BOTTOM = Z_TCL_BOTTOM - T_HSB
Z_REINF_BOTTOM = Z_HSB_BOTTOM - T_REINF
Z_UPPER_BOTTOM = Z_REINF_BOTTOM - T_UPPER
Z_BOTTOM = Z_UPPER_BOTTOM - T_LOWER

MATERIALS = (
    "TCL",
    "HSB",
    "abutment",
    "cement_treated_gravel",
    "gravel",
    "reinforced_trackbed",
    "upper_trackbed",
    "lower_trackbed",
)

CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
)
FACE = {
    "-z": [0, 3, 2, 1],
    "+z": [4, 5, 6, 7],
    "-y": [0, 1, 5, 4],
    "+x": [1, 2, 6, 5],
    "+y": [2, 3, 7, 6],
    "-x": [3, 0, 4, 7],
}


def _lines(*pieces: tuple[float, float, float]) -> np.ndarray:
    """Grid lines from ``(start, stop, size)`` pieces (equal cells of at most ``size``)."""
    out = []
    for a, b, h in pieces:
        n = max(1, int(np.ceil((b - a) / h - 1e-9)))
        out.append(np.linspace(a, b, n + 1))
    return np.unique(np.round(np.concatenate(out), 9))


def build(
    dx: float = 0.6, dx_far: float = 1.2, dy: float = 0.35, slab_cells: int = 2
) -> meshio.Mesh:
    """The transition mesh; ``dx`` along x from the abutment to 75 m, ``dx_far`` beyond and
    over the abutment's far end, ``dy`` across under the TCL, ``slab_cells`` cells through the
    thickness of each of the TCL, the HSB and the reinforced trackbed."""
    if slab_cells < 1:
        raise ValueError(f"slab_cells = {slab_cells} must be >= 1")
    ns = slab_cells + 1
    height = Z_REINF_BOTTOM - Z_BOTTOM
    # logical columns: abutment | cement-treated gravel | gravel | adapter | uniform
    n1 = max(2, int(np.ceil((CTG_BOTTOM + SLOPE * height) / dx)))
    n2 = max(1, int(np.ceil(GRAVEL_WIDTH / dx)))
    top_i2 = CTG_BOTTOM + GRAVEL_WIDTH + SLOPE * height
    n3 = max(2, int(np.ceil((X_ADAPT - CTG_BOTTOM - GRAVEL_WIDTH) / dx)))
    x_ab = _lines((X_MIN, -3.0, dx_far), (-3.0, 0.0, dx))
    x_far = _lines((X_ADAPT, 75.0, dx), (75.0, X_MAX, dx_far))
    assert top_i2 < X_ADAPT
    half = _lines((0.0, W_TCL / 2, dy), (W_TCL / 2, W_HSB / 2, dy), (W_HSB / 2, 2.2, 0.5))
    ys = np.concatenate([-half[::-1], half[1:], [2.8, 3.8, HALF]])
    ys = np.unique(np.concatenate([ys, -ys]))
    zs = np.unique(
        np.round(
            np.concatenate(
                [
                    np.linspace(Z_TCL_BOTTOM, 0.0, ns),
                    np.linspace(Z_HSB_BOTTOM, Z_TCL_BOTTOM, ns),
                    np.linspace(Z_REINF_BOTTOM, Z_HSB_BOTTOM, ns),
                    [Z_REINF_BOTTOM - d for d in (0.5, 1.0, 1.6, 2.3, T_UPPER)],
                    np.linspace(Z_BOTTOM, Z_UPPER_BOTTOM, 4),
                ]
            ),
            9,
        )
    )
    nx = x_ab.size + n1 + n2 + n3 + x_far.size - 1
    ny, nz = ys.size, zs.size

    def column_x(z: np.ndarray) -> np.ndarray:
        """``(nx, len(z))`` x of every column at heights ``z``."""
        zeta = np.clip(z, Z_BOTTOM, Z_REINF_BOTTOM) - Z_BOTTOM
        i1 = CTG_BOTTOM + SLOPE * zeta
        i2 = i1 + GRAVEL_WIDTH
        s1 = np.linspace(0.0, 1.0, n1 + 1)[1:, None]
        s2 = np.linspace(0.0, 1.0, n2 + 1)[1:, None]
        s3 = np.linspace(0.0, 1.0, n3 + 1)[1:-1, None]
        rows = [
            np.repeat(x_ab[:, None], z.size, axis=1),
            s1 * i1[None, :],
            i1[None, :] + s2 * GRAVEL_WIDTH,
            i2[None, :] + s3 * (X_ADAPT - i2[None, :]),
            np.repeat(x_far[:, None], z.size, axis=1),
        ]
        return np.concatenate(rows)

    X = column_x(zs)  # (nx, nz)
    assert X.shape == (nx, nz) and np.all(np.diff(X, axis=0) > 0)
    ii, jj, kk = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    points = np.column_stack([X[ii, kk].ravel(), ys[jj].ravel(), zs[kk].ravel()])

    def nid(i, j, k):
        return (i * ny + j) * nz + k

    ci, cj, ck = (
        a.ravel()
        for a in np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(nz - 1), indexing="ij")
    )
    ym = 0.5 * (ys[cj] + ys[cj + 1])
    zm = 0.5 * (zs[ck] + zs[ck + 1])
    n_ab = x_ab.size - 1
    region = np.select(
        [ci < n_ab, ci < n_ab + n1, ci < n_ab + n1 + n2], [0, 1, 2], 3
    )  # abutment, CTG, gravel, embankment (by logical column)
    mat = np.full(ci.size, -1)
    tcl = zm > Z_TCL_BOTTOM
    hsb = ~tcl & (zm > Z_HSB_BOTTOM)
    reinf = ~tcl & ~hsb & (zm > Z_REINF_BOTTOM)
    deep = zm < Z_REINF_BOTTOM
    mat[tcl & (np.abs(ym) < W_TCL / 2)] = 0
    mat[hsb & (np.abs(ym) < W_HSB / 2)] = 1
    mat[(region == 0) & (reinf | deep)] = 2
    mat[(region > 0) & reinf] = 5
    mat[(region == 1) & deep] = 3
    mat[(region == 2) & deep] = 4
    mat[(region == 3) & deep & (zm > Z_UPPER_BOTTOM)] = 6
    mat[(region == 3) & deep & (zm < Z_UPPER_BOTTOM)] = 7
    keep = mat >= 0
    ci, cj, ck, mat = ci[keep], cj[keep], ck[keep], mat[keep]
    cells = np.column_stack([nid(ci + a, cj + b, ck + c) for a, b, c in CORNERS])

    def faces(mask, side):
        return cells[mask][:, FACE[side]]

    # an upward face is on the boundary where the cell above is missing
    present = np.zeros((nx - 1, ny - 1, nz - 1), dtype=bool)
    present[ci, cj, ck] = True
    above = np.zeros(ci.size, dtype=bool)
    inner = ck < nz - 2
    above[inner] = present[ci[inner], cj[inner], ck[inner] + 1]
    sets = {
        "bottom": faces(ck == 0, "-z"),
        "x_min": faces(ci == 0, "-x"),
        "x_max": faces(ci == nx - 2, "+x"),
        "y_min": faces(cj == 0, "-y"),
        "y_max": faces(cj == ny - 2, "+y"),
        "top": faces(~above, "+z"),
    }
    used, inverse = np.unique(
        np.concatenate([cells.ravel()] + [f.ravel() for f in sets.values()]), return_inverse=True
    )
    points = points[used]
    cells = inverse[: cells.size].reshape(-1, 8)
    quads, quad_tag, start = [], [], cells.size
    tags = {name: (i + 1, 3) for i, name in enumerate(MATERIALS)}
    for t, (name, f) in enumerate(sets.items(), start=1):
        quads.append(inverse[start : start + f.size].reshape(-1, 4))
        quad_tag.append(np.full(len(f), t, dtype=np.int32))
        start += f.size
        tags[name] = (t, 2)
    hex_tag = (mat + 1).astype(np.int32)
    qt = np.concatenate(quad_tag)
    return meshio.Mesh(
        points,
        [("hexahedron", cells), ("quad", np.concatenate(quads))],
        cell_data={"gmsh:physical": [hex_tag, qt], "gmsh:geometrical": [hex_tag, qt]},
        field_data={k: np.array(v) for k, v in tags.items()},
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dx", type=float, default=0.6, help="cell size along x near the track, m")
    parser.add_argument("--dx-far", type=float, default=1.2, help="cell size beyond 75 m, m")
    parser.add_argument("--dy", type=float, default=0.35, help="cell size across under the TCL")
    parser.add_argument(
        "--slab-cells", type=int, default=2, help="cells through the TCL, HSB, reinforced layer"
    )
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    mesh = build(args.dx, args.dx_far, args.dy, args.slab_cells)
    meshio.gmsh.write(args.out, mesh, fmt_version="2.2", binary=True)
    n = len(mesh.cells_dict["hexahedron"])
    print(f"wrote {args.out}: {len(mesh.points)} nodes, {n} hexahedra")


if __name__ == "__main__":
    main()
