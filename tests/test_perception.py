"""Issue 4, perception: Kinect noise, depth -> cloud, the OctoMap and its quality against the true geometry."""
from pathlib import Path

import numpy as np
import pytest

from twin.perception import (OccupancyMap, depth_image_to_cloud_W, depth_to_points_C, disparity_step_depth,
                             kinect_axial_sigma, kinect_depth_noise, kinect_disparity_quantise, map_quality,
                             points_to_world, voxel_downsample, voxelise_triangles)

ROOT = Path(__file__).resolve().parents[1]
RES = 0.1


# -- noise ----------------------------------------------------------------------------------------------------
def test_quantisation_step_at_2m_is_z_squared_step_over_f_b():
    z = np.linspace(1.95, 2.05, 20001)
    levels = np.unique(kinect_disparity_quantise(z))
    expected = 2.0**2 * (1 / 8) / (580.0 * 0.075)
    assert np.median(np.diff(levels)) == pytest.approx(expected, rel=0.02)
    assert disparity_step_depth(2.0) == pytest.approx(expected)
    error = np.abs(kinect_disparity_quantise(z) - z)
    assert np.all(error <= disparity_step_depth(z) / 2 * 1.02)  # rounding to the nearest level, not truncation


def test_noise_std_at_3m_is_nguyen_sigma():
    rng = np.random.default_rng(0)
    depth = np.full((300, 300), 3.0)
    noisy = kinect_depth_noise(depth, rng)
    assert kinect_axial_sigma(3.0) == pytest.approx(0.0012 + 0.0019 * 2.6**2)
    assert np.std(noisy) == pytest.approx(kinect_axial_sigma(3.0), rel=0.15)
    assert abs(np.mean(noisy) - 3.0) < 0.005
    assert len(np.unique(noisy)) < 30  # quantised to disparity levels ~2.6 cm apart


def test_noise_grows_with_incidence_angle():
    assert kinect_axial_sigma(2.0, np.radians(60)) > kinect_axial_sigma(2.0, np.radians(20)) > kinect_axial_sigma(2.0)


def test_invalid_pixels_pass_through_noise_and_seed_repeats():
    depth = np.full((4, 5), 2.03, np.float32)  # not a quantisation level
    depth[0, 0], depth[1, 1], depth[2, 2] = np.inf, 0.0, np.nan
    a = kinect_depth_noise(depth, np.random.default_rng(3))
    b = kinect_depth_noise(depth, np.random.default_rng(3))
    assert a.dtype == np.float32 and np.array_equal(a, b, equal_nan=True)
    assert a[0, 0] == np.inf and a[1, 1] == 0.0 and np.isnan(a[2, 2])
    valid = np.isfinite(depth) & (depth > 0)
    assert np.mean(a[valid] != depth[valid]) > 0.9  # valid pixels did change
    clipped = kinect_depth_noise(np.array([[0.3, 6.0, 2.0]]), np.random.default_rng(0), range_m=(0.5, 5.0))
    assert clipped[0, 0] == 0.0 and clipped[0, 1] == np.inf and 1.95 < clipped[0, 2] < 2.05


# -- cloud ----------------------------------------------------------------------------------------------------
def test_fronto_parallel_plane_back_projects_to_its_depth():
    h, w, f, d = 480, 640, 531.0, 2.5
    depth = np.full((h, w), d)
    depth[0, :] = np.inf  # nothing hit
    depth[1, :] = 0.0  # too close
    p_C = depth_to_points_C(depth, f, f, w / 2 - 0.5, h / 2 - 0.5)
    assert p_C.shape == ((h - 2) * w, 3) and np.allclose(p_C[:, 2], d)
    # pixel (u, v) = (639, 479): x = d (u - cx) / f
    assert p_C[-1, 0] == pytest.approx(d * (639 - 319.5) / f) and p_C[-1, 1] == pytest.approx(d * 239.5 / f)
    assert len(depth_to_points_C(depth, f, f, 319.5, 239.5, stride=4)) == (120 - 1) * 160  # rows 0, 4, ...


def test_points_move_to_world_by_the_camera_pose():
    from twin.pipeline3d import look_at
    X_WC = look_at([1.0, 2.0, 1.0], [1.0, 5.0, 1.0])  # looking along +y
    p_W = points_to_world(np.array([[0.0, 0.0, 3.0], [1.0, 0.0, 3.0]]), X_WC)
    assert np.allclose(p_W[0], [1.0, 5.0, 1.0])
    assert np.allclose(p_W[1], [2.0, 5.0, 1.0])  # camera +x (image right) is world +x when facing +y, z up


