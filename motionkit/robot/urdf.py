"""The H1 as URDF, written from the MJCF (for URDF-based solvers such as placo): kinematics, inertia,
limits, meshes and the sites motionkit uses."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from motionkit.io_utils import atomic_write_text, sha256_bytes
from motionkit.robot.h1 import H1_JOINTS, H1_SITES, H1Model, load_h1, resolve_h1_mjcf

MESH_GEOM = 7
"""mjGEOM_MESH."""


def _rpy(quat_wxyz: NDArray[np.float64]) -> tuple[float, float, float]:
    w, x, y, z = quat_wxyz
    r, p, yw = Rotation.from_quat([x, y, z, w]).as_euler("xyz")
    return float(r), float(p), float(yw)


def _fmt(v) -> str:
    return " ".join(f"{float(a):.9g}" for a in v)


def _link(h1: H1Model, b: int, meshdir: Path) -> list[str]:
    """The <link> of body ``b``: inertial (in the body frame) and its mesh visuals."""
    m = h1.model
    iq = m.body_iquat[b]
    rot = Rotation.from_quat([iq[1], iq[2], iq[3], iq[0]]).as_matrix()
    i = rot @ np.diag(m.body_inertia[b]) @ rot.T
    out = [f'  <link name="{m.body(b).name}">', "    <inertial>"]
    out.append(f'      <origin xyz="{_fmt(m.body_ipos[b])}" rpy="0 0 0"/>')
    out.append(f'      <mass value="{m.body_mass[b]:.9g}"/>')
    out.append(
        f'      <inertia ixx="{i[0, 0]:.9g}" ixy="{i[0, 1]:.9g}" ixz="{i[0, 2]:.9g}" iyy="{i[1, 1]:.9g}" iyz="{i[1, 2]:.9g}" izz="{i[2, 2]:.9g}"/>'
    )
    out.append("    </inertial>")
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == b and m.geom_type[g] == MESH_GEOM:
            mesh = m.mesh(m.geom_dataid[g]).name
            out += ["    <visual>", '      <origin xyz="0 0 0" rpy="0 0 0"/>']
            out += [f'      <geometry><mesh filename="{meshdir / (mesh + ".stl")}"/></geometry>', "    </visual>"]
    return out + ["  </link>"]


def _joint(h1: H1Model, b: int) -> list[str]:
    """The <joint> from body ``b``'s parent to it (revolute with its limits, or fixed)."""
    m = h1.model
    name, parent, jnt = m.body(b).name, m.body(m.body_parentid[b]).name, m.body_jntadr[b]
    origin = f'<origin xyz="{_fmt(m.body_pos[b])}" rpy="{_fmt(_rpy(m.body_quat[b]))}"/>'
    if jnt < 0:
        return [f'  <joint name="{name}_fixed" type="fixed">{origin}<parent link="{parent}"/><child link="{name}"/></joint>']
    jn = m.joint(jnt).name
    k = H1_JOINTS.index(jn)
    lo, hi = h1.joint_limits[k]
    return [
        f'  <joint name="{jn}" type="revolute">',
        f"    {origin}",
        f'    <parent link="{parent}"/><child link="{name}"/>',
        f'    <axis xyz="{_fmt(m.jnt_axis[jnt])}"/>',
        f'    <limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{h1.effort_limits[k]:.9g}" velocity="{h1.velocity_limits[k]:.9g}"/>',
        "  </joint>",
    ]


def export_urdf(path: str | Path | None = None) -> str:
    """URDF text equivalent to the H1 MJCF (kinematics, inertia, limits, meshes, sites).

    Mesh paths are absolute (they point into the installed assets package).
    """
    spec_path = resolve_h1_mjcf(path)
    h1 = load_h1(str(spec_path) if path else None, visual=True)
    m = h1.model
    out = ['<?xml version="1.0"?>', '<robot name="h1">']
    for b in range(1, m.nbody):
        out += _link(h1, b, spec_path.parent / "assets")
        if m.body_parentid[b] != 0:  # the pelvis is the floating root
            out += _joint(h1, b)
    for s in range(m.nsite):
        sname = m.site(s).name
        if sname in H1_SITES:
            parent = m.body(m.site_bodyid[s]).name
            out.append(f'  <link name="{sname}"/>')
            out.append(
                f'  <joint name="{sname}_fixed" type="fixed"><origin xyz="{_fmt(m.site_pos[s])}" rpy="{_fmt(_rpy(m.site_quat[s]))}"/>'
                f'<parent link="{parent}"/><child link="{sname}"/></joint>'
            )
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_urdf(dest: str | Path, path: str | Path | None = None) -> Path:
    """Write :func:`export_urdf` atomically to ``dest``."""
    return atomic_write_text(Path(dest), export_urdf(path))


@functools.lru_cache(maxsize=2)
def cached_urdf_path() -> Path:
    """A URDF of the default H1 in the user cache folder (rewritten if the MJCF changes)."""
    text = export_urdf()
    cache = Path(os.environ.get("MOTIONKIT_CACHE", Path.home() / ".cache" / "motionkit"))
    dest = cache / f"h1_{sha256_bytes(text.encode())[:12]}.urdf"
    if not dest.exists():
        write_urdf(dest)
    return dest
