"""Gazebo worlds as scenes (scene/sdf.py, solids.py): poses composed as Gazebo composes them, the world's
<state> winning, unsupported models refused or skipped, and the shapes landing in pybullet (rays) and in the
prior map where the file puts them."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.errors import BadInput
from gridnav_bullet.scene import load_scene
from gridnav_bullet.scene.sdf import parse_sdf
from gridnav_bullet.sim.world import World
from gridnav_bullet.solids import Solid, rasterize_solids

GROUND = """
  <model name='ground_plane'><static>1</static><link name='link'><collision name='collision'>
    <geometry><plane><normal>0 0 1</normal><size>100 100</size></plane></geometry>
  </collision></link></model>"""

# A box whose model, link and collision poses each turn and shift it: model at (2, 1) turned 0.5 rad,
# link 1 m along the model's x turned 0.3, collision 0.25 m up turned 0.2: centre (2 + cos 0.5, 1 + sin 0.5,
# 0.25), yaw 1.0. A post whose own pose the <state> overrides: state pose (-3, -1) turned pi/2, the
# collision 1 m along the model's y: centre (-4, -1). A ball at (0, -3, 0.3). A slab rolled 90 degrees
# about x: its y axis stands up, so its footprint is 1.0 (x) by 0.6 (its z) and it is 0.4 tall.
BOX_XY = (2.0 + math.cos(0.5), 1.0 + math.sin(0.5))
POST_XY = (-4.0, -1.0)
BALL_XY = (0.0, -3.0)
SLAB_XY = (4.0, -3.0)

WORLD = f"""<?xml version="1.0"?>
<sdf version='1.6'><world name='default'>
  <light name='sun' type='directional'><pose>0 0 10 0 0 0</pose></light>
  {GROUND}
  <model name='crate'><static>1</static><pose frame=''>2 1 0 0 0 0.5</pose>
    <link name='link'><pose>1 0 0 0 0 0.3</pose>
      <collision name='collision'><pose>0 0 0.25 0 0 0.2</pose>
        <geometry><box><size>1.0 0.4 0.5</size></box></geometry></collision>
      <visual name='visual'><geometry><box><size>1.0 0.4 0.5</size></box></geometry></visual>
    </link></model>
  <model name='post'><static>true</static><pose>10 10 0 0 0 0</pose>
    <link name='link'><collision name='collision'><pose>0 1 0.5 0 0 0</pose>
      <geometry><cylinder><radius>0.2</radius><length>1</length></cylinder></geometry></collision></link></model>
  <model name='ball'><static>1</static><pose>0 -3 0.3 0 0 0</pose>
    <link name='link'><collision name='collision'>
      <geometry><sphere><radius>0.3</radius></sphere></geometry></collision></link></model>
  <model name='slab'><static>1</static><pose>4 -3 0.3 1.5707963267948966 0 0</pose>
    <link name='link'><collision name='collision'>
      <geometry><box><size>1.0 0.4 0.6</size></box></geometry></collision></link></model>
  {{extra}}
  <state world_name='default'>
    <model name='post'><pose frame=''>-3 -1 0 0 0 1.5707963267948966</pose><scale>1 1 1</scale>
      <link name='link'><velocity>0 0 0 0 0 0</velocity></link></model>
    <model name='crate'><pose frame=''>2 1 0 0 0 0.5</pose><scale>1 1 1</scale></model>
  </state>
</world></sdf>
"""

MESH = """<model name='statue'><static>1</static><link name='link'><collision name='collision'>
    <geometry><mesh><uri>model://statue/meshes/statue.dae</uri></mesh></geometry></collision></link></model>"""


def world_text(extra: str = "") -> str:
    return WORLD.replace("{extra}", extra)


def by_model(solids: tuple[Solid, ...]) -> dict[str, Solid]:
    return {s.name.split("::")[0]: s for s in solids}