def test_cloud_of_every_fourth_pixel_is_the_strided_back_projection():
    from twin.pipeline3d import look_at
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 6.0, (480, 640))
    depth[rng.random(depth.shape) < 0.1] = np.inf
    X_WC = look_at([0.5, -1.0, 1.2], [1.0, 2.0, 1.0])
    expected = points_to_world(depth_to_points_C(depth, 531.0, 531.0, 319.5, 239.5, stride=4), X_WC)
    got = depth_image_to_cloud_W(depth, 531.0, 531.0, 319.5, 239.5, X_WC, voxel=None)
    assert np.allclose(got, expected)
    clipped = depth_image_to_cloud_W(depth, 531.0, 531.0, 319.5, 239.5, X_WC, voxel=None, range_m=(0.5, 5.0))
    z = depth[::4, ::4]
    assert len(clipped) == np.sum((z >= 0.5) & (z <= 5.0))
    noisy = depth_image_to_cloud_W(depth, 531.0, 531.0, 319.5, 239.5, X_WC, voxel=None, rng=rng)
    assert noisy.shape == expected.shape and 0 < np.max(np.linalg.norm(noisy - expected, axis=1)) < 0.5


def test_voxel_downsample_keeps_one_centroid_per_voxel():
    g = (np.mgrid[0:20, 0:20, 0:20].reshape(3, -1).T + 0.5) * 0.01  # 8000 points filling [0, 0.2)^3
    out = voxel_downsample(g, 0.05)
    assert out.shape == (64, 3)
    assert np.allclose(np.sort(np.unique(out[:, 0])), [0.025, 0.075, 0.125, 0.175])


# -- map ------------------------------------------------------------------------------------------------------
def plane_cloud(y=2.05, half=0.99, step=0.02):
    """Points of the square x, z in [-half, half] on the plane y = const (none on a voxel boundary: there
    octomap's ray stepping may graze the neighbour voxel)."""
    s = np.arange(-half, half + 1e-9, step)
    x, z = np.meshgrid(s, s)
    return np.column_stack([x.ravel(), np.full(x.size, y), z.ravel()])


@pytest.fixture(scope="module")
def plane_map():
    m = OccupancyMap(RES, max_range=5.0)
    m.insert_cloud(plane_cloud(), np.array([0.0, 0.0, 0.0]))
    return m


def test_plane_is_occupied_space_before_it_free_behind_it_unknown(plane_map):
    occ = plane_map.occupied_centers()
    assert plane_map.revision == 1 and len(occ) > 300
    assert np.allclose(occ[:, 1], 2.05)
    assert list(plane_map.state(np.array([[0.0, 2.05, 0.0], [0.0, 1.0, 0.0], [0.3, 1.5, 0.2], [0.0, 2.5, 0.0],
                                          [0.0, -1.0, 0.0]]))) == [1, 0, 0, -1, -1]
    free = plane_map.free_centers()
    assert np.all(free[:, 1] < 2.0) and np.all(plane_map.state(free) == 0)


def test_occupied_voxels_from_the_candidates_equal_a_walk_over_every_leaf():
    """`occupied_keys` asks the tree about the voxels ever hit; a walk over every leaf must give the same set,
    whatever pruning, clearing by later beams, points on voxel faces (where float32 keys differ) or beyond range."""
    rng = np.random.default_rng(3)
    m = OccupancyMap(RES, max_range=3.0)
    for i in range(6):
        p = rng.uniform(-2.0, 2.0, (3000, 3))
        p[:500] = np.round(p[:500] / RES) * RES + rng.choice([-1e-9, 0.0, 1e-9], (500, 3))  # on the faces
        p[500:600] *= 2.0  # some beyond 3 m: free space only
        m.insert_cloud(p, rng.uniform(-0.5, 0.5, 3))
        if i == 3:  # beams through earlier hits clear some of them
            m.insert_cloud(rng.uniform(-2.5, 2.5, (3000, 3)) * [1, 1, 0.1] + [0, 0, 2.2], np.zeros(3))
        keys, occupied = m._leaves()
        assert np.array_equal(m.occupied_keys(), keys[occupied])
    assert len(m.occupied_keys()) > 1000 and m.stats()["free_voxels"] > 1000


