"""Terms of generated terrain: the reset onto a world's tile, the terrain-level curriculum, the height scan, the
termination on a base too low over the terrain.

The height scan imports warp when an env builds it (configs import no simulator).
"""

from __future__ import annotations

import torch

from locomimic.mdp.events import reset_root_state_uniform
from locomimic.scene import SceneEntityCfg
from locomimic.utils import math as lm

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "TerrainRays", "height_scan", "reset_root_state_on_terrain", "root_terrain_height_below", "terrain_levels_vel",
]


def reset_root_state_on_terrain(
    env,
    env_mask: torch.Tensor,
    pose_range: dict[str, tuple[float, float]] | None = None,
    velocity_range: dict[str, tuple[float, float]] | None = None,
    entity_cfg: SceneEntityCfg = _ROBOT,
) -> None:
    """:func:`reset_root_state_uniform` shifted to the world's origin on its tile (``Scene.terrain_origins``)."""
    origins = env.scene.terrain_origins(env.device).env_origins  # [N, 3]
    reset_root_state_uniform(env, env_mask, pose_range, velocity_range, entity_cfg, origins=origins)


def terrain_levels_vel(
    env, env_mask: torch.Tensor, command_name: str = "base_velocity", entity_cfg: SceneEntityCfg = _ROBOT
) -> torch.Tensor:
    """Curriculum (on reset, before the worlds move): a world that walked more than half a tile from its origin
    goes a level up, one that walked less than half of what its command asked over the episode goes down
    (Isaac Lab's ``terrain_levels_vel``). Returns the mean level."""
    origins = env.scene.terrain_origins(env.device)
    walked = (env.scene[entity_cfg.name].data.root_pos_w[:, :2] - origins.env_origins[:, :2]).norm(dim=-1)
    size = env.scene.terrain.cfg.size[0] if env.scene.terrain is not None else float("inf")
    asked = env.command_manager.get_command(command_name)[:, :2].norm(dim=-1) * env.max_episode_length_s
    move_up = walked > size / 2
    move_down = (walked < 0.5 * asked) & ~move_up
    origins.update(env_mask, move_up, move_down)
    return origins.mean_level()


def grid_pattern(size: tuple[float, float], resolution: float) -> torch.Tensor:
    """Ray offsets ``[num_rays, 2]`` of a grid ``size`` [m] wide centred on 0, x varying fastest."""
    xs = torch.arange(-size[0] / 2, size[0] / 2 + 1e-9, resolution)
    ys = torch.arange(-size[1] / 2, size[1] / 2 + 1e-9, resolution)
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    return torch.stack([gx.ravel(), gy.ravel()], dim=-1)


class TerrainRays:
    """Downward rays that see only the geoms of ``geom_groups``: ``ground_z(points_w)`` is the z each ray from
    ``points_w`` ``[N, R, 3]`` hits (NaN where it hits nothing). One ``mujoco_warp.rays`` launch for all worlds;
    warp is imported when the first one is built.

    The rays traverse a BVH of those geoms (a ``mujoco_warp`` render context with no camera): a generated terrain
    has thousands of boxes, and without it every ray tests every geom (80 ms against 1.2 ms for 748 rays over the
    rough task's 2191 geoms on the CPU). The BVH is refitted before each cast only when a geom of the groups moves
    (is not on the world body)."""

    def __init__(self, env, num_rays: int, geom_groups: tuple[int, ...] = (0,)):
        import warp as wp

        import mujoco_warp as mjw

        self._wp, self._mjw, self._sim = wp, mjw, env.sim
        n, dev = env.num_envs, env.device
        mjm = env.scene.mj_model
        seen = [g for g in range(mjm.ngeom) if int(mjm.geom_group[g]) in geom_groups]
        self._moving = any(int(mjm.geom_bodyid[g]) != 0 for g in seen)
        contexts = env.scene.ray_contexts  # one BVH (per world) for all the env's ray terms of these groups
        key = tuple(sorted(geom_groups))
        if key not in contexts:
            with wp.ScopedDevice(env.sim.wp_device):
                contexts[key] = mjw.create_render_context(
                    mjm, nworld=n, cam_active=[], enabled_geom_groups=list(key), render_rgb=False, render_depth=False
                )
        self._rc = contexts[key]
        vec6f = wp.types.vector(length=6, dtype=wp.float32)  # mujoco_warp's geomgroup type
        self._groups = vec6f(*[1.0 if g in geom_groups else 0.0 for g in range(6)])
        self._pnt = torch.zeros(n, num_rays, 3, device=dev)
        down = torch.tensor([0.0, 0.0, -1.0], device=dev)
        self._vec = down.expand(n, num_rays, 3).contiguous()  # mujoco_warp wants one per ray of each world
        self._dist = torch.zeros(n, num_rays, device=dev)
        self._geomid = torch.zeros(n, num_rays, dtype=torch.int32, device=dev)
        self._normal = torch.zeros(n, num_rays, 3, device=dev)
        exclude = torch.full((num_rays,), -1, dtype=torch.int32, device=dev)
        self._exclude = exclude
        self._args = [wp.from_torch(self._pnt, dtype=wp.vec3), wp.from_torch(self._vec, dtype=wp.vec3)]
        self._out = [
            wp.from_torch(exclude),
            wp.from_torch(self._dist),
            wp.from_torch(self._geomid),
            wp.from_torch(self._normal, dtype=wp.vec3),
        ]

    def ground_z(self, points_w: torch.Tensor) -> torch.Tensor:
        self._pnt.copy_(points_w)
        sim = self._sim
        with self._wp.ScopedDevice(sim.wp_device):
            if self._moving:
                self._mjw.refit_bvh(sim.model, sim.wp_data, self._rc)
            self._mjw.rays(sim.model, sim.wp_data, *self._args, self._groups, True, *self._out, rc=self._rc)
        hit = self._pnt[..., 2] - self._dist
        return hit.masked_fill_(self._dist < 0, float("nan"))  # a ray that hit nothing: NaN