def test_poses_compose_model_link_collision_and_the_state_wins():
    w = parse_sdf(world_text(), "t.world")
    assert w.models == ("crate", "post", "ball", "slab")  # the ground plane is the floor: not built
    s = by_model(w.solids)
    box = s["crate"]
    assert box.kind == "box"
    assert box.centre == pytest.approx((*BOX_XY, 0.25))
    assert box.yaw == pytest.approx(1.0)
    assert box.half == pytest.approx((0.5, 0.2, 0.25))
    post = s["post"]  # its own pose says (10, 11); the <state> puts it at (-4, -1)
    assert post.kind == "cylinder" and post.centre == pytest.approx((*POST_XY, 0.5))
    assert post.radius == pytest.approx(0.2) and post.half[2] == pytest.approx(0.5)
    assert s["ball"].kind == "sphere" and s["ball"].centre == pytest.approx((*BALL_XY, 0.3))
    slab = s["slab"]  # rolled 90 degrees about x: upright, footprint 1.0 x 0.6, 0.4 tall
    assert slab.kind == "box"
    footprint = sorted(slab.half[:2])
    assert footprint == pytest.approx([0.3, 0.5]) and slab.half[2] == pytest.approx(0.2)
    assert slab.bounds() == pytest.approx((3.5, -3.3, 4.5, -2.7))


def test_a_link_state_pose_is_the_links_world_pose():
    text = world_text().replace(
        "<link name='link'><velocity>0 0 0 0 0 0</velocity></link>",
        "<link name='link'><pose frame=''>7 8 0 0 0 0</pose></link>",
    )
    post = by_model(parse_sdf(text, "t.world").solids)["post"]
    assert post.centre == pytest.approx((7.0, 9.0, 0.5))  # the link at (7, 8), the collision 1 m along y


def test_state_deletions_and_insertions_apply():
    inserted = """<model name='late'><static>1</static><pose>5 5 0.5 0 0 0</pose><link name='link'>
      <collision name='c'><geometry><box><size>1 1 1</size></box></geometry></collision></link></model>"""
    text = world_text().replace(
        "</state>", f"<deletions><name>ball</name></deletions><insertions>{inserted}</insertions></state>"
    )
    w = parse_sdf(text, "t.world")
    assert "ball" not in w.models and "late" in w.models
    assert by_model(w.solids)["late"].centre == pytest.approx((5.0, 5.0, 0.5))


def test_a_mesh_model_is_refused_naming_the_file_and_the_model():
    with pytest.raises(BadInput) as err:
        parse_sdf(world_text(MESH), "worlds/t.world")
    assert err.value.source == "worlds/t.world"
    assert "statue" in err.value.field
    assert "mesh" in err.value.message and "sdf_skip_unsupported" in err.value.message


def test_a_mesh_model_is_skipped_and_listed_with_the_flag():
    w = parse_sdf(world_text(MESH), "t.world", skip_unsupported=True)
    assert [m.name for m in w.skipped] == ["statue"]
    assert "mesh" in w.skipped[0].reason
    assert "statue" not in w.models and len(w.solids) == 4


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        ("<include><uri>model://table</uri></include>", "include"),
        (
            "<model name='cart'><static>0</static><link name='l'><collision name='c'><geometry>"
            "<box><size>1 1 1</size></box></geometry></collision></link></model>",
            "not static",
        ),
        (
            "<model name='leaning'><static>1</static><pose>0 0 0.5 0.3 0 0</pose><link name='l'>"
            "<collision name='c'><geometry><cylinder><radius>0.1</radius><length>1</length></cylinder>"
            "</geometry></collision></link></model>",
            "leans",
        ),
    ],
)
def test_other_unsupported_models_are_refused(extra, words):
    with pytest.raises(BadInput, match=words):
        parse_sdf(world_text(extra), "t.world")


def test_doctype_and_entities_are_refused():
    bomb = (
        '<?xml version="1.0"?><!DOCTYPE sdf [<!ENTITY a "aaaa">]><sdf version="1.6"><world name="w"/></sdf>'
    )
    with pytest.raises(BadInput, match="DOCTYPE"):
        parse_sdf(bomb, "t.world")


