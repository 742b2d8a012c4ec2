"""Meshes: loading, procedural meshes, tangent frames, subdivision, the registry."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor.errors import FileFormatError, SpecError
from brdfactor.render.mesh import Mesh
from brdfactor.render.meshes import (get_mesh, knot, load_mesh, procedural_tangents, sphere, subdivide,
                                     teapot, torus)
from brdfactor.render.meshes.frames import face_normals
from brdfactor.testing import TOL, shared_path

trimesh = pytest.importorskip("trimesh")

SHARED = ["venus", "stanford-bunny", "teapot", "armadillo", "dragon"]


def check_frames(m: Mesh):
    """The invariants every Mesh must hold."""
    tol = TOL["mesh_frame"]
    assert m.positions.dtype == np.float32 and m.normals.dtype == np.float32
    assert m.tangents.dtype == np.float32 and m.faces.dtype == np.uint32
    V = m.positions.shape[0]
    assert m.normals.shape == m.tangents.shape == (V, 3)
    assert m.faces.ndim == 2 and m.faces.shape[1] == 3 and m.faces.max() < V
    n, t = m.normals.astype(float), m.tangents.astype(float)
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < tol
    assert np.abs(np.linalg.norm(t, axis=1) - 1).max() < tol
    assert np.abs(np.einsum("ij,ij->i", n, t)).max() < tol
    assert np.isfinite(m.positions).all()


def as_trimesh(m: Mesh):
    tm = trimesh.Trimesh(m.positions.astype(float), m.faces, process=False)
    tm.merge_vertices()  # weld the UV seams
    return tm


@pytest.mark.parametrize("name", SHARED)
def test_shared_meshes_load(name):
    path = shared_path("meshes", f"{name}.obj")
    m = load_mesh(path)
    check_frames(m)
    assert m.n_triangles > 1000
    r = np.linalg.norm(m.positions, axis=1)
    assert r.max() == pytest.approx(1.0, abs=1e-6)          # normalised into the unit sphere
    lo, hi = m.bounds()
    np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-6)  # centred
    # outward winding: face normals agree with the vertex normals almost everywhere
    fn = face_normals(m.positions, m.faces)
    agree = np.einsum("ij,ij->i", fn, m.normals[m.faces].sum(axis=1).astype(float)) > 0
    assert agree.mean() > 0.95


def test_shared_mesh_by_name_and_refined():
    shared_path("meshes", "venus.obj")
    m = get_mesh("venus")
    assert m.name == "venus" and m.n_triangles == 43357
    big = get_mesh("venus@90000")
    check_frames(big)
    assert 90000 <= big.n_triangles <= 90002
    a0, a1 = as_trimesh(m).area, as_trimesh(big).area
    assert a1 == pytest.approx(a0, rel=1e-6)                  # bisection keeps the surface


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_obj_vertex_normals_are_used(tmp_path):
    # a flat quad whose file normals are deliberately tilted: they must be kept, not recomputed
    vn = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    p = write(tmp_path, "q.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
              f"vn {vn[0]} {vn[1]} {vn[2]}\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    m = load_mesh(p, normalize=False)
    np.testing.assert_allclose(m.normals, np.tile(vn, (4, 1)), atol=1e-6)
    # without vn: area-weighted normals, +z for a counter-clockwise quad in the xy plane
    m2 = load_mesh(write(tmp_path, "q2.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"),
                   normalize=False)
    np.testing.assert_allclose(m2.normals, np.tile([0, 0, 1.0], (4, 1)), atol=1e-7)


@pytest.mark.parametrize("uv_axis", [0, 1])
def test_obj_uv_tangents(tmp_path, uv_axis):
    # u runs along x (uv_axis 0) or along y (uv_axis 1): the tangent must follow u
    vts = [(0, 0), (1, 0), (1, 1), (0, 1)] if uv_axis == 0 else [(0, 0), (0, 1), (1, 1), (1, 0)]
    text = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\n" + "".join(f"vt {a} {b}\n" for a, b in vts)
    text += "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
    m = load_mesh(write(tmp_path, "uv.obj", text), normalize=False)
    assert m.uvs is not None
    expect = np.eye(3)[uv_axis]
    np.testing.assert_allclose(m.tangents, np.tile(expect, (4, 1)), atol=1e-6)


def test_ply_and_glb_scene(tmp_path):
    box = trimesh.creation.box()
    box.export(tmp_path / "box.ply")
    m = load_mesh(tmp_path / "box.ply", normalize=False)
    check_frames(m)
    assert m.n_triangles == 12
    np.testing.assert_allclose(m.bounds()[0], -0.5, atol=1e-6)
    # a scene of two transformed meshes becomes one mesh with the transforms applied
    s = trimesh.Scene()
    ico = trimesh.creation.icosphere(1)
    s.add_geometry(ico, node_name="a", transform=trimesh.transformations.translation_matrix([3, 0, 0]))
    s.add_geometry(box, node_name="b")
    s.export(tmp_path / "scene.glb")
    g = load_mesh(tmp_path / "scene.glb", normalize=False)
    check_frames(g)
    assert g.n_triangles == len(ico.faces) + 12
    assert g.bounds()[1][0] == pytest.approx(4.0, abs=1e-5)
    assert g.bounds()[0][0] == pytest.approx(-0.5, abs=1e-5)


BAD = {
    "empty.obj": ("", "no triangles"),
    "garbage.obj": ("hello\nworld\n", "no triangles"),
    "points.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
    "nan.obj": ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "NaN"),
    "range.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "cannot read"),
    "degenerate.obj": ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate"),
    "bad.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n", "cannot read"),
    "mesh.xyz": ("1 2 3\n", "unsupported"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_mesh_files(tmp_path, name):
    text, words = BAD[name]
    p = write(tmp_path, name, text)
    with pytest.raises(FileFormatError) as exc:
        load_mesh(p)
    assert str(p) in str(exc.value) and words in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        get_mesh(tmp_path / "nothing.obj")


# ---------------------------------------------------------------- procedural
@pytest.mark.parametrize("make, res, count", [
    (sphere, 5, 4 * 5 * 4), (sphere, 12, 4 * 12 * 11), (torus, 4, 4 * 16), (torus, 9, 4 * 81),
    (knot, 3, 16 * 9), (knot, 5, 16 * 25)])
def test_closed_procedural_meshes(make, res, count):
    m = make(res)
    check_frames(m)
    assert m.n_triangles == count
    tm = as_trimesh(m)
    assert tm.is_watertight and tm.is_winding_consistent
    assert tm.volume > 0                                    # counter-clockwise seen from outside
    assert np.linalg.norm(m.positions, axis=1).max() <= 1 + 1e-6


def test_procedural_volumes_converge():
    # the polyhedra approach the analytic solids (inscribed: slightly smaller)
    v_sphere = as_trimesh(sphere(64)).volume
    assert 0.995 * 4 / 3 * np.pi < v_sphere < 4 / 3 * np.pi
    v_torus = as_trimesh(torus(64)).volume
    assert 0.995 * 2 * np.pi ** 2 * 0.7 * 0.3 ** 2 < v_torus < 2 * np.pi ** 2 * 0.7 * 0.3 ** 2


def test_ninety_thousand_triangles():
    assert sphere(150).n_triangles == 89400
    assert torus(150).n_triangles == 90000
    assert knot(75).n_triangles == 90000


@pytest.mark.parametrize("res", [2, 3, 5])
def test_teapot_patches(res):
    m = teapot(res)
    check_frames(m)
    # 32 patches of res x res cells, two triangles each, minus one per cell of the collapsed
    # first row of the 4 lid-knob and 4 bottom patches
    assert m.n_triangles == 32 * 2 * res * res - 8 * res
    assert m.positions.shape[0] == 32 * (res + 1) ** 2
    tm = as_trimesh(m)
    assert tm.is_winding_consistent and tm.volume > 0
    assert not tm.is_watertight                             # Newell's teapot is open


def test_teapot_shape():
    m = teapot(6)
    lo, hi = m.bounds()
    ext = (hi - lo) / (hi - lo).max()
    # Newell's teapot: 6.43 wide (spout to handle, x), 3.15 tall (y after z->y), 4 deep
    np.testing.assert_allclose(ext, [1.0, 3.15 / 6.43, 4.0 / 6.43], atol=0.02)


def test_sphere_uv_tangents_equal_analytic():
    for res in (16, 32):
        m = sphere(res)
        uv = m.uvs.astype(float)
        phi = 2 * np.pi * uv[:, 0]
        t_analytic = np.stack([np.cos(phi), 0 * phi, -np.sin(phi)], 1)   # dP/dphi normalised
        off_pole = (uv[:, 1] > 1e-9) & (uv[:, 1] < 1 - 1e-9)
        err = 1 - np.einsum("ij,ij->i", m.tangents.astype(float), t_analytic)[off_pole]
        assert err.max() < TOL["uv_tangent"] / res ** 2
        equator = np.isclose(uv[off_pole, 1], 0.5)
        assert err[equator].max() < 1e-6                    # symmetric there: exact
    # and the procedural field (for meshes without UVs) is the same latitude field
    n = m.normals.astype(float)[off_pole]
    t_field = procedural_tangents(n)
    mid = np.abs(n[:, 1]) < 0.9
    np.testing.assert_allclose(t_field[mid], t_analytic[off_pole][mid], atol=1e-6)


def test_procedural_field_near_poles_is_orthonormal():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(2000, 3))
    n[:1000] = [0, 1, 0] + 0.05 * rng.normal(size=(1000, 3))  # crowd the pole
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = procedural_tangents(n)
    assert np.abs(np.linalg.norm(t, axis=1) - 1).max() < 1e-12
    assert np.abs(np.einsum("ij,ij->i", t, n)).max() < 1e-12


# ---------------------------------------------------------------- subdivision
def test_midpoint_subdivision():
    m = sphere(8)
    s = subdivide(m, 1)
    check_frames(s)
    assert s.n_triangles == 4 * m.n_triangles
    tm0, tm1 = as_trimesh(m), as_trimesh(s)
    assert tm1.is_watertight and tm1.is_winding_consistent
    assert tm1.area == pytest.approx(tm0.area, rel=1e-6)
    assert s.uvs is not None


def test_bisection_to_target_keeps_seams_closed():
    m = sphere(10)
    s = subdivide(m, target=3 * m.n_triangles)
    check_frames(s)
    assert 3 * m.n_triangles <= s.n_triangles <= 3 * m.n_triangles + 2
    tm = as_trimesh(s)
    assert tm.is_watertight and tm.is_winding_consistent    # no crack along the UV seam
    assert tm.area == pytest.approx(as_trimesh(m).area, rel=1e-6)


# ---------------------------------------------------------------- registry
def test_get_mesh_specs():
    assert get_mesh("sphere:res=6").n_triangles == 4 * 6 * 5
    assert get_mesh("knot:res=3,p=3,q=5").n_triangles == 16 * 9
    assert get_mesh("torus@1000").n_triangles >= 1000
    m = sphere(4)
    assert get_mesh(m) is m


@pytest.mark.parametrize("spec, words", [
    ("cube", "valid choices"), ("sphere:res=x", "integer"), ("sphere:size=3", "res"),
    ("sphere:res", "param=value"), ("sphere@many", "triangle count"), ("sphere:res=0", ">= 2"),
    ("sphere:res=100000", "limit is 2,000,000"), ("teapot@1000000000", "1..2,000,000"), ("torus@0", "out of range")])
def test_get_mesh_errors(spec, words):
    with pytest.raises(SpecError) as exc:
        get_mesh(spec)
    assert words in str(exc.value)
    if spec == "cube":
        for name in ("sphere", "torus", "teapot", "knot"):
            assert name in str(exc.value)


def test_builtin_registry():
    from brdfactor.base.registry import Registry
    from brdfactor.render.meshes import BUILTIN, ProceduralMesh, mesh_names

    assert isinstance(BUILTIN, Registry) and BUILTIN.choices == ("sphere", "torus", "teapot", "knot")
    assert all(isinstance(e, ProceduralMesh) and e.params and e.description for e in BUILTIN.values())
    assert BUILTIN["knot"].params == ("res", "p", "q") and "torus knot" in BUILTIN.help()
    assert BUILTIN["sphere"].build(res=5).n_triangles == get_mesh("sphere:res=5").n_triangles
    assert mesh_names()[:4] == list(BUILTIN)
    with pytest.raises(SpecError, match="<path to"):  # unknown: builtins, shared meshes and a path
        get_mesh("cube")


def test_unreferenced_vertices_dropped(tmp_path):
    from brdfactor.render.meshes.load import _drop_unreferenced, _outward_winding

    p = write(tmp_path, "extra.obj", "v 0 0 0\nv 9 9 9\nv 1 0 0\nv 0 1 0\nf 1 3 4\n")
    m = load_mesh(p, normalize=False)
    assert m.positions.shape == (3, 3) and m.faces.max() == 2
    pos = np.array([[0.0, 0, 0], [5, 5, 5], [1, 0, 0], [0, 1, 0]])
    nrm = np.tile([0.0, 0, 1], (4, 1))
    q, f, n, uv = _drop_unreferenced(pos, np.array([[0, 3, 2]]), nrm, None)
    np.testing.assert_array_equal(q, pos[[0, 2, 3]])
    assert f.tolist() == [[0, 2, 1]] and n.shape == (3, 3) and uv is None
    assert _outward_winding(q, f, n).tolist() == [[1, 2, 0]]  # clockwise against +z normals: flipped


def test_winding_made_outward(tmp_path):
    # clockwise faces with +z file normals: the faces are flipped to agree with the normals
    p = write(tmp_path, "cw.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\n"
              "f 1//1 3//1 2//1\nf 1//1 4//1 3//1\n")
    m = load_mesh(p, normalize=False)
    assert (face_normals(m.positions, m.faces)[:, 2] > 0).all()
    # a closed box wound inside out, no normals: flipped by its signed volume
    box = trimesh.creation.box()
    inside_out = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    inside_out.export(tmp_path / "inv.ply")
    m = load_mesh(tmp_path / "inv.ply")
    tm = trimesh.Trimesh(m.positions, m.faces, process=False)
    assert tm.volume > 0
    # normals point away from the centre
    assert (np.einsum("ij,ij->i", m.normals, m.positions) > 0).all()
