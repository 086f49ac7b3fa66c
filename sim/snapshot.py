"""A picture from above of a scene: arena, robot and sensor footprints, so a person can check it.

    python -m sim.snapshot robot=create2 arena=corner out=arena.png

PyBullet's TinyRenderer (no display needed) draws the floor, tiles, tape, walls, objects and the robot from straight
above; matplotlib then marks every sensor ray on top: the cliff sensors' footprints (where the downward rays hit,
coloured by the material's reflectance) and the wall / light-bump beams up to what they hit, with each sensor's
signal in OI units for that instant.  :func:`snapshot` does the work; the Hydra app wraps it.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import hydra
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pybullet as p  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from irobot.paths import conf_dir
from sim.cli import rewrite_argv  # noqa: E402
from sim.config import SimConfig, load  # noqa: E402
from sim.simulation import Simulation  # noqa: E402

__all__ = ["snapshot", "render_top", "main"]

log = logging.getLogger(__name__)


def render_top(cid: int, center, view_size: float, width: int, height_m: float = 10.0) -> np.ndarray:
    """RGB image (width x width) from ``height_m`` above ``center`` looking down, +x right, +y up."""
    cx, cy = center
    view = p.computeViewMatrix([cx, cy, height_m], [cx, cy, 0.0], [0, 1, 0], physicsClientId=cid)
    fov = math.degrees(2 * math.atan(view_size / 2 / height_m))
    proj = p.computeProjectionMatrixFOV(fov, 1.0, height_m - 1.0, height_m + 0.5, physicsClientId=cid)
    _, _, rgba, _, _ = p.getCameraImage(width, width, view, proj, lightDirection=[0.3, 0.2, 1.0], shadow=0,
                                        lightAmbientCoeff=0.75, lightDiffuseCoeff=0.3, lightSpecularCoeff=0.0,
                                        renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
    return np.reshape(np.asarray(rgba, dtype=np.uint8), (width, width, 4))[:, :, :3]


def snapshot(cfg: SimConfig | DictConfig | dict, out: str | Path, width: int = 1000, view_size: float = 1.4,
             after_s: float = 0.0) -> Path:
    """Render the scene of ``cfg`` (after simulating ``after_s``) with sensor footprints to a PNG at ``out``."""
    sim_cfg = load(cfg)
    out = Path(out)
    with Simulation(sim_cfg, render=True) as sim:
        if after_s > 0:
            sim.run(duration_s=after_s)
        cid = sim.cid
        (ox, oy, _), yaw = sim.robot.pose()
        sx, sy, _ = sim.layout.start
        img = render_top(cid, (sx, sy), view_size, width)
        pos, quat = p.getBasePositionAndOrientation(sim.robot.uid, physicsClientId=cid)
        world = sim.rig.world(pos, np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3))
        n = sim.rig.n_rays
        hits = p.rayTestBatch(world[:n], world[n:], numThreads=1, physicsClientId=cid)
        frac = np.asarray([[h[2] for h in hits]])
        uid = np.asarray([[h[0] for h in hits]])
        sig = sim.model.process(np.asarray([pos]), np.asarray([quat]), frac, uid)
        starts, ends = np.asarray(world[:n]), np.asarray(world[n:])
        hit_pts = starts + frac[0][:, None] * (ends - starts)
        refl = sim.model.surface_reflectance(frac, uid, starts[None], ends[None])[0]
        groups = sim.rig.groups

    def px(x, y):
        return (x - sx) / view_size * width + width / 2, (sy - y) / view_size * width + width / 2

    fig, ax = plt.subplots(figsize=(9, 9), dpi=max(72, width // 9))
    ax.imshow(img, extent=(0, width, width, 0))
    cmap = plt.get_cmap("viridis")
    g = groups["cliff"]
    hp = hit_pts[g.rays]
    u, v = px(hp[:, 0], hp[:, 1])
    ax.scatter(u, v, s=18, c=cmap(refl[g.rays]), edgecolors="red", linewidths=0.8, zorder=3)
    lines = []
    for i, name in enumerate(g.names):
        mine = g.sensor_of_ray == i
        cu, cv = np.mean(u[mine]), np.mean(v[mine])
        ax.annotate(f"{name}\n{sig['cliff'][0, i]}{' C' if sig['cliff_bits'][0, i] else ''}", (cu, cv),
                    xytext=(8, 8), textcoords="offset points", color="red", fontsize=7, zorder=4,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.7, lw=0))
        lines.append(f"cliff {name}: {sig['cliff'][0, i]}{' (cliff bit)' if sig['cliff_bits'][0, i] else ''}")
    for kind, colour in (("wall", "magenta"), ("light_bump", "orange")):
        if kind not in groups:
            continue
        g = groups[kind]
        for r in range(g.rays.start, g.rays.stop):
            a, b = px(starts[r, 0], starts[r, 1]), px(hit_pts[r, 0], hit_pts[r, 1])
            ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=0.9, alpha=0.9, zorder=3)
            if frac[0, r] < 1.0:
                ax.plot(*b, marker="x", color=colour, ms=5, zorder=4)
        for i, name in enumerate(g.names):
            lines.append(f"{kind} {name}: {sig[kind][0, i]}")
    hx, hy = px(ox, oy)
    head = (hx + 0.1 / view_size * width * math.cos(yaw), hy - 0.1 / view_size * width * math.sin(yaw))
    ax.plot([hx, head[0]], [hy, head[1]], color="white", lw=1.5, zorder=4)
    ax.plot(*head, marker="o", color="white", ms=4, zorder=4)  # heading
    ax.text(0.01, 0.99, "\n".join(lines), transform=ax.transAxes, va="top", ha="left", fontsize=7,
            family="monospace", bbox=dict(fc="white", alpha=0.75, lw=0))
    ax.set_title(f"{sim_cfg.robot.name} in {sim_cfg.arena.name} (domain {sim_cfg.domain.name}, t={after_s:g} s); "
                 f"view {view_size} m across\nred-ringed dots: cliff footprints (fill = reflectance); magenta: wall "
                 f"beam; orange: light bumps; x: hit", fontsize=9)
    ticks = np.linspace(0, width, 5)
    ax.set_xticks(ticks, [f"{sx + (t - width / 2) / width * view_size:.2f}" for t in ticks])
    ax.set_yticks(ticks, [f"{sy - (t - width / 2) / width * view_size:.2f}" for t in ticks])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


@hydra.main(config_path=str(conf_dir()), config_name="snapshot", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    path = snapshot(cfg.sim, cfg.out, width=cfg.width, view_size=cfg.view_size, after_s=cfg.after_s)
    log.info("wrote %s", path)


def main() -> None:
    rewrite_argv()
    _hydra_main()


if __name__ == "__main__":
    main()
