"""Generated terrain in an env: world origins on their tiles, the height scan on flat and stepped ground,
the terrain curriculum's level moves."""

from __future__ import annotations

import math

import mujoco
import pytest
import torch

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg
from locomimic.managers import EventTermCfg, JointPositionActionCfg, ObservationGroupCfg, ObservationTermCfg
from locomimic.scene import ActuatorCfg, EntityCfg, SceneCfg, TerrainCfg
from locomimic.terrains import FlatTerrainCfg, PyramidStairsTerrainCfg, TerrainGeneratorCfg
from locomimic.terrains.sub_terrains import stairs_layout

# a floating base (group 3, as the G1's collision geoms) with one actuated hinge so the env has an action
BASE_XML = """
<mujoco><worldbody>
  <body name="base" pos="0 0 0.5"><freejoint/>
    <geom type="box" size="0.2 0.2 0.1" group="3" mass="1"/>
    <body name="arm"><joint name="hinge" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" group="3"/></body>
  </body>
</worldbody></mujoco>
"""
STAIRS = PyramidStairsTerrainCfg(step_height_range=(0.1, 0.2), step_width=0.5, platform_width=2.0)
GEN = TerrainGeneratorCfg(
    seed=3, size=(4.0, 4.0), border_width=1.0, num_rows=3, num_cols=2,
    sub_terrains={"flat": FlatTerrainCfg(), "stairs": STAIRS},
)
SCAN = {"size": (0.4, 0.2), "resolution": 0.2}  # 3 x 2 rays


def _env(num_envs=4, generator=GEN) -> ManagerBasedRlEnv:
    cfg = ManagerBasedRlEnvCfg(
        scene=SceneCfg(
            num_envs=num_envs,
            entities={"robot": EntityCfg(
                spec_fn=lambda: mujoco.MjSpec.from_string(BASE_XML),
                actuators=(ActuatorCfg(joint_names_expr=("hinge",), stiffness=1.0, damping=0.1, effort_limit=1.0),),
            )},
            terrain=TerrainCfg(generator=generator),
        ),
        observations={"policy": ObservationGroupCfg(terms={"scan": ObservationTermCfg(func=mdp.height_scan, params=SCAN)})},
        actions={"joint_pos": JointPositionActionCfg(joint_names=("hinge",))},
        events={"reset_base": EventTermCfg(func=mdp.reset_root_state_on_terrain, mode="reset")},
        episode_length_s=1.0,
    )
    return ManagerBasedRlEnv(cfg, device="cpu")


@pytest.fixture(scope="module")
def env():
    e = _env()
    e.reset()
    return e


def _place(env, pos, yaw=0.0):
    data = env.scene["robot"].data
    n = env.num_envs
    q = torch.tensor([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]).expand(n, 4)
    pos = torch.as_tensor(pos, dtype=torch.float32).expand(n, 3)
    data.write_root_state(pos, q, torch.zeros(n, 3), torch.zeros(n, 3), torch.ones(n, dtype=torch.bool))
    env.sim.forward()


def _scan(env):
    return mdp.height_scan(ObservationTermCfg(func=mdp.height_scan, params=SCAN), env)(env, **SCAN)


def test_world_origins_lie_on_their_tiles_and_the_reset_puts_the_base_there(env):
    origins = env.scene.terrain_origins(env.device)
    gen = env.scene.terrain
    assert origins.types.tolist() == [0, 1, 0, 1]  # the worlds fill the columns in turn
    assert origins.levels.tolist() == [0, 0, 0, 0]  # max_init_level 0
    for w in range(env.num_envs):
        row, col = int(origins.levels[w]), int(origins.types[w])
        centre = gen.tile_center(row, col)
        assert origins.env_origins[w, :2].tolist() == pytest.approx(centre.tolist())
        assert origins.env_origins[w, 2].item() == pytest.approx(gen.tile_origins[row, col, 2])
    root = env.scene["robot"].data.root_pos_w
    torch.testing.assert_close(root, origins.env_origins + env.scene["robot"].data.default_root_pos)


def test_height_scan_on_flat_ground_is_the_base_height(env):
    centre = env.scene.terrain.tile_center(0, 0)
    _place(env, [centre[0] + 0.3, centre[1] - 0.7, 0.62], yaw=0.7)
    scan = _scan(env)
    assert scan.shape == (env.num_envs, 6)
    torch.testing.assert_close(scan, torch.full_like(scan, 0.62), atol=1e-5, rtol=0)


def test_height_scan_on_stairs_reads_each_steps_height(env):
    gen = env.scene.terrain
    row = 1
    rings, step, _ = stairs_layout(STAIRS, gen.tile_difficulty[row], GEN.size)
    step = float(step)
    assert rings == 2 and step == pytest.approx(0.15)
    cx, cy = gen.tile_center(row, 1)
    base_z = 1.5
    # the scan's 3 x 2 grid (x = -0.2, 0, 0.2 from the base) on ring 0 (top at 1 step) and ring 1 (2 steps):
    # ring 0 spans x in [-2, -1.5] from the tile's centre, ring 1 [-1.5, -1]
    _place(env, [cx - 1.45, cy + 0.1, base_z])
    expected = torch.tensor([base_z - step, base_z - 2 * step, base_z - 2 * step]).repeat(2)
    torch.testing.assert_close(_scan(env), expected.expand(env.num_envs, 6), atol=1e-4, rtol=0)
    # turned 90 degrees the grid runs along y, all on ring 0
    _place(env, [cx - 1.75, cy, base_z], yaw=math.pi / 2)
    torch.testing.assert_close(_scan(env), torch.full((env.num_envs, 6), base_z - step), atol=1e-4, rtol=0)


