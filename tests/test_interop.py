"""Aggregates in and out of the particle-code formats (engines.aggregates.formats, convert_aggregate.py):
exact round trips, ASE's readers and writers on our files and ours on ASE's, the same validation as the CSV,
and the same encounter from a library aggregate whichever format carried it."""
import glob
import importlib.util
import json
import os

import numpy as np
import pytest

from engines.aggregates import AggregateError, builtin_aggregate, load_aggregate, load_any, resolve_aggregate, save_any
from engines.aggregates.formats import check_length_units, detect_format, parse_spec
from paths import ROOT

A = 5e-7
CONVERT = "yade_scripts/convert_aggregate.py"
ENC = "yade_scripts/encounter.py"


def library_file(n: int) -> str:
    return sorted(glob.glob(os.path.join(ROOT, "data", "aggregates", f"agg_n{n:03d}_*.csv")))[0]


def script(rel: str):
    """The ``main(argv)`` of a script (loaded once per test session)."""
    spec = importlib.util.spec_from_file_location("_interop_" + os.path.basename(rel)[:-3], os.path.join(ROOT, rel))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def liggghts_dump(agg, path, frames=1) -> None:
    """A dump as LIGGGHTS writes it (``dump custom ... id type type x y z ix iy iz vx vy vz fx fy fz omegax
    omegay omegaz radius``), rows shuffled (LIGGGHTS writes them in processor order)."""
    n = agg.n
    order = np.random.default_rng(1).permutation(n)
    out = []
    for f in range(frames):
        out.append(f"ITEM: TIMESTEP\n{1000 * f}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n"
                   + "-1e-5 1e-5\n" * 3 + "ITEM: ATOMS id type type x y z ix iy iz vx vy vz fx fy fz omegax "
                   "omegay omegaz radius \n")
        for i in order:
            p = agg.centres[i]
            out.append(f"{i + 1} 1 1 {p[0]!r} {p[1]!r} {p[2]!r} 0 0 0 0 0 0 0 0 0 0 0 0 {agg.radius!r} \n")
    with open(path, "w") as fh:
        fh.write("".join(out))


def write(path, text: str) -> str:
    with open(path, "w") as fh:
        fh.write(text)
    return str(path)


def data_text(rows, units="si", style="sphere") -> str:
    body = "".join(" ".join(str(v) for v in r) + "\n" for r in rows)
    return (f"LAMMPS data file via write_data, version 2Aug2023, timestep = 0, units = {units}\n\n{len(rows)} atoms\n"
            f"1 atom types\n\n-1 1 xlo xhi\n-1 1 ylo yhi\n-1 1 zlo zhi\n\nAtoms # {style}\n\n{body}")


# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ext", ["data", "lammps", "dump", "lammpstrj", "xyz", "extxyz", "csv"])
def test_round_trip_is_exact(tmp_path, ext):
    agg = load_aggregate(library_file(8))
    path = str(tmp_path / f"agg.{ext}")
    save_any(path, agg, meta={"note": "test"})
    back = resolve_aggregate(path, A)
    assert np.array_equal(back.centres, agg.centres) and back.radius == agg.radius
    assert back.metadata.get("format", "csv") == detect_format(path, open(path).read().splitlines())


def test_format_from_content_extension_or_prefix(tmp_path):
    agg = builtin_aggregate("rod:3", A)
    p = str(tmp_path / "agg.txt")                       # no telling extension: the content decides
    for fmt in ("lammps-data", "lammps-dump", "extxyz"):
        save_any(f"{fmt}:{p}", agg)
        assert load_any(p).metadata["format"] == fmt
        assert load_any(f"{fmt}:{p}").metadata["format"] == fmt
    assert parse_spec("dump,frame=last,units=micro:a/b.txt") == ("a/b.txt", "lammps-dump",
                                                                  {"frame": "last", "units": "micro"})
    assert parse_spec("monomer") == ("monomer", None, {})