class height_scan:
    """Height of the base above the terrain at a grid of points around it, ``[num_envs, num_rays]``: the
    base's z minus the z where a downward ray through each point hits a geom of ``geom_groups``, minus ``offset``.

    The grid (``size``, ``resolution``, in metres) turns with the base's yaw only (Isaac Lab's ``attach_yaw_only``);
    the rays start ``ray_height`` above the base. The G1's geoms are in groups 2 and 3, the terrain's in 0, so the
    default ``geom_groups=(0,)`` sees the ground only. A ray that hits nothing reads ``max_height``.
    """

    @staticmethod
    def ray_geom_groups(params: dict) -> tuple[int, ...]:
        """The groups its rays see (the env's memory estimate counts their BVH)."""
        return tuple(params.get("geom_groups", (0,)))

    def __init__(self, cfg, env):
        p = cfg.params
        offsets = grid_pattern(p.get("size", (1.6, 1.0)), p.get("resolution", 0.1)).to(env.device)  # [R, 2]
        self.offsets = torch.nn.functional.pad(offsets, (0, 1))  # [R, 3]: z 0, in the base's yaw frame
        self.rays = TerrainRays(env, self.offsets.shape[0], p.get("geom_groups", (0,)))

    def __call__(
        self,
        env,
        size: tuple[float, float] = (1.6, 1.0),
        resolution: float = 0.1,
        ray_height: float = 20.0,
        offset: float = 0.0,
        max_height: float = 1.0,
        geom_groups: tuple[int, ...] = (0,),
        entity_cfg: SceneEntityCfg = _ROBOT,
    ) -> torch.Tensor:
        data = env.scene[entity_cfg.name].data
        pos_w, yaw_q = data.root_pos_w, lm.yaw_quat(data.root_quat_w)  # [N, 3], [N, 4]
        n, r = env.num_envs, self.offsets.shape[0]
        points = lm.quat_apply(yaw_q.unsqueeze(1).expand(n, r, 4), self.offsets.expand(n, r, 3)) + pos_w.unsqueeze(1)
        points[..., 2] = pos_w[:, 2:3] + ray_height
        scan = pos_w[:, 2:3] - self.rays.ground_z(points) - offset
        return torch.nan_to_num(scan, nan=max_height)


class root_terrain_height_below:
    """Termination: the root is less than ``minimum_height`` [m] over the terrain right under it (one downward
    ray per world through the root's xy, seeing the geoms of ``geom_groups``), ``[num_envs]`` bool. Unlike
    :func:`~locomimic.mdp.root_height_below`, a base standing in a pit or on a stair platform is measured from the
    ground it stands on. A ray that hits nothing (off the terrain) never terminates."""

    ray_geom_groups = staticmethod(height_scan.ray_geom_groups)

    def __init__(self, cfg, env):
        self.rays = TerrainRays(env, 1, cfg.params.get("geom_groups", (0,)))
        self._start = torch.zeros(env.num_envs, 1, 3, device=env.device)  # the rays' starts, reused

    def __call__(
        self,
        env,
        minimum_height: float,
        ray_height: float = 20.0,
        geom_groups: tuple[int, ...] = (0,),
        entity_cfg: SceneEntityCfg = _ROBOT,
    ) -> torch.Tensor:
        pos_w = env.scene[entity_cfg.name].data.root_pos_w  # [N, 3]
        self._start.copy_(pos_w.unsqueeze(1))
        self._start[..., 2] += ray_height
        height = pos_w[:, 2] - self.rays.ground_z(self._start)[:, 0]
        return height < minimum_height  # NaN (no hit) compares False
