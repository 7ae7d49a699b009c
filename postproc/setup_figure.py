"""The paper's Fig 2: the set-up of one encounter, drawn in 3D (matplotlib; PNG + JSON sidecar).

Aggregate i with its centre of mass at the origin, aggregate j at its start (x0, y0, -upstream)
(R_out,i + R_out,j) (engines.encounter.place_pair, as a run places them), the shear flow
u = gamma y e_z as arrows in the plane x = 0, and in j's start plane the capture disc of radius
R = R_out,i + R_out,j and the square [0, R]^2 of the paper's (x0, y0) grid (its 20 x 20 nodes
dotted).  Lengths in units of the primary radius a; x vorticity, y gradient, z flow.

    /usr/bin/python3 -m postproc.setup_figure --i rod:3 --j doublet --x0 0.25 --y0 0.5 --out fig2.png
    make setup-figure I=... J=... [X0=0.25] [Y0=0.5]

Library call: :func:`setup_figure`.  No ``yade`` import.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from engines.aggregates import Aggregate  # noqa: E402
from engines.aggregates.morphology import outer_radius  # noqa: E402
from engines.encounter import EncounterSetup, StartPlacement, StopCriteria  # noqa: E402
from engines.outputs import write_sidecar  # noqa: E402
from engines.studies.map_format import node_position  # noqa: E402

__all__ = ["setup_figure", "main"]


def _spheres(ax, centres, a, color):
    u, v = np.mgrid[0:2 * np.pi:14j, 0:np.pi:8j]
    for c in centres / a:
        ax.plot_surface(*_view(c[0] + np.cos(u) * np.sin(v), c[1] + np.sin(u) * np.sin(v), c[2] + np.cos(v)),
                        color=color, linewidth=0, shade=True, alpha=0.95)


def _view(x, y, z):
    """World (x, y, z) to the plot's axes: flow z across, vorticity x in depth, gradient y up."""
    return z, x, y