def test_liggghts_dump_columns_order_and_frames(tmp_path):
    agg = load_aggregate(library_file(6))
    p = str(tmp_path / "post.liggghts")
    liggghts_dump(agg, p, frames=3)
    for frame in ("last", "2", "-1", "0"):
        back = load_any(f"dump,frame={frame}:{p}")
        assert np.array_equal(back.centres, agg.centres) and back.radius == agg.radius   # sorted by id
    assert load_any(f"frame=last:{p}").metadata["timestep"] == "2000"
    with pytest.raises(AggregateError, match="3 frames; choose one"):
        load_any(p)


def test_scaled_coordinates_and_diameter(tmp_path):
    agg = builtin_aggregate("rod:3", A)
    lo, hi = -2e-6, 2e-6
    xs = (agg.centres - lo) / (hi - lo)
    rows = "".join(f"{i + 1} 1 {2 * A!r} {x[0]!r} {x[1]!r} {x[2]!r}\n" for i, x in enumerate(xs))
    p = write(tmp_path / "s.dump", "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n"
                                   + f"{lo} {hi}\n" * 3 + f"ITEM: ATOMS id type diameter xs ys zs\n{rows}")
    back = load_any(p)
    assert np.allclose(back.centres, agg.centres, rtol=0, atol=1e-20) and back.radius == A


def test_units_stated_converted_and_refused(tmp_path):
    agg = builtin_aggregate("tetrahedron", A)
    rows = [(i + 1, 1, 1000.0, 1000, *(p * 1e9)) for i, p in enumerate(agg.centres)]     # nm
    p = write(tmp_path / "nm.data", data_text(rows, units="nano"))
    back = load_any(p)
    assert np.allclose(back.centres, agg.centres, rtol=1e-14, atol=1e-22) and back.radius == pytest.approx(A)
    p = write(tmp_path / "nm_as_si.data", data_text(rows, units="si"))
    with pytest.raises(AggregateError, match="look like nm given as si; state the unit, e.g. 'units=nano"):
        load_any(p)
    assert np.allclose(load_any(f"units=nano:{p}").centres, back.centres)
    with pytest.raises(AggregateError, match="look like um"):
        check_length_units(0.5, "f")
    check_length_units(A, "f")                          # the project's own radius passes


def test_validation_as_the_csv(tmp_path):
    mixed = [(1, 1, 1e-6, 1000, 0.0, 0.0, 0.0), (2, 1, 1.2e-6, 1000, 1.1e-6, 0.0, 0.0)]
    with pytest.raises(AggregateError, match="unequal radii"):
        load_any(write(tmp_path / "m.data", data_text(mixed)))
    over = [(1, 1, 1e-6, 1000, 0.0, 0.0, 0.0), (2, 1, 1e-6, 1000, 0.5e-6, 0.0, 0.0)]
    with pytest.raises(AggregateError, match="overlap"):
        load_any(write(tmp_path / "o.data", data_text(over)))
    apart = [(1, 1, 1e-6, 1000, 0.0, 0.0, 0.0), (2, 1, 1e-6, 1000, 3e-6, 0.0, 0.0)]
    with pytest.raises(AggregateError, match="disconnected"):
        load_any(write(tmp_path / "d.data", data_text(apart)))
    atomic = [(1, 1, 0.0, 0.0, 0.0), (2, 1, 1e-6, 0.0, 0.0)]
    p = write(tmp_path / "a.data", data_text(atomic, style="atomic"))
    with pytest.raises(AggregateError, match="has no diameter; give radius="):
        load_any(p)
    assert load_any(f"data,radius=5e-7:{p}").n == 2
    with pytest.raises(AggregateError, match="frame= is for dumps"):
        load_any(f"data,frame=1,radius=5e-7:{p}")


# -- ASE's own readers and writers --------------------------------------------------------------------------------
@pytest.fixture
def ase_io():
    """ase.io (Debian's python3-ase, installed by make setup); the test is skipped without it."""
    return pytest.importorskip("ase.io")