def test_voxel_centres_are_at_resolution_even_where_octomap_prunes():
    m = OccupancyMap(RES)
    block = np.mgrid[0:4, 0:4, 0:4].reshape(3, -1).T  # an aligned 4x4x4 block of keys: prunes to one leaf
    for _ in range(10):  # up to the clamping threshold, where all children are equal
        m.update_voxels((block + 0.5) * RES, True)
    assert m.tree.getNumLeafNodes() == 1
    c = m.occupied_centers()
    assert c.shape == (64, 3) and np.array_equal(np.sort(m.occupied_keys(), axis=0), np.sort(block, axis=0))
    assert np.all(m.state(c) == 1) and m.stats()["occupied_voxels"] == 64
    free = OccupancyMap(RES)
    free.insert_cloud(plane_cloud(3.05, half=1.49), np.zeros(3))
    f = free.free_centers()
    assert free.tree.getNumLeafNodes() < len(f)  # pruned free space, expanded again
    assert np.allclose(f / RES - 0.5, np.round(f / RES - 0.5))  # centres on the resolution's lattice
    assert len(np.unique(free.free_keys(), axis=0)) == len(f)


def test_bt_file_round_trip_keeps_the_voxels(plane_map, tmp_path):
    values = [leaf.getValue() for leaf in plane_map.tree.begin_leafs()]
    path = plane_map.write(tmp_path / "plane.bt")
    assert path.read_bytes().startswith(b"# Octomap OcTree binary file")
    assert [leaf.getValue() for leaf in plane_map.tree.begin_leafs()] == values  # writing left the map alone
    back = OccupancyMap.read(path)
    assert back.resolution == pytest.approx(RES)
    assert np.array_equal(back.occupied_keys(), plane_map.occupied_keys())
    assert np.array_equal(back.free_keys(), plane_map.free_keys())


def test_surface_points_lie_on_the_true_plane_not_on_the_voxel_face(tmp_path):
    # a wall at y = 2.037 (inside the voxel row [2.0, 2.1)), seen from the origin, with 3 mm of noise
    rng = np.random.default_rng(1)
    cloud = plane_cloud(2.037)
    cloud[:, 1] += rng.normal(0.0, 0.003, len(cloud))
    m = OccupancyMap(RES)
    m.insert_cloud(cloud, np.zeros(3))
    faces = np.column_stack([rng.uniform(-0.9, 0.9, 50), np.full(50, 2.0), rng.uniform(-0.9, 0.9, 50)])
    n_face = np.tile([0.0, -1.0, 0.0], (50, 1))  # the exposed face towards the sensor
    p = m.surface_points(faces, n_face)
    assert np.allclose(p[:, [0, 2]], faces[:, [0, 2]], atol=2e-3)  # moved (nearly) along the face normal
    # the face is 3.7 cm off; the estimate, on each voxel's plane of 25 noisy points, < 3 mm
    assert np.all(np.abs(p[:, 1] - 2.037) < 0.003)
    m.write(tmp_path / "wall.bt")
    back = OccupancyMap.read(tmp_path / "wall.bt")  # the end-point means travel beside the .bt
    assert np.allclose(back.surface_points(faces, n_face), p)
    (tmp_path / "wall.hits.npz").unlink()
    plain = OccupancyMap.read(tmp_path / "wall.bt")
    assert np.allclose(plain.surface_points(faces, n_face), faces)  # without them the faces stay