def write_scene(folder: Path, world_name: str, extra: str = "", flags: str = "") -> Path:
    scene = folder / "scene.yaml"
    scene.write_text(
        "name: sdfscene\n"
        f"world: {{sdf: {world_name}{flags}}}\n"
        "start: [0.0, 0.0, 0.0]\n"
        "goal: [-1.0, 2.0]\n"
        "stack: baseline\n"
        "localizer: {type: truth}\n",
        encoding="utf-8",
    )
    return scene


@pytest.mark.parametrize("gz", [False, True])
def test_plain_and_gzipped_worlds_load_the_same(tmp_path, gz):
    name = "t.world.gz" if gz else "t.world"
    data = world_text().encode()
    (tmp_path / name).write_bytes(gzip.compress(data) if gz else data)
    scene = load_scene(write_scene(tmp_path, name))
    assert scene.world_solids() == parse_sdf(data, "x").solids


def test_the_prior_map_holds_each_footprint_where_the_file_puts_it(tmp_path):
    (tmp_path / "t.world").write_text(world_text(), encoding="utf-8")
    scene = load_scene(write_scene(tmp_path, "t.world"))
    prior = scene.prior_map()
    occ = prior.occupied(0.5)
    res = prior.resolution

    def at(x: float, y: float) -> bool:
        r, c = prior.world_to_cell(np.array([x, y]))
        return bool(occ[r, c])

    # centres occupied; just beyond each footprint's edge free
    u = np.array([math.cos(1.0), math.sin(1.0)])
    v = np.array([-math.sin(1.0), math.cos(1.0)])
    box = np.array(BOX_XY)
    assert at(*box)
    assert at(*(box + 0.45 * u)) and at(*(box + 0.15 * v))
    assert not at(*(box + (0.5 + 1.5 * res) * u)) and not at(*(box + (0.2 + 1.5 * res) * v))
    for (x, y), r in ((POST_XY, 0.2), (BALL_XY, 0.3)):
        assert at(x, y) and at(x + r - res, y) and at(x, y - r + res)
        assert not at(x + r + 1.5 * res, y) and not at(x, y + r + 1.5 * res)
        diag = (r + 1.5 * res) / math.sqrt(2)  # a disc, not its bounding square
        assert not at(x + diag, y + diag)
    assert at(4.45, -3.25) and not at(4.5 + 1.5 * res, -3.0) and not at(4.0, -2.7 + 1.5 * res)
    # the extent comes from the solids, the start and the goal with a margin
    x0, y0, x1, y1 = scene.bounds()
    assert x0 < POST_XY[0] - 0.2 and x1 > 4.5 and y0 < -3.3 and y1 > 2.0


def test_rasterized_discs_and_turned_boxes_match_an_oracle():
    solids = [
        Solid("cylinder", (1.03, 0.97, 0.5), (0.33, 0.33, 0.5)),
        Solid("box", (2.6, 1.1, 0.3), (0.7, 0.2, 0.3), 0.7),
    ]
    res = 0.05
    prob = rasterize_solids(np.zeros((50, 80), np.float32), res, (0.0, 0.0), solids)
    # oracles: a cell with a sample point (12 x 12 per cell) inside a footprint is occupied; an occupied
    # cell's centre lies within half a cell diagonal of a footprint
    k = 12
    offs = (np.arange(k) + 0.5) / k * res
    rows, cols = prob.shape

    def inside_and_distance(xs: np.ndarray, ys: np.ndarray, s: Solid) -> tuple[np.ndarray, np.ndarray]:
        dx, dy = xs - s.centre[0], ys - s.centre[1]
        if s.kind == "cylinder":
            d = np.hypot(dx, dy) - s.radius
            return d < 0, np.maximum(d, 0.0)
        a = dx * math.cos(s.yaw) + dy * math.sin(s.yaw)
        b = -dx * math.sin(s.yaw) + dy * math.cos(s.yaw)
        ea, eb = np.maximum(np.abs(a) - s.half[0], 0.0), np.maximum(np.abs(b) - s.half[1], 0.0)
        return (np.abs(a) < s.half[0]) & (np.abs(b) < s.half[1]), np.hypot(ea, eb)

    for r in range(rows):
        for c in range(cols):
            xs, ys = c * res + offs[None, :], r * res + offs[:, None]
            sampled = any(inside_and_distance(xs, ys, s)[0].any() for s in solids)
            centre = (np.array([(c + 0.5) * res]), np.array([(r + 0.5) * res]))
            near = min(float(inside_and_distance(*centre, s)[1][0]) for s in solids)
            if sampled:
                assert prob[r, c] == 1.0, (r, c)
            if prob[r, c] == 1.0:
                assert near < res / math.sqrt(2) + 1e-9, (r, c, near)
    assert 0 < prob.sum() < prob.size


