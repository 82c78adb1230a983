"""Is the policies' foot skate MuJoCo's soft-contact creep? A steady push below the
friction limit on a body resting on the robot's own foot collision geoms.

Usage: ``python scripts/foot_creep.py [--robot unitree_g1] [--friction 1.0]``.

The robot's left foot collision geoms (for the G1: Menagerie's four 5 mm spheres) are
copied, with their friction, condim and priority, onto one free body carrying the whole
robot's mass, on a floor of ``--friction`` that outranks them (as the task's floor does).
After 1 s of settling a horizontal force of 0.1 / 0.3 / 0.5 / 0.9 body weights pushes it
for 1 s; the figure is how far it slides, mm, under MuJoCo's default contact model
(pyramidal cone, impratio 1: what the task uses) and under the elliptic cone and impratio
10 that MuJoCo's documentation recommends against slip. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json

import mujoco
import numpy as np

from gmpctl.core.errors import InputError, run_script
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.locomotion.scene import build_scene

PUSHES = (0.1, 0.3, 0.5, 0.9)
SETTLE_S = PUSH_S = 1.0


def foot_geoms(model: mujoco.MjModel, body: str) -> str:
    """MJCF of the collision geoms of ``body`` (spheres and boxes), in its frame."""
    out = []
    for g in np.flatnonzero(model.geom_bodyid == model.body(body).id):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual
        kinds = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_BOX): "box"}
        kind = kinds.get(int(model.geom_type[g]))
        if kind is None:
            continue
        size = model.geom_size[g][: 1 if kind == "sphere" else 3]
        out.append(
            f'<geom type="{kind}" size="{" ".join(map(str, size))}" '
            f'pos="{" ".join(map(str, model.geom_pos[g]))}" '
            f'friction="{" ".join(map(str, model.geom_friction[g]))}" '
            f'condim="{model.geom_condim[g]}" priority="{model.geom_priority[g]}" mass="0.001"/>'
        )
    return "".join(out)


def slide_mm(geoms: str, mass: float, friction: float, cone: str, impratio: float) -> list[float]:
    xml = f"""<mujoco><option timestep="0.005" integrator="implicitfast" cone="{cone}"
    impratio="{impratio}"/><worldbody>
    <geom name="floor" type="plane" size="5 5 .1" friction="{friction} 0.005 0.0001"
      priority="100"/>
    <body name="foot" pos="0 0 0.05"><freejoint/>
    <geom type="sphere" size="0.01" mass="{mass}" contype="0" conaffinity="0"/>{geoms}</body>
    </worldbody></mujoco>"""
    out = []
    for push in PUSHES:
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        body, dt = model.body("foot").id, model.opt.timestep
        weight = float(model.body_mass.sum()) * -float(model.opt.gravity[2])
        for _ in range(round(SETTLE_S / dt)):
            mujoco.mj_step(model, data)
        x0 = float(data.xpos[body, 0])
        data.xfrc_applied[body, 0] = push * weight
        for _ in range(round(PUSH_S / dt)):
            mujoco.mj_step(model, data)
        out.append(round((float(data.xpos[body, 0]) - x0) * 1000.0, 3))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="unitree_g1")
    parser.add_argument("--friction", type=float, default=1.0)
    args = parser.parse_args()
    profile = load_robot_profile(args.robot)
    model = build_scene(profile).model
    key = profile.keypoints[profile.feet.left.keypoint]
    body = key.body or model.body(int(model.site(key.site).bodyid[0])).name
    geoms = foot_geoms(model, body)
    if not geoms:
        raise InputError(f"{profile.name}: {body} has no sphere or box collision geoms")
    mass = float(model.body_mass.sum())
    rows = {
        f"{cone}, impratio {imp:g}": slide_mm(geoms, mass, args.friction, cone, imp)
        for cone, imp in (("pyramidal", 1.0), ("pyramidal", 10.0), ("elliptic", 10.0))
    }
    print(
        json.dumps(
            {
                "robot": profile.name,
                "foot_body": body,
                "foot_geoms": geoms.count("<geom"),
                "mass_kg": round(mass, 2),
                "floor_friction": args.friction,
                "push_body_weights": list(PUSHES),
                "slide_mm_in_1s": rows,
            }
        )
    )


if __name__ == "__main__":
    run_script(main)