def test_surface_points_follow_a_tilted_plane_inside_its_voxels():
    # a wall y = 2.03 + 0.5 x (27 deg to the x axis): the plane through a voxel's mean normal to the face is up
    # to 2.5 cm off at the voxel's sides; the voxel's own plane is not
    s = np.arange(-0.495, 0.5, 0.01)
    x, z = np.meshgrid(s, s)
    cloud = np.column_stack([x.ravel(), 2.03 + 0.5 * x.ravel(), z.ravel()])
    m = OccupancyMap(RES)
    m.insert_cloud(cloud, np.zeros(3))
    V, F = m.surface_triangles()
    from twin.placement.visibility import cast_rays, ray_scene
    rng = np.random.default_rng(3)
    d = np.column_stack([rng.uniform(-0.15, 0.15, 200), np.ones(200), rng.uniform(-0.15, 0.15, 200)])
    d /= np.linalg.norm(d, axis=1)[:, None]
    t, tri, ng = cast_rays(ray_scene(V, F), np.zeros((200, 3)), d)
    hit = tri >= 0
    faces, n_face = t[hit, None] * d[hit], ng[hit] / np.linalg.norm(ng[hit], axis=1)[:, None]
    # the staircase's faces stick out beyond the wall where it only clips a voxel's corner
    keep = m.surface_support(faces, n_face)
    assert 0.5 < keep.mean() < 0.95
    faces, n_face = faces[keep], n_face[keep]
    p = m.surface_points(faces, n_face)
    err = np.abs(p[:, 1] - (2.03 + 0.5 * p[:, 0]))
    assert err.max() < 0.004, err.max()
    q, normals, supported = m.surface_samples(faces, n_face, np.zeros(3))
    assert np.allclose(q, p) and supported.all()
    n_true = np.array([0.5, -1.0, 0.0]) / np.sqrt(1.25)
    angle = np.degrees(np.arccos(np.clip(normals @ n_true, -1.0, 1.0)))
    # each voxel's own plane: exact where it shows one (the neighbourhood's staircase gave 2.6 deg median)
    assert np.median(angle) < 0.1 and angle.max() < 4.0


def test_faces_of_a_voxel_an_edge_only_grazes_have_no_support(tmp_path):
    # a box x >= 0.02, y >= 2.03: the voxel column x in [0, 0.1) holds its edge, filled from x = 0.02 on; the
    # part of that voxel's -y face at x < 0.02 is beside the surface (true rays there pass the edge)
    s = np.arange(0.021, 0.6, 0.004)
    x, z = np.meshgrid(s, np.arange(0.0, 0.3, 0.004))
    front = np.column_stack([x.ravel(), np.full(x.size, 2.031), z.ravel()])
    m = OccupancyMap(RES)
    m.insert_cloud(front, np.array([0.3, 0.0, 0.15]))
    z = np.full(5, 0.15)
    probe = np.column_stack([[0.002, 0.006, 0.03, 0.05, 0.095], np.full(5, 2.0), z])
    n_face = np.tile([0.0, -1.0, 0.0], (5, 1))
    assert m.surface_support(probe, n_face).tolist() == [False, False, True, True, True]
    full = np.column_stack([[0.2, 0.25], [2.0, 2.0], [0.15, 0.15]])
    assert m.surface_support(full, n_face[:2]).all()  # a voxel the surface fills
    m.write(tmp_path / "edge.bt")
    back = OccupancyMap.read(tmp_path / "edge.bt")  # the moments travel in the hits file
    assert back.surface_support(probe, n_face).tolist() == [False, False, True, True, True]


def test_normals_at_a_column_edge_are_the_face_s_own():
    # a 0.5 m column x, y in [0.02, 0.52] + [2.03, 2.53], seen from the front (-y) and the side (-x): near its
    # edge, voxel centres within 2.5 voxels mix both faces; each face's own planes do not
    g = np.arange(0.0, 0.3, 0.004)
    a, z = np.meshgrid(np.arange(0.021, 0.52, 0.004), g)
    front = np.column_stack([a.ravel(), np.full(a.size, 2.031), z.ravel()])
    b, z = np.meshgrid(np.arange(2.031, 2.53, 0.004), g)
    side = np.column_stack([np.full(b.size, 0.021), b.ravel(), z.ravel()])
    m = OccupancyMap(RES)
    m.insert_cloud(front, np.array([0.27, 1.0, 0.15]))
    m.insert_cloud(side, np.array([-1.0, 2.28, 0.15]))
    x = np.array([0.03, 0.06, 0.09, 0.13, 0.17])  # on the front face, from the edge inwards
    faces = np.column_stack([x, np.full(5, 2.0), np.full(5, 0.15)])
    n_face = np.tile([0.0, -1.0, 0.0], (5, 1))
    p, n, supported = m.surface_samples(faces, n_face, np.array([0.27, 1.0, 0.15]))
    assert supported.all() and np.allclose(p[:, 1], 2.031, atol=0.003)
    assert np.all(n @ [0.0, -1.0, 0.0] > np.cos(np.radians(3)))
    old = m.surface_normals(p, np.array([0.27, 1.0, 0.15]))
    assert old[0] @ [0.0, -1.0, 0.0] < np.cos(np.radians(10))  # what the neighbourhood gave at the edge