def setup_figure(agg_i: Aggregate, agg_j: Aggregate, start: StartPlacement, png: str,
                 meta: Optional[dict] = None, names: tuple = ("i", "j"), grid_n: int = 20,
                 stop: StopCriteria = StopCriteria()) -> str:
    """Draw the encounter's start (Fig 2) to ``png`` with a JSON sidecar (``meta`` + the geometry).

    agg_i, agg_j: the aggregates (one primary radius); start: x0, y0 (units of R_out,i + R_out,j),
    upstream, orientations; names: their labels in the title; grid_n: nodes per side of the grid
    square drawn.  Refuses (engines.encounter.StartError) a start in contact, as a run would.
    Returns the PNG path.
    """
    a = agg_i.radius
    if abs(agg_j.radius - a) > 1e-6 * a:
        raise ValueError(f"the aggregates' primary radii differ: {a:g} m and {agg_j.radius:g} m")
    ri, rj = outer_radius(agg_i.centres, a), outer_radius(agg_j.centres, a)
    R = (ri + rj) / a
    xi, xj = EncounterSetup(start, stop).place(agg_i.centres, agg_j.centres, (ri + rj), a)
    z0 = -start.upstream * R
    fig = plt.figure(figsize=(9.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    # the start plane z = z0: capture disc x^2 + y^2 <= R^2 and the grid square [0, R]^2 with its nodes
    t = np.linspace(0, 2 * np.pi, 120)
    ax.plot(*_view(R * np.cos(t), R * np.sin(t), np.full_like(t, z0)), "k-", lw=1.0,
            label=r"capture disc, radius $R_{out,i} + R_{out,j}$")
    sq = np.array([[0, 0], [R, 0], [R, R], [0, R], [0, 0]], dtype=float)
    ax.plot(*_view(sq[:, 0], sq[:, 1], np.full(5, z0)), "g--", lw=1.0,
            label=rf"$(x_0, y_0)$ grid square, {grid_n}$\times${grid_n} nodes")
    nodes = node_position(np.arange(grid_n), grid_n) * R
    gx, gy = np.meshgrid(nodes, nodes)
    ax.scatter(*_view(gx.ravel(), gy.ravel(), np.full(gx.size, z0)), s=0.3, c="g", alpha=0.3, depthshade=False)
    _spheres(ax, xi, a, "C0")
    _spheres(ax, xj, a, "C1")
    ax.scatter(*_view(np.array([start.x0 * R]), np.array([start.y0 * R]), np.array([z0])), s=30, c="r",
               marker="x", depthshade=False, label=f"j's start ($x_0$ = {start.x0:g}, $y_0$ = {start.y0:g})")
    # the flow u = gamma y e_z: arrows in the plane x = 0 upstream of i, length proportional to y
    ys = np.linspace(-1.5 * R, 1.5 * R, 7)
    zc = 0.5 * z0
    ax.quiver(*_view(np.zeros_like(ys), ys, np.full_like(ys, zc)), *_view(0 * ys, 0 * ys, ys * 0.8),
              color="0.4", lw=0.9, arrow_length_ratio=0.2)
    ax.plot(*_view(np.zeros(2), ys[[0, -1]], np.full(2, zc)), color="0.4", lw=0.6)
    ax.plot([], [], color="0.4", label=r"shear flow $u_z = \dot\gamma y$")
    span = {"x": (-1.6 * R, 1.6 * R), "y": (-1.6 * R, 1.6 * R), "z": (z0 - 0.5 * R, 2.0 * R)}
    lims = _view(span["x"], span["y"], span["z"])
    ax.set_xlim(*lims[0])
    ax.set_ylim(*lims[1])
    ax.set_zlim(*lims[2])
    ax.set_box_aspect([l[1] - l[0] for l in lims])
    ax.set_xlabel("z / a (flow)")
    ax.set_ylabel("x / a (vorticity)")
    ax.set_zlabel("y / a (gradient)")
    ax.view_init(elev=15, azim=-60)
    ax.set_title(f"Fig 2 set-up: i = {names[0]} (N = {agg_i.n}), j = {names[1]} (N = {agg_j.n}); "
                 f"j starts {start.upstream:g} R upstream, R = R_out,i + R_out,j = {R:.2f} a", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=130, bbox_inches="tight")
    plt.close(fig)
    write_sidecar(png, dict(meta or {}, figure="Fig 2 set-up", i=names[0], j=names[1], n_i=agg_i.n, n_j=agg_j.n,
                            radius_m=a, r_out_i_m=ri, r_out_j_m=rj, start=start.__dict__, grid_n=grid_n,
                            units="lengths in units of the primary radius a; x0, y0 in units of R_out,i + R_out,j",
                            xi_m=xi, xj_m=xj))
    return png


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in os.path.basename(name))


def _main(argv) -> int:
    from engines.aggregates import random_quaternion, resolve_aggregate
    from engines.cli import add_dataclass_options, dataclass_from_args, input_errors
    from engines.colloids import ColloidParams
    from engines.outputs import check_writable

    p = argparse.ArgumentParser(prog="setup_figure.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--i", default="monomer", help="aggregate i: monomer, doublet, rod:N, tetrahedron, or a CSV file")
    p.add_argument("--j", default="monomer", help="aggregate j (as --i)")
    add_dataclass_options(p, StartPlacement, defaults={"quat_i": None, "quat_j": None})   # None: random
    p.add_argument("--seed", type=int, default=0, help="seed of the random orientations (--quat-i/-j not given)")
    p.add_argument("--radius", type=float, default=ColloidParams().radius, help="primary radius of builtins, m")
    p.add_argument("--grid-n", type=int, default=20, help="nodes per side of the grid square drawn")
    p.add_argument("--out", default=None, help="PNG (+ .json sidecar)")
    p.add_argument("--out-dir", default="out/figures", help="folder of setup_<i>__<j>.png when --out is not given")
    args = p.parse_args(argv)
    with input_errors():
        agg_i = resolve_aggregate(args.i, args.radius)
        agg_j = resolve_aggregate(args.j, args.radius)
        rng = np.random.default_rng(args.seed)
        quats = {k: getattr(args, "__" + k) or random_quaternion(rng) for k in ("quat_i", "quat_j")}
        start = dataclass_from_args(StartPlacement, args, **quats)
        if args.grid_n < 1:
            raise ValueError(f"--grid-n must be >= 1, got {args.grid_n}")
    png = args.out or os.path.join(args.out_dir, f"setup_{_safe(args.i)}__{_safe(args.j)}.png")
    check_writable(png, "--out")
    with input_errors():
        setup_figure(agg_i, agg_j, start, png, {"script": "postproc.setup_figure", "seed": args.seed},
                     names=tuple(os.path.basename(v) for v in (args.i, args.j)), grid_n=args.grid_n)
    print(f"figure: {png}")
    return 0


def main(argv=None) -> int:
    from engines.cli import run_script
    return run_script("setup_figure.py", _main, sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    sys.exit(main())
