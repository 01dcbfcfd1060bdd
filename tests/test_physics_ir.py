"""IR sensors: the response table at known distances, and the ray caster against Bullet."""

import math

import numpy as np
import pybullet as p
import pytest

from physics import HexArena, World
from physics.arena import WALL_HEIGHT, WALL_THICKNESS
from physics.ir import ir_distances, ir_distances_numpy, sensor_rays
from physics.robot import BODY_HEIGHT, BODY_RADIUS, IR_HEIGHT, IR_POSES, IR_RANGE, ir_raw

DS3 = IR_POSES[3]  # ds3 sticks out 3.4 mm beyond the body, so it can measure 0 m
DS3_REACH = math.hypot(DS3[0], DS3[1])
TABLE_POINTS = [(0.0045, 3967), (0.018, 2645), (0.0405, 653), (0.1035, 60), (0.252, 11)]


@pytest.mark.parametrize(("gap", "raw"), [*TABLE_POINTS, (0.02025, (2645 + 1945) / 2), (0.6, 7)])
def test_ir_reads_table_at_known_distance_from_a_wall(gap, raw):
    arena = HexArena(1.0)
    normal = arena.wall_normals[0]
    # turned so that ds3 sits on the wall's normal and looks straight at the wall
    heading = math.atan2(normal[1], normal[0]) - DS3[2]
    centre = normal * (arena.apothem - gap - DS3_REACH)
    with World(arena) as world:
        world.add_robot(float(centre[0]), float(centre[1]), heading)
        assert world.read_ir()[0, 3] == pytest.approx(raw, abs=0.01)