def test_end_points_beyond_the_range_do_not_count_as_hits():
    m = OccupancyMap(RES, max_range=3.0)
    m.insert_cloud(np.array([[0.0, 3.55, 0.05]]), np.zeros(3))  # beyond 3 m: octomap maps free space only
    means, found = m.hit_means(np.array([[0, 35, 0]]))
    assert not found[0] and len(m.occupied_keys()) == 0


def map_of_keys(keys):
    m = OccupancyMap(RES)
    m.update_voxels((np.asarray(keys) + 0.5) * RES, True)
    return m


def test_surface_triangles_leave_out_faces_between_occupied_voxels():
    V, F = map_of_keys([(0, 0, 0)]).surface_triangles()
    assert F.shape == (12, 3) and V.shape == (8, 3)
    V, F = map_of_keys([(0, 0, 0), (1, 0, 0)]).surface_triangles()
    assert F.shape == (20, 3) and V.shape == (12, 3)
    assert np.allclose(V.min(axis=0), [0, 0, 0]) and np.allclose(V.max(axis=0), [0.2, 0.1, 0.1])


def test_surface_triangles_face_outwards_for_a_ray_caster():
    from twin.placement.visibility import cast_rays, ray_scene
    V, F = map_of_keys([(0, 0, 0), (1, 0, 0)]).surface_triangles()
    t, tri, n = cast_rays(ray_scene(V, F), np.array([[1.0, 0.05, 0.05], [0.1, 0.05, 1.0]]),
                          np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    assert np.allclose(t, [0.8, 0.9], atol=1e-5) and np.all(tri >= 0)
    e = V[F[tri, 1]] - V[F[tri, 0]], V[F[tri, 2]] - V[F[tri, 0]]
    outward = np.cross(*e)  # counter-clockwise seen from outside
    assert outward[0, 0] > 0 and outward[1, 2] > 0


def test_normals_of_a_plane_map_face_the_viewpoint():
    m = OccupancyMap(RES)
    s = np.arange(-1.0, 1.0, 0.02)
    x, z = np.meshgrid(s, s)
    n_true = np.array([1.0, -2.0, 0.0]) / np.sqrt(5)  # a tilted wall y = 2 + x / 2
    p = np.column_stack([x.ravel(), 2.0 + x.ravel() / 2, z.ravel()])
    m.insert_cloud(p, np.array([0.0, 0.0, 0.0]))
    q = np.array([[0.0, 2.0, 0.0], [0.4, 2.2, 0.3], [-0.4, 1.8, -0.3]])
    n_front = m.surface_normals(q, [0.0, 0.0, 0.0])
    n_back = m.surface_normals(q, [0.0, 5.0, 0.0])
    assert np.allclose(np.linalg.norm(n_front, axis=1), 1.0)
    assert np.all(n_front @ n_true > np.cos(np.radians(10)))
    assert np.allclose(n_back, -n_front)
    lone = map_of_keys([(0, 0, 0)]).surface_normals(np.array([[0.05, 0.05, 0.05]]), [0.05, 2.0, 0.3])
    assert np.allclose(lone, [[0.0, 1.0, 0.0]])  # too few neighbours: the face towards the viewpoint


# -- quality --------------------------------------------------------------------------------------------------
def square_triangles(z=0.05):
    """The square [0.01, 0.99]^2 at height z: 10 x 10 voxels of 0.1 m (edges off the voxel boundaries)."""
    V = np.array([[0.01, 0.01, z], [0.99, 0.01, z], [0.99, 0.99, z], [0.01, 0.99, z]])
    return V, np.array([[0, 1, 2], [0, 2, 3]])


def test_voxelised_square_covers_its_voxels_exactly():
    k = voxelise_triangles(*square_triangles(), RES)
    assert len(k) == 100 and np.all(k[:, 2] == 0) and k[:, :2].min() == 0 and k[:, :2].max() == 9


def test_quality_of_a_perfect_and_of_a_misplaced_map():
    keys = [(i, j, 0) for i in range(10) for j in range(10)]
    m = map_of_keys(keys)
    V, F = square_triangles()
    q = map_quality(m, V, F, tolerance_voxels=0)
    assert q["precision"] == 1.0 and q["recall"] == 1.0 and q["map_occupied"] == q["true_observed"] == 100
    far = map_quality(m, V + [0.0, 0.0, 0.35], F)  # truth 4 voxels above the map: unobserved, map all wrong
    assert far["true_observed"] == 0 and far["precision"] == 0.0
    partial = map_of_keys(keys[:50])  # columns i < 5 occupied, i >= 5 seen as free
    partial.update_voxels((np.asarray(keys[50:]) + 0.5) * RES, False)
    q = map_quality(partial, V, F)  # i = 5 is within one voxel of an occupied one
    assert q["true_observed"] == 100 and q["precision"] == 1.0 and q["recall"] == pytest.approx(0.6)
    half = map_quality(m, V, F, box=[0.0, 0.0, -1.0, 0.5, 1.0, 1.0])
    assert half["map_occupied"] == half["true_observed"] == 50


# -- acceptance: the map of the museum from Drake renders ------------------------------------------------------
MUSEUM_VIEWS = [  # (camera position, target) around the 8 x 6 x 3.5 m room, clear of the robots at y = -2.3
    ((0.5, -1.0, 1.3), (0.5, 3.0, 1.4)), ((-2.0, -0.5, 1.5), (-2.5, 1.5, 1.0)),
    ((2.5, -0.5, 1.5), (4.0, 1.5, 1.0)), ((-2.5, 0.0, 1.6), (-4.0, 1.5, 1.2)),
    ((0.5, 0.0, 2.2), (0.5, 1.2, 0.2)), ((2.0, 1.0, 1.4), (4.0, 2.8, 1.5)),
    ((-1.0, 1.5, 1.2), (-4.0, 3.0, 1.0)), ((1.5, -1.5, 2.5), (-1.0, 1.0, 0.0)),
]


@pytest.mark.slow
def test_map_of_the_museum_from_noisy_kinect_renders_is_precise_and_complete():
    from twin.pipeline3d import DrakeDepthRenderer, build_problem3d, look_at
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / "museum.yaml"), seed=0)
    camera = problem.types[0].camera  # the Kinect: 640 x 480, f = 531 px, 0.5-5 m
    render = DrakeDepthRenderer(problem.twin, problem.checker.query)
    rng = np.random.default_rng(0)
    m = OccupancyMap(RES, max_range=camera.range[1])
    for p_WC, target_W in MUSEUM_VIEWS:
        X_WC = look_at(p_WC, target_W)
        depth, fx, fy, cx, cy = render(camera, X_WC)  # perfect depth, range 2 cm - 5 m
        p_WP = depth_image_to_cloud_W(depth, fx, fy, cx, cy, X_WC, rng=rng, range_m=camera.range)  # + Kinect noise
        m.insert_cloud(p_WP, X_WC[:3, 3])
    q = map_quality(m, problem.V, problem.F)
    print("museum map:", q, m.stats())
    assert q["map_occupied"] > 5000 and q["true_observed"] > 5000
    assert q["precision"] >= 0.9 and q["recall"] >= 0.8, q
    V, F = m.surface_triangles()
    assert len(F) > 2 * q["map_occupied"]  # each voxel shows at least one face