def test_ase_reads_our_extxyz_and_dump(tmp_path, ase_io):
    agg = load_aggregate(library_file(10))
    xyz, dump = str(tmp_path / "a.xyz"), str(tmp_path / "a.dump")
    save_any(xyz, agg, meta={"script": "test"})
    save_any(dump, agg)
    atoms = ase_io.read(xyz, format="extxyz")
    assert len(atoms) == agg.n and np.array_equal(atoms.get_positions(), agg.centres)
    assert np.array_equal(atoms.arrays["radius"], np.full(agg.n, agg.radius)) and atoms.info["units"] == "m"
    assert list(atoms.arrays["body"]) == [1] * agg.n
    atoms = ase_io.read(dump, format="lammps-dump-text")     # ASE keeps no radius column from a dump
    assert len(atoms) == agg.n and np.array_equal(atoms.get_positions(), agg.centres)


def test_ase_cannot_read_atom_style_sphere(tmp_path, ase_io):
    """Why the data reader and writer are our own: ASE 3.22 knows no atom_style sphere (no diameter)."""
    p = str(tmp_path / "a.data")
    save_any(p, builtin_aggregate("rod:3", A))
    for style in ("atomic", "full"):
        with pytest.raises(Exception):
            ase_io.read(p, format="lammps-data", style=style)


def test_we_read_what_ase_writes(tmp_path, ase_io):
    from ase import Atoms

    agg = load_aggregate(library_file(10))
    atoms = Atoms("X" * agg.n, positions=agg.centres * 1e10)         # ASE's unit: Angstrom
    atoms.new_array("radius", np.full(agg.n, agg.radius * 1e10))
    xyz = str(tmp_path / "ase.xyz")
    ase_io.write(xyz, atoms, format="extxyz")
    with pytest.raises(AggregateError, match="look like Angstrom given as m"):
        load_any(xyz)
    back = load_any(f"units=A:{xyz}")
    assert np.allclose(back.centres, agg.centres, rtol=0, atol=1e-17) and back.radius == pytest.approx(A, rel=1e-8)
    data = str(tmp_path / "ase.data")
    ase_io.write(data, atoms, format="lammps-data", units="metal", atom_style="atomic")
    back = load_any(f"data,units=metal,radius={A!r}:{data}")
    assert np.allclose(back.centres, agg.centres, rtol=0, atol=1e-18) and back.radius == A


# -- through the scripts -------------------------------------------------------------------------------------------
def test_convert_script_and_sidecar(tmp_path):
    main = script(CONVERT)
    src = library_file(5)
    out = str(tmp_path / "agg.data")
    assert main([src, out, "--density", "2000"]) == 0
    side = json.load(open(out + ".json"))
    assert side["n"] == 5 and side["density_kg_m3"] == 2000.0 and side["converted_from"] == src
    assert "units = si" in open(out).readline() and " 2000 " in open(out).read()
    assert main([out, str(tmp_path / "back.csv")]) == 0
    assert np.array_equal(load_aggregate(str(tmp_path / "back.csv")).centres, load_aggregate(src).centres)


def test_same_encounter_from_every_format(tmp_path):
    """A library aggregate exported as LAMMPS data, a LIGGGHTS dump and extended XYZ gives the encounter of
    its CSV: the same row (wall_s apart) and the same trajectory."""
    convert, enc = script(CONVERT), script(ENC)
    src = library_file(2)
    files = {"csv": src, "data": str(tmp_path / "data.lammps"), "xyz": str(tmp_path / "agg.xyz"),
             "dump": str(tmp_path / "post.liggghts")}
    assert convert([src, files["data"]]) == 0
    assert convert([src, files["xyz"]]) == 0
    liggghts_dump(load_aggregate(src), files["dump"])
    rows = {}
    for k, f in files.items():
        out = str(tmp_path / f"{k}.csv")
        assert enc(["--i", f, "--j", "monomer", "--x0", "0.1", "--y0", "0.3", "--seed", "2",
                    "--out", out, "--trajectory", str(tmp_path / f"{k}_t.csv")]) == 0
        rows[k] = (open(out).read().splitlines(), open(str(tmp_path / f"{k}_t.csv")).read())
    head = rows["csv"][0][0].split(",")
    keep = [i for i, c in enumerate(head) if c != "wall_s"]
    for k, (lines, traj) in rows.items():
        assert [[ln.split(",")[i] for i in keep] for ln in lines] == \
               [[ln.split(",")[i] for i in keep] for ln in rows["csv"][0]], k
        assert traj == rows["csv"][1], k