def test_the_base_height_termination_measures_from_the_ground_under_the_base(env):
    from locomimic.managers import TerminationTermCfg

    term = mdp.root_terrain_height_below(TerminationTermCfg(func=mdp.root_terrain_height_below), env)
    gen = env.scene.terrain
    rings, step, _ = stairs_layout(STAIRS, gen.tile_difficulty[1], GEN.size)
    top = (rings + 1) * float(step)  # the stairs' centre platform, 0.45 m up
    for (row, col), ground in (((0, 0), 0.0), ((1, 1), top)):
        cx, cy = gen.tile_center(row, col)
        for over, low in ((0.25, True), (0.35, False)):
            _place(env, [cx, cy, ground + over])
            assert term(env, minimum_height=0.3).tolist() == [low] * env.num_envs, (row, col, over)
    # 0.25 m over the platform is 0.7 m over z = 0: the plain root height sees no fall there
    _place(env, [cx, cy, top + 0.25])
    assert term(env, minimum_height=0.3).all() and not mdp.root_height_below(env, minimum_height=0.3).any()


def test_terrain_curriculum_moves_worlds_up_and_down_on_scripted_distances():
    env = _env(num_envs=4, generator=TerrainGeneratorCfg(**{**GEN.__dict__, "max_init_level": 1, "seed": 5}))
    origins = env.scene.terrain_origins(env.device)
    origins.levels.copy_(torch.tensor([1, 1, 1, 0]))
    origins.update(torch.zeros(4, dtype=torch.bool), torch.zeros(4, dtype=torch.bool), torch.zeros(4, dtype=torch.bool))

    class Commands:
        def get_command(self, name):
            return torch.tensor([[1.0, 0.0, 0.0]] * 4)  # 1 m/s over a 1 s episode: asks for 1 m

    env.command_manager = Commands()
    start = origins.env_origins.clone()
    walked = torch.tensor([2.5, 0.4, 0.7, 0.1])  # > half a tile: up; < half of 1 m: down; else stay
    data = env.scene["robot"].data
    pos = start + torch.stack([walked, torch.zeros(4), torch.full((4,), 0.5)], dim=-1)
    data.write_root_state(pos, data.root_quat_w, data.root_lin_vel_w, data.root_ang_vel_w, torch.ones(4, dtype=torch.bool))
    env.sim.forward()
    mask = torch.tensor([True, True, True, True])
    mean = mdp.terrain_levels_vel(env, mask)
    assert origins.levels.tolist() == [2, 0, 1, 0]  # the last one cannot go below level 0
    assert mean.item() == pytest.approx(0.75)
    gen = env.scene.terrain
    for w in range(4):
        assert origins.env_origins[w, :2].tolist() == pytest.approx(gen.tile_center(int(origins.levels[w]), w % 2).tolist())
    # only the masked worlds move
    mdp.terrain_levels_vel(env, torch.tensor([False, False, False, False]))
    assert origins.levels.tolist() == [2, 0, 1, 0]


def test_rays_of_groups_with_moving_geoms_follow_them(env):
    """Group 3 holds the base's own box (0.1 m half-height): the BVH is refitted, so the scan follows the box."""
    params = {"size": (0.2, 0.2), "resolution": 0.1, "geom_groups": (3,)}
    term = mdp.height_scan(ObservationTermCfg(func=mdp.height_scan, params=params), env)
    centre = env.scene.terrain.tile_center(0, 0)
    for x_offset, z in ((0.0, 1.0), (0.7, 2.5)):
        _place(env, [centre[0] + x_offset, centre[1], z])
        torch.testing.assert_close(term(env, **params), torch.full((env.num_envs, 9), -0.1), atol=1e-4, rtol=0)


def test_the_memory_estimate_counts_the_ray_bvh_as_warp_s_tracker_sees_it(env):
    """A world's share of a ray context (its bounds and its BVH's native nodes, which warp's allocation tracker
    sees) against :func:`ray_bytes_per_world`: never below, at most 1.2x (the estimate also counts CUDA's build
    arrays); and the env's estimate carries it for the height scan's groups."""
    import warp as wp
    import warp._src.context as warp_context

    import mujoco_warp as mjw
    from locomimic.envs.manager_based_rl_env import ray_geom_groups
    from locomimic.sim.memory import ray_bytes_per_world

    model = env.scene.mj_model
    held = {}
    for n in (2, 6):
        with wp.ScopedMemoryTracker("rays", print=False), wp.ScopedDevice("cpu"):
            core = warp_context.runtime.core
            before = core.wp_alloc_tracker_get_current_bytes()
            context = mjw.create_render_context(model, nworld=n, cam_active=[], enabled_geom_groups=[0],
                                                render_rgb=False, render_depth=False)  # fmt: skip
            held[n] = core.wp_alloc_tracker_get_current_bytes() - before
            del context
    measured, estimate = (held[6] - held[2]) / 4, ray_bytes_per_world(model, (0,))
    assert sum(int(g) == 0 for g in model.geom_group) == 10  # the height field and the stairs' 9 boxes
    assert measured <= estimate <= 1.2 * measured, (measured, estimate)
    assert ray_geom_groups(env.cfg) == {(0,)}