@pytest.mark.parametrize(("gap", "raw"), TABLE_POINTS)
def test_ir_reads_table_at_known_distance_from_a_robot(gap, raw):
    with World(HexArena(1.5)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        origin = np.array(DS3[:2])
        along = np.array([math.cos(DS3[2]), math.sin(DS3[2])])
        other = origin + along * (gap + BODY_RADIUS)
        world.add_robot(float(other[0]), float(other[1]), 2.0)
        assert world.read_ir()[0, 3] == pytest.approx(raw, abs=0.01)


def test_ir_noise_is_drawn_from_the_run_generator():
    def reading(seed):
        with World(HexArena(1.0), rng=np.random.default_rng(seed), ir_noise=True) as world:
            world.add_robot(0.0, 0.7, math.pi / 2)
            return world.read_ir()

    assert np.array_equal(reading(1), reading(1))
    assert not np.array_equal(reading(1), reading(2))


def _random_scene(seed, n=14, radius=0.75):
    world = World(HexArena(radius), rng=np.random.default_rng(seed))
    world.place_random(n, ["1", "2", "3", "4"] * 3)
    return world


def _mesh_box(client, length):
    hx, hy, hz = WALL_THICKNESS / 2, length / 2, WALL_HEIGHT / 2
    verts = [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [i for a, b, cc, d in faces for i in (a, b, cc, a, cc, d)]
    return p.createCollisionShape(
        p.GEOM_MESH, vertices=verts, indices=tris, flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
        physicsClientId=client,
    )  # fmt: skip


def _prism_scene(world, sides=2048):
    """A second client with the world's walls and robots as static triangle meshes
    (robots: prisms of 2048 sides). Bullet's ray-triangle test is exact; its convex
    cast on the world's boxes and cylinders is not."""
    c = p.connect(p.DIRECT)
    for centre, yaw, length in world.arena.wall_segments():
        shape = _mesh_box(c, length)
        quat = p.getQuaternionFromEuler([0, 0, yaw])
        p.createMultiBody(0, shape, -1, [centre[0], centre[1], 0.05], quat, physicsClientId=c)
    a = np.arange(sides) * 2 * np.pi / sides
    ring = np.stack([BODY_RADIUS * np.cos(a), BODY_RADIUS * np.sin(a)], axis=1)
    verts = [[x, y, z] for x, y in ring for z in (0.0, BODY_HEIGHT)]
    tris = []
    for k in range(sides):
        i, j = 2 * k, 2 * ((k + 1) % sides)
        tris += [i, j, i + 1, j, j + 1, i + 1]
    shape = p.createCollisionShape(
        p.GEOM_MESH, vertices=verts, indices=tris, flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
        physicsClientId=c,
    )  # fmt: skip
    bodies = [
        p.createMultiBody(0, shape, -1, [x, y, 0.0], physicsClientId=c)
        for x, y, _ in world.robot_poses()
    ]
    return c, bodies


def _bullet_distances(client, bodies, poses):
    origins, dirs = sensor_rays(poses)
    out = np.full((len(poses), 9), np.inf)
    for r, body in enumerate(bodies):
        start = np.concatenate([origins[r], np.full((9, 1), IR_HEIGHT)], axis=1)
        end = start.copy()
        end[:, :2] += dirs[r] * IR_RANGE
        p.setCollisionFilterGroupMask(body, -1, 4, -1, physicsClientId=client)
        hits = p.rayTestBatch(start.tolist(), end.tolist(), collisionFilterMask=~4,
                              physicsClientId=client)  # fmt: skip
        p.setCollisionFilterGroupMask(body, -1, 2, -1, physicsClientId=client)
        for k, h in enumerate(hits):
            if h[0] >= 0:
                out[r, k] = h[2] * IR_RANGE
    return out


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_vectorised_ir_equals_ray_test_batch_on_random_scenes(seed):
    with _random_scene(seed) as world:
        poses = world.robot_poses()
        mine = ir_distances(poses, world.arena)
        assert np.array_equal(np.isinf(mine), np.isinf(ir_distances_numpy(poses, world.arena)))
        fin = np.isfinite(mine)
        assert np.allclose(mine[fin], ir_distances_numpy(poses, world.arena)[fin], atol=1e-12)
        client, bodies = _prism_scene(world)
        try:
            ref = _bullet_distances(client, bodies, poses)
        finally:
            p.disconnect(physicsClientId=client)
        assert fin.sum() > 20  # the scene has hits
        assert np.array_equal(np.isinf(mine), np.isinf(ref))
        assert np.abs(mine[fin] - ref[fin]).max() < 1e-6


@pytest.mark.parametrize("seed", [4, 5])
def test_ir_against_the_world_bodies(seed):
    """Against the world's own bodies: within Bullet's convex ray-cast tolerance (its GJK
    cast on boxes and cylinders is off by up to millimetres, most on grazing rays)."""
    with _random_scene(seed) as world:
        mine = world.ir_distances()
        ref = world.ir_distances_bullet()
        fin = np.isfinite(mine) & np.isfinite(ref)
        assert (np.isfinite(mine) != np.isfinite(ref)).mean() < 0.02
        origins, dirs = sensor_rays(world.robot_poses())
        hit = origins + dirs * np.where(fin, mine, 0.0)[..., None]
        on_wall = fin & (world.arena.depth_outside(hit.reshape(-1, 2)).reshape(mine.shape) > -1e-9)
        assert on_wall.sum() > 5
        assert np.median(np.abs(mine[on_wall] - ref[on_wall])) < 1e-6  # most wall hits exact
        assert np.abs(mine[fin] - ref[fin]).max() < 1.5e-2  # grazing rays are the worst


def test_ir_raw_interpolates_and_saturates():
    assert ir_raw(np.array([0.0, 0.4455, 1.0, np.inf])).tolist() == [3983, 7, 7, 7]


def test_ir_raw_is_numpys_interp_of_the_table():
    from physics.robot import IR_TABLE

    rng = np.random.default_rng(5)
    for n in (1, 9, 36, 900):  # fewer and more values than table rows (NumPy's two slope paths)
        d = np.where(rng.random(n) < 0.2, np.inf, rng.uniform(-0.01, 0.5, n)).reshape(-1, 1)
        want = np.interp(np.minimum(d, 1e3), IR_TABLE[:, 0], IR_TABLE[:, 1])
        assert ir_raw(d).tobytes() == want.tobytes() and ir_raw(d).shape == d.shape


def _plain_ray_distances(poses, arena):
    """The ray caster's arithmetic in plain Python, every robot against every other (no cull)."""
    import math

    out = np.full((len(poses), len(IR_POSES)), np.inf)
    xs = poses.tolist()
    r2 = BODY_RADIUS * BODY_RADIUS
    for i, (x, y, h) in enumerate(xs):
        c, s = math.cos(h), math.sin(h)
        for k, (sx, sy, sh) in enumerate(IR_POSES.tolist()):
            ox = x + c * sx - s * sy
            oy = y + s * sx + c * sy
            sc, ss = math.cos(sh), math.sin(sh)
            dx, dy = c * sc - s * ss, s * sc + c * ss
            best, outside = np.inf, False
            for nx, ny in arena.wall_normals.tolist():
                on, dn = ox * nx + oy * ny, dx * nx + dy * ny
                outside |= on > arena.apothem
                if dn > 1e-12:
                    best = min(best, (arena.apothem - on) / dn)
            if outside:
                best = 0.0
            for j, (px, py, _) in enumerate(xs):
                if j == i:
                    continue
                fx, fy = ox - px, oy - py
                b, cc = fx * dx + fy * dy, fx * fx + fy * fy - r2
                if cc <= 0.0:
                    t = 0.0
                else:
                    disc = b * b - cc
                    if disc < 0.0:
                        continue
                    t = -b - math.sqrt(disc)
                    if t < 0.0:
                        continue
                best = min(best, t)
            out[i, k] = best if best <= IR_RANGE else np.inf
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_equals_its_arithmetic_without_culling(seed):
    """The kernel's grid and cull drop only robots no ray can reach: exactly the same distances."""
    from physics.arena import HexArena

    rng = np.random.default_rng(seed)
    arena = HexArena(1.0)
    hits = 0
    for spread in (0.3, 0.7, 0.95):
        n = 60
        xy = rng.uniform(-spread, spread, (n, 2))
        xy = xy[arena.depth_outside(xy) < -BODY_RADIUS][:40]
        # pairs of robots near the cull radius and near touching
        extra = xy[:5] + np.array([0.57, 0.0])
        touching = xy[5:10] + np.array([0.0, 2 * BODY_RADIUS + 1e-4])
        xy = np.concatenate([xy, extra, touching])
        poses = np.column_stack([xy, rng.uniform(-np.pi, np.pi, len(xy))])
        got = ir_distances(poses, arena)
        assert got.tobytes() == _plain_ray_distances(poses, arena).tobytes()
        hits += int(np.isfinite(got).sum())
    assert hits > 100


@pytest.mark.parametrize("sensor", [3, 4])
def test_a_robot_hit_at_the_end_of_a_ray_is_seen(sensor):
    """Sensors 3 and 4 look out almost radially: a robot hit head-on at the ray's
    end has its centre at the cull radius. It must be seen, as without culling."""
    import math

    from physics.arena import HexArena
    from physics.ir import CULL_RADIUS

    arena = HexArena(3.0)
    sx, sy, sh = IR_POSES[sensor].tolist()
    for t in (IR_RANGE - 1e-9, IR_RANGE - 1e-6):
        centre = np.array([sx, sy]) + (t + BODY_RADIUS) * np.array([math.cos(sh), math.sin(sh)])
        poses = np.array([[0.0, 0.0, 0.0], [*centre, 1.0]])
        assert abs(np.hypot(*centre) - CULL_RADIUS) < 1e-4  # right at the cull radius
        got = ir_distances(poses, arena)
        assert got.tobytes() == _plain_ray_distances(poses, arena).tobytes()
        assert abs(got[0, sensor] - t) < 1e-9