def test_rays_hit_each_shape_where_the_file_puts_it():
    solids = parse_sdf(world_text(), "t.world").solids
    with World(solids=solids) as world:
        c = world.client
        u = np.array([math.cos(1.0), math.sin(1.0)])
        v = np.array([-math.sin(1.0), math.cos(1.0)])
        box = np.array(BOX_XY)
        z = 0.3
        rays = [  # (from, to, expected distance to the hit)
            (box + 2.0 * u, box, 1.5),
            (box + 2.0 * v, box, 1.8),
            (np.array(POST_XY) + (0.0, 2.0), np.array(POST_XY), 1.8),
            (np.array(BALL_XY) + (2.0, 0.0), np.array(BALL_XY), 1.7),
            (np.array(SLAB_XY) + (0.0, 2.0), np.array(SLAB_XY), 1.7),
            (np.array(SLAB_XY) + (2.0, 0.0), np.array(SLAB_XY), 1.5),
        ]
        hits = c.rayTestBatch(
            [[*a, z] for a, _, _ in rays], [[*b, z] for _, b, _ in rays], collisionFilterMask=world.ray_mask
        )
        for (a, b, want), hit in zip(rays, hits, strict=True):
            assert hit[0] in world.obstacle_ids
            got = hit[2] * float(np.linalg.norm(b - a))
            assert got == pytest.approx(want, abs=1e-6)
        # a ray above the ball (0.6 m high) and one beside the post miss
        miss = c.rayTestBatch(
            [[*BALL_XY, 0.7], [POST_XY[0] + 0.25, POST_XY[1] + 2.0, z]],
            [[BALL_XY[0] + 2.0, BALL_XY[1], 0.7], [POST_XY[0] + 0.25, POST_XY[1] - 2.0, z]],
            collisionFilterMask=world.ray_mask,
        )
        assert [m[0] for m in miss] == [-1, -1]


def test_many_solids_are_all_built():
    """pybullet caps a multibody's links and a compound's children: every solid must still be there."""
    solids = [Solid("cylinder", (0.15 * i, 0.0, 0.5), (0.05, 0.05, 0.5)) for i in range(300)]
    with World(solids=solids) as world:
        starts = [[0.15 * i, 1.0, 0.3] for i in range(300)]
        ends = [[0.15 * i, -1.0, 0.3] for i in range(300)]
        hits = world.client.rayTestBatch(starts, ends, collisionFilterMask=world.ray_mask)
        assert all(h[0] >= 0 for h in hits)
        assert all(h[3][1] == pytest.approx(0.05, abs=1e-6) for h in hits)


def test_skipped_models_are_listed_in_the_run_metadata(tmp_path):
    from gridnav_bullet.recording import read
    from gridnav_bullet.run.runner import run

    (tmp_path / "t.world").write_text(world_text(MESH), encoding="utf-8")
    with pytest.raises(BadInput, match="statue"):
        load_scene(write_scene(tmp_path, "t.world"))
    scene = load_scene(
        write_scene(tmp_path, "t.world", flags=", sdf_skip_unsupported: true"), ["time_limit=0.2"]
    )
    result = run(scene, log_path=tmp_path / "run.mcap")
    meta = read(result.log_path).metadata
    assert meta["sdf_world"] == "t.world"
    assert meta["sdf_models"] == "4"
    assert '"model": "statue"' in meta["sdf_skipped"] and "mesh" in meta["sdf_skipped"]


def test_a_missing_world_file_names_the_field(tmp_path):
    with pytest.raises(BadInput, match="world.sdf") as err:
        load_scene(write_scene(tmp_path, "nowhere.world"))
    assert "nowhere.world" in str(err.value)
