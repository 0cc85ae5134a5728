"""Creases of meshes: sharp corner normals, and CSG crease vertices moved onto both exact surfaces."""

import dataclasses

import numpy as np

import polyprims
from polyprims import CSG, Poly, presets


def sphere(radius=1.0):
    return Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -radius * radius])


def test_cut_sphere_caps_are_flat_and_the_surface_stays_smooth():
    m = polyprims.mesh(sphere(), bounds=((-1.2, -1.2, -1.2), (1.2, 1.2, 0.5)), resolution=40)
    corners = m.corner_normals()
    assert corners.shape == (len(m.faces), 3, 3)
    np.testing.assert_allclose(np.linalg.norm(corners, axis=2), 1.0, atol=1e-12)
    cap = m.face_source == -1
    assert cap.any() and (~cap).any()
    # Every corner of a cap face on z = 0.5 has the cap's own normal, crease corners included.
    np.testing.assert_allclose(corners[cap], np.broadcast_to([0.0, 0.0, 1.0], corners[cap].shape), atol=1e-9)
    # Surface corners: within a few degrees of the exact radial normal, also on the crease.
    surf = corners[~cap].reshape(-1, 3)
    pos = m.vertices[m.faces[~cap].ravel()]
    radial = pos / np.linalg.norm(pos, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", surf, radial).min() > 0.99


def test_csg_crease_corners_take_their_own_surface():
    big, small = sphere(), sphere(0.7).translated([0, 0, 0.9])
    m = polyprims.mesh(CSG("difference", [big, small]), bounds=((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)), resolution=48)
    corners = m.corner_normals()
    src = np.repeat(m.face_source[:, None], 3, axis=1)
    seen = np.zeros((len(m.vertices), 2), bool)
    for k in range(2):
        seen[np.unique(m.faces[m.face_source == k]), k] = True
    crease = seen.all(axis=1)[m.faces]
    assert crease.sum() > 50
    pos = m.vertices[m.faces]
    # Which source is which: the big sphere's faces lie at radius 1.
    k_big = int(np.argmin([abs(np.linalg.norm(pos[src == k], axis=1).mean() - 1.0) for k in range(2)]))
    outward_big = pos / np.linalg.norm(pos, axis=2, keepdims=True)
    centred = pos - [0, 0, 0.9]
    into_small = -centred / np.linalg.norm(centred, axis=2, keepdims=True)  # subtracted: normal points into it
    expected = np.where((src == k_big)[..., None], outward_big, into_small)
    dots = np.einsum("fck,fck->fc", corners, expected)[crease]
    assert dots.min() > 0.97
    # A single normal per vertex could not do this: the two surfaces meet at a sharp angle.
    assert np.einsum("fck,fck->fc", outward_big, into_small)[crease].max() < 0.9


def test_csg_crease_vertices_lie_on_both_surfaces():
    big, small = sphere(), sphere(0.7).translated([0, 0, 0.9])
    m = polyprims.mesh(CSG("difference", [big, small]), bounds=((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)), resolution=48)
    seen = np.zeros((len(m.vertices), 2), bool)
    for k in range(2):
        seen[np.unique(m.faces[m.face_source == k]), k] = True
    p = m.vertices[seen.all(axis=1)]
    # On the unit sphere and on the sphere of radius 0.7 about (0, 0, 0.9), to rounding.
    exact = (np.abs(np.linalg.norm(p, axis=1) - 1.0) < 1e-12) & (
        np.abs(np.linalg.norm(p - [0, 0, 0.9], axis=1) - 0.7) < 1e-12
    )
    assert len(p) > 50 and exact.sum() == m.stats["crease_vertices_snapped"] >= 0.9 * len(p)
    # No triangle turned over: every face still faces out of the solid.
    tri = m.vertices[m.faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = tri.mean(axis=1)
    k_big = int(np.argmin([abs(np.linalg.norm(centre[m.face_source == k], axis=1).mean() - 1.0) for k in range(2)]))
    on_big = m.face_source == k_big
    outward = np.where(on_big[:, None], centre, [0, 0, 0.9] - centre)
    assert (np.einsum("ij,ij->i", fn, outward) > 0).all()
    assert m.to_manifold().status().name == "NoError" and m.is_closed()


def test_csg_crease_corners_agree_with_the_generic_computation():
    """Check that the CSG layer's crease corners agree with those recomputed from the mesh alone.

    The same corner normals, except that a box edge keeps each cut face's own plane normal instead of their
    average.
    """
    torus = Poly(presets.get("torus").polynomial, "quartic")
    shape = CSG("union", [torus, sphere(0.5).translated([1, 0, 0])])
    m = polyprims.mesh(shape, bounds=((-1.6, -0.25, -1.6), (1.6, 1.6, 0.3)), resolution=64)
    assert m.crease_corner_index is not None and len(m.crease_corner_index) > 100
    generic = dataclasses.replace(m, crease_corner_index=None, crease_corner_normals=None)
    ours, theirs = m.corner_normals(), generic.corner_normals()
    differ = np.linalg.norm(ours - theirs, axis=2) > 1e-9
    cut = m.face_source == -1
    assert not differ[~cut].any()  # surfaces: the same exact gradients
    box = np.array(m.stats["bounds"])  # cut faces: only corners on box edges differ
    at = m.vertices[m.faces[cut][differ[cut]]]
    assert len(at) and (np.isclose(at[:, None, :], box[None]).sum(axis=(1, 2)) >= 2).all()
    tri = m.vertices[m.faces[cut]]
    plane = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    plane /= np.linalg.norm(plane, axis=1, keepdims=True)
    np.testing.assert_allclose(ours[cut], np.repeat(plane[:, None], 3, axis=1), atol=1e-9)


def _source_boundary_edges(m):
    """Sorted keys of the undirected edges whose two faces have different sources (brute force)."""
    halves = np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]])
    src = np.tile(m.face_source, 3)
    keys = np.sort(halves, axis=1) @ np.array([len(m.vertices), 1])
    order = np.argsort(keys, kind="stable")
    k, s = keys[order], src[order]
    assert np.all(k[0::2] == k[1::2])  # closed: two faces an edge
    return np.unique(k[0::2][s[0::2] != s[1::2]])