# -- laser scanner --------------------------------------------------------------------------------------------
def test_planar_scan_sees_a_wall_at_its_range_within_its_field_of_view_only():
    from twin.perception import planar_scan_W
    from twin.placement.visibility import ray_scene
    # a wall x = 2 (y in [-5, 5], z in [0, 1]) and nothing else; the scanner at 0.15 m faces +x
    V = np.array([[2.0, -5.0, 0.0], [2.0, 5.0, 0.0], [2.0, 5.0, 1.0], [2.0, -5.0, 1.0]])
    scene = ray_scene(V, np.array([[0, 1, 2], [0, 2, 3]]))
    p = planar_scan_W(scene, np.array([0.0, 0.0, 0.15]), 0.0)
    assert np.allclose(p[:, 0], 2.0) and np.allclose(p[:, 2], 0.15)
    # 4 m of range: beams up to acos(2 / 4) = 60° off the wall's normal, one per degree
    assert np.max(np.abs(np.degrees(np.arctan2(p[:, 1], p[:, 0])))) == pytest.approx(60.0, abs=1.0)
    assert len(p) == 121
    behind = planar_scan_W(scene, np.array([0.0, 0.0, 0.15]), np.pi, fov_deg=180.0)  # facing away: only ±90°
    assert len(behind) == 0
    noisy = planar_scan_W(scene, np.array([0.0, 0.0, 0.15]), 0.0, rng=np.random.default_rng(0))
    assert 0.005 < np.std(noisy[:, 0] - 2.0) < 0.04 and len(noisy) == len(p)
