"""Tests of engines.aggregates (file format, validation, builtins, rotations, merge)."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from engines.aggregates import (
    Aggregate, AggregateError, builtin_aggregate, load_aggregate, merge_aggregates,
    place_aggregate, random_rotation, randomly_oriented, resolve_aggregate, save_aggregate,
    validate_aggregate,
)

A = 500e-9


def write(tmp_path, text, name="agg.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def pair_distances(P):
    d = np.linalg.norm(P[:, None] - P[None], axis=-1)
    return d[np.triu_indices(len(P), 1)]


# --------------------------------------------------------------- file format

def test_save_load_round_trip_exact(tmp_path):
    rng = np.random.default_rng(0)
    agg = randomly_oriented(builtin_aggregate("rod:6", A), rng, position=[1e-6, -2e-6, 3e-7])
    meta = {"source": "test", "seed": 0, "nested": {"phi": 1e-4}}
    p = tmp_path / "a.csv"
    save_aggregate(p, agg.centres, A, meta)
    back = load_aggregate(p)
    np.testing.assert_array_equal(back.centres, agg.centres)       # 17 digits: exact
    assert back.radius == A
    assert back.metadata == meta
    text = p.read_text().splitlines()
    assert text[1].startswith("# metadata: ") and json.loads(text[1][12:]) == meta
    assert text[2] == "x,y,z,radius"
    # an Aggregate can be saved directly, metadata taken from it
    save_aggregate(tmp_path / "b.csv", Aggregate(agg.centres, A, {"k": 1}))
    assert load_aggregate(tmp_path / "b.csv").metadata == {"k": 1}


def test_load_any_column_order_extra_columns_comments(tmp_path):
    p = write(tmp_path, "# made by hand\n\nid, radius ,z,y,x\n0,5e-7,0,0,-5e-7\n# mid comment\n1,5e-7,0,0,5e-7\n")
    agg = load_aggregate(p)
    np.testing.assert_allclose(agg.centres, [[-A, 0, 0], [A, 0, 0]])
    assert agg.n == 2 and agg.metadata == {}


def test_load_spreadsheet_csv_with_byte_order_mark(tmp_path):
    """A CSV saved by a spreadsheet starts with a UTF-8 BOM (and has CRLF line ends)."""
    p = tmp_path / "excel.csv"
    p.write_bytes("x,y,z,radius\r\n-5e-7,0,0,5e-7\r\n5e-7,0,0,5e-7\r\n".encode("utf-8-sig"))
    agg = load_aggregate(p)
    np.testing.assert_allclose(agg.centres, [[-A, 0, 0], [A, 0, 0]])
    p.write_bytes("# metadata: {\"k\": 1}\nx,y,z,radius\n0,0,0,5e-7\n".encode("utf-8-sig"))
    assert load_aggregate(p).metadata == {"k": 1}


@pytest.mark.parametrize("text, match", [
    ("x,y,radius\n0,0,5e-7\n", r"lacks column\(s\) \['z'\]"),
    ("# only comments\n", "no header"),
    ("x,y,z,radius\n", "no spheres"),
    ("x,y,z,radius\n0,0,zero,5e-7\n", "non-numeric"),
    ("x,y,z,radius\n0,0,0\n", "expected 4 fields"),
    ("x,y,z,radius\n0,0,nan,5e-7\n", "NaN or inf"),
    ("x,y,z,radius\n0,0,inf,5e-7\n", "NaN or inf"),
    ("x,y,z,radius\n0,0,0,0\n", "radius must be > 0"),
    ("x,y,z,radius\n0,0,0,-5e-7\n", "radius must be > 0"),
    ("x,y,z,radius\n0,0,0,nan\n", "radius is NaN"),
    ("x,y,z,radius\n-5e-7,0,0,5e-7\n5.5e-7,0,0,5.5e-7\n", "unequal radii.*sphere 1"),
    ("# metadata: {not json}\nx,y,z,radius\n0,0,0,5e-7\n", "metadata is not valid JSON"),
    ("# metadata: [1, 2]\nx,y,z,radius\n0,0,0,5e-7\n", "metadata must be a JSON object"),
])
def test_load_errors(tmp_path, text, match):
    with pytest.raises(AggregateError, match=match):
        load_aggregate(write(tmp_path, text))


def test_load_unreadable(tmp_path):
    with pytest.raises(AggregateError, match="cannot read"):
        load_aggregate(tmp_path / "missing.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(AggregateError, match="cannot read"):
        load_aggregate(tmp_path / "bin.csv")
    with pytest.raises(AggregateError, match="cannot read"):
        load_aggregate(tmp_path)                         # a directory


def test_error_is_a_value_error():
    assert issubclass(AggregateError, ValueError)


# --------------------------------------------------------------- validation

def test_overlap_error_names_pair_and_amount():
    P = np.array([[0, 0, 0], [2 * A, 0, 0], [4 * A - 0.05 * A, 0, 0]])
    with pytest.raises(AggregateError, match=r"spheres 1 and 2 overlap by 2\.5e-08 m = 0\.05 a"):
        validate_aggregate(P, A)


def test_overlap_within_tolerance_is_accepted():
    P = np.array([[0, 0, 0], [2 * A - 0.009 * A, 0, 0]])
    validate_aggregate(P, A)                              # 0.9 % < 1 %
    with pytest.raises(AggregateError, match="overlap"):
        validate_aggregate(P, A, overlap_tol=0.005)
    with pytest.raises(AggregateError, match="overlap"):
        validate_aggregate(np.array([[0, 0, 0], [2 * A - 0.011 * A, 0, 0]]), A)


def test_disconnected_error_names_components():
    P = np.array([[0, 0, 0], [2 * A, 0, 0], [10 * A, 0, 0], [12 * A, 0, 0], [14 * A, 0, 0]])
    with pytest.raises(AggregateError, match=r"disconnected: 2 components.*\[0, 1\]; \[2, 3, 4\]"):
        validate_aggregate(P, A)


def test_contact_threshold():
    validate_aggregate(np.array([[0, 0, 0], [2 * A + 0.9e-3 * A, 0, 0]]), A)     # gap < 1e-3 a
    with pytest.raises(AggregateError, match="disconnected"):
        validate_aggregate(np.array([[0, 0, 0], [2 * A + 1.1e-3 * A, 0, 0]]), A)
    validate_aggregate(np.array([[0, 0, 0], [2 * A + 1.1e-3 * A, 0, 0]]), A, contact_tol=2e-3)


def test_validate_rejects_non_finite_centres_by_index():
    P = np.array([[0, 0, 0], [2 * A, 0, 0], [4 * A, np.nan, 0], [np.inf, 0, 0]])
    with pytest.raises(AggregateError, match=r"NaN or inf \(sphere\(s\) \[2, 3\]\)"):
        validate_aggregate(P, A)
    with pytest.raises(AggregateError, match=r"radius is NaN or inf"):
        validate_aggregate(P[:2], [A, np.inf])


def test_validate_shape_and_count_errors():
    with pytest.raises(AggregateError, match=r"\(N, 3\)"):
        validate_aggregate(np.zeros((2, 2)), A)
    with pytest.raises(AggregateError, match="2 radii for 3 spheres"):
        validate_aggregate(np.zeros((3, 3)), [A, A])
    with pytest.raises(AggregateError, match="not numeric"):
        validate_aggregate([["a", 0, 0]], A)
    with pytest.raises(AggregateError):
        Aggregate(np.zeros((1, 3)), -A)
    with pytest.raises(AggregateError):
        Aggregate(np.full((1, 3), np.inf), A)


def test_save_validates(tmp_path):
    with pytest.raises(AggregateError, match="overlap"):
        save_aggregate(tmp_path / "x.csv", np.zeros((2, 3)), A)
    with pytest.raises(AggregateError, match="JSON"):
        save_aggregate(tmp_path / "x.csv", np.zeros((1, 3)), A, {"bad": object()})
    with pytest.raises(ValueError, match="radius is required"):
        save_aggregate(tmp_path / "x.csv", np.zeros((1, 3)))


# --------------------------------------------------------------- builtins

@pytest.mark.parametrize("name, n", [("monomer", 1), ("doublet", 2), ("rod:1", 1), ("rod:7", 7),
                                     ("tetrahedron", 4), ("  Rod:3 ", 3)])
def test_builtins_are_centred_touching_and_valid(name, n):
    agg = builtin_aggregate(name, A)
    assert agg.n == n and agg.radius == A
    np.testing.assert_allclose(agg.centres.mean(axis=0), 0, atol=1e-22)
    validate_aggregate(agg.centres, A, overlap_tol=0.0, contact_tol=1e-12)
    if n > 1:
        assert pair_distances(agg.centres).min() == pytest.approx(2 * A, rel=1e-14)


def test_builtin_geometry():
    np.testing.assert_allclose(builtin_aggregate("rod:3", A).centres[:, 0], [-2 * A, 0, 2 * A])
    np.testing.assert_allclose(pair_distances(builtin_aggregate("tetrahedron", A).centres), 2 * A, rtol=1e-14)


@pytest.mark.parametrize("name", ["trimer", "rod:", "rod:x", "rod:0", "rod:-2"])
def test_builtin_errors(name):
    with pytest.raises(AggregateError):
        builtin_aggregate(name, A)


def test_builtin_bad_radius():
    with pytest.raises(AggregateError):
        builtin_aggregate("monomer", 0.0)


def test_resolve(tmp_path):
    assert resolve_aggregate("doublet", A).n == 2
    p = tmp_path / "t.csv"
    save_aggregate(p, builtin_aggregate("rod:4", A).centres + 1e-6, A)
    agg = resolve_aggregate(str(p), A)
    assert agg.n == 4
    np.testing.assert_allclose(agg.centre_of_mass, 1e-6)             # files are not recentred
    assert resolve_aggregate(p).n == 4                               # PathLike, radius from the file
    with pytest.raises(AggregateError, match="differs from requested"):
        resolve_aggregate(str(p), 2 * A)
    with pytest.raises(AggregateError, match="neither a builtin"):
        resolve_aggregate(str(tmp_path / "nope.csv"), A)
    with pytest.raises(AggregateError, match="needs a radius"):
        resolve_aggregate("monomer")
    with pytest.raises(AggregateError):
        resolve_aggregate(3, A)


# --------------------------------------------------------------- rotations, placement

def test_random_rotation_reproducible_and_proper():
    r1 = random_rotation(np.random.default_rng(7)).as_matrix()
    r2 = random_rotation(np.random.default_rng(7)).as_matrix()
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_allclose(r1 @ r1.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(r1) == pytest.approx(1.0)
    with pytest.raises(TypeError):
        random_rotation(7)


def test_random_rotations_are_uniform():
    """For Haar rotations R e_x is uniform on the sphere: mean 0, second moment I/3.
    Each component of the mean has sd 1/sqrt(3 n); of <u_i u_j> (i != j) sd 1/sqrt(15 n);
    of <u_i^2> sd sqrt(4/45 / n).  Tolerance: 5 sd."""
    rng = np.random.default_rng(11)
    n = 4000
    u = np.array([random_rotation(rng).apply([1.0, 0.0, 0.0]) for _ in range(n)])
    np.testing.assert_allclose(u.mean(axis=0), 0, atol=5 / np.sqrt(3 * n))
    C = u.T @ u / n
    off = C[np.triu_indices(3, 1)]
    np.testing.assert_allclose(off, 0, atol=5 / np.sqrt(15 * n))
    np.testing.assert_allclose(np.diag(C), 1 / 3, atol=5 * np.sqrt(4 / 45 / n))
    # Haar measure: tr R = 1 + 2 cos(angle) has mean 0 and sd 1
    tr = np.array([np.trace(random_rotation(rng).as_matrix()) for _ in range(n)])
    assert abs(tr.mean()) < 5 / np.sqrt(n)


def test_place_aggregate():
    rng = np.random.default_rng(2)
    agg = builtin_aggregate("tetrahedron", A)
    P0 = agg.centres + [1e-6, 0, 0]                   # off-centre input
    rot = Rotation.random(random_state=rng)
    pos = np.array([3e-6, -1e-6, 2e-6])
    Q = place_aggregate(P0, rot, pos)
    np.testing.assert_allclose(Q.mean(axis=0), pos, rtol=1e-12)
    np.testing.assert_allclose(pair_distances(Q), pair_distances(P0), rtol=1e-12)
    np.testing.assert_allclose(Q - pos, rot.apply(agg.centres), atol=1e-20)
    np.testing.assert_allclose(place_aggregate(P0), agg.centres, atol=1e-21)   # just recentred
    one = place_aggregate(builtin_aggregate("monomer", A), rot, pos)
    assert one.shape == (1, 3)
    np.testing.assert_allclose(one[0], pos)
    moved = randomly_oriented(agg, rng, pos)
    np.testing.assert_allclose(moved.centre_of_mass, pos, rtol=1e-12)
    np.testing.assert_allclose(pair_distances(moved.centres), 2 * A, rtol=1e-12)


# --------------------------------------------------------------- merging

def test_merge_two_monomers_and_recentre():
    m1 = Aggregate(np.array([[1e-6, 0, 0]]), A)
    m2 = Aggregate(np.array([[1e-6, 2 * A, 0]]), A)
    d = merge_aggregates(m1, m2, metadata={"from": [0, 1]})
    assert d.n == 2 and d.metadata == {"from": [0, 1]}
    np.testing.assert_allclose(d.centres, [[0, -A, 0], [0, A, 0]], atol=1e-21)
    big = merge_aggregates(d, Aggregate(np.array([[0, 3 * A, 0]]), A))
    assert big.n == 3
    np.testing.assert_allclose(big.centre_of_mass, 0, atol=1e-21)
    np.testing.assert_allclose(big.centres[:, 1], [-2 * A, 0, 2 * A], atol=1e-21)


def test_merge_errors():
    m1 = Aggregate(np.zeros((1, 3)), A)
    with pytest.raises(AggregateError, match="disconnected"):
        merge_aggregates(m1, Aggregate(np.array([[3 * A, 0, 0]]), A))
    with pytest.raises(AggregateError, match="overlap"):
        merge_aggregates(m1, Aggregate(np.array([[1.5 * A, 0, 0]]), A))
    with pytest.raises(AggregateError, match="radii"):
        merge_aggregates(m1, Aggregate(np.array([[2 * A, 0, 0]]), 1.1 * A))