def test_csg_crease_edges_are_the_edges_between_sources():
    torus = Poly(presets.get("torus").polynomial, "quartic")
    cut = ((-1.6, -0.25, -1.6), (1.6, 1.6, 0.3))  # the bounds cut the union: cut faces meet both surfaces
    for shape, bounds in (
        (CSG("difference", [sphere(), torus.rotated([90, 0, 0])]), ((-1.2,) * 3, (1.2,) * 3)),
        (CSG("union", [torus, sphere(0.5).translated([1, 0, 0])]), cut),
        (CSG("intersection", [sphere(), sphere().translated([0.8, 0, 0])]), ((-2,) * 3, (2,) * 3)),
    ):
        m = polyprims.mesh(shape, bounds=bounds, resolution=48)
        h = m.crease_edge_index
        f, k = h // 3, h % 3
        ends = np.sort(np.stack([m.faces[f, k], m.faces[f, (k + 1) % 3]], axis=1), axis=1)
        found = np.unique(ends @ np.array([len(m.vertices), 1]))
        expected = _source_boundary_edges(m)
        assert len(expected) > 30 and np.array_equal(found, expected)


def test_obj_files_keep_the_sharp_crease_corners(tmp_path):
    m = polyprims.mesh(
        CSG("difference", [sphere(), sphere(0.7).translated([0, 0, 0.9])]),
        bounds=((-1.2,) * 3, (1.2,) * 3),
        resolution=32,
    )
    path = tmp_path / "crease.obj"
    m.write(path)
    lines = path.read_text().splitlines()
    v = np.array([ln.split()[1:] for ln in lines if ln.startswith("v ")], float)
    vn = np.array([ln.split()[1:] for ln in lines if ln.startswith("vn ")], float)
    refs = np.array([[c.split("//") for c in ln.split()[1:]] for ln in lines if ln.startswith("f ")], int) - 1
    np.testing.assert_array_equal(v, m.vertices)
    np.testing.assert_array_equal(refs[:, :, 0], m.faces)
    assert len(vn) == len(m.vertices) + len(m.crease_corners()[0]) > len(m.vertices)
    np.testing.assert_array_equal(vn[refs[:, :, 1]], m.corner_normals())