BAD_INPUTS = [
    ("dump without a radius column",
     lambda t: [CONVERT, write(t / "a.dump", "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n"
                               "0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n"), str(t / "o.csv")],
     "lack radius"),
    ("LAMMPS data file of mixed radii",
     lambda t: [CONVERT, write(t / "m.data", data_text([(1, 1, 1e-6, 1000, 0, 0, 0), (2, 1, 1.2e-6, 1000, 1.1e-6, 0, 0)])),
                str(t / "o.csv")], "unequal radii"),
    ("extended XYZ of overlapping spheres",
     lambda t: [CONVERT, write(t / "ov.xyz", '2\nProperties=species:S:1:pos:R:3:radius:R:1\nX 0 0 0 5e-7\n'
                               'X 5e-7 0 0 5e-7\n'), str(t / "o.csv")], "overlap by"),
    ("a data file in nm read as SI",
     lambda t: [CONVERT, write(t / "nm.data", data_text([(1, 1, 1000, 1000, 0, 0, 0), (2, 1, 1000, 1000, 1000, 0, 0)])),
                str(t / "o.csv")], "the lengths look like nm given as si"),
    ("a multi-frame dump without a chosen frame",
     lambda t: [ENC, "--i", (liggghts_dump(builtin_aggregate("doublet", A), t / "m.dump", frames=2), str(t / "m.dump"))[1]],
     "2 frames; choose one with frame=N or frame=last"),
    ("a frame that is not there",
     lambda t: [ENC, "--i", (liggghts_dump(builtin_aggregate("doublet", A), t / "m.dump", frames=2),
                             "dump,frame=5:" + str(t / "m.dump"))[1]], "frame 5 does not exist (2 frame(s))"),
    ("an unknown format prefix", lambda t: [CONVERT, "pdb:" + write(t / "a.pdb", "ATOM\n"), str(t / "o.csv")],
     "unknown format 'pdb'"),
    ("a format prefix of a file that is not there", [CONVERT, "data:{tmp}/a.data", "{tmp}/o.csv"],
     "'data:$TMP/a.data' is neither a builtin (monomer, doublet, tetrahedron, rod:N) nor an existing file"),
    ("an output extension no writer knows", [CONVERT, "rod:3", "{tmp}/o.pdb"], "OUT '{tmp}/o.pdb': unknown extension"
     .replace("{tmp}", "$TMP")),
    ("--dump to a format that is not a trajectory", [ENC, "--dump", "{tmp}/t.csv"],
     "a trajectory is a LAMMPS dump (.dump, .lammpstrj) or extended XYZ"),
    ("--dump-every-strain not above 0", ["yade_scripts/shear_single.py", "--dump", "{tmp}/t.dump",
                                         "--dump-every-strain", "0"], "--dump-every-strain must be finite and > 0"),
    ("--dump-every-strain without --dump", [ENC, "--dump-every-strain", "0.5"], "--dump-every-strain needs --dump FILE"),
]


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_file_is_one_line(desc, case, expected, tmp_path):
    import bad_inputs as bi

    bi.check(bi.run_case(case, tmp_path), expected)
    assert not [f for f in os.listdir(tmp_path) if f.startswith("o.") or f.startswith("t.")], "an output was written"
