"""Rerun recordings: source skeleton, retargeted H1 and policy rollout side by side.

The only module that imports rerun (an optional extra: ``pip install motionkit[viz]``).
Everything is logged columnar (``send_columns``) on two timelines, ``frame`` and
``time`` (seconds). Quaternions are converted to Rerun's xyzw here and nowhere else.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from motionkit.data.formats import read_motion
from motionkit.data.segment import velocity_profile
from motionkit.errors import MotionkitError
from motionkit.robot.h1 import h1_tree, load_h1
from motionkit.robot.kinematics import forward_kinematics, geom_poses
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import wxyz_to_xyzw
from motionkit.source.ingest import load_bvh
from motionkit.source.motion import Motion

VIEWS = ("source", "retargeted", "policy")
BACKGROUND = (58, 60, 68)
SKELETON_COLOR = (90, 200, 255)


def _rr():
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError:
        raise MotionkitError("Rerun is not installed: pip install 'motionkit[viz]' (rerun-sdk)") from None
    return rr, rrb


def blueprint(views: list[str], plots: bool = True, notes: bool = False):
    """Three aligned 3D views (same camera settings, ground grid, dark background) above the plots
    (and a text panel of notes, e.g. a style metric, when ``notes``)."""
    _, rrb = _rr()
    eye = dict(position=[2.8, -2.8, 1.6], look_target=[0.0, 0.0, 0.9], eye_up=[0.0, 0.0, 1.0])
    spatial = [
        rrb.Spatial3DView(
            origin=f"/{v}",
            name=v,
            background=BACKGROUND,
            line_grid=rrb.LineGrid3D(visible=True),
            eye_controls=rrb.EyeControls3D(**eye, tracking_entity=f"/{v}/pelvis"),
        )
        for v in views
    ]
    rows = [rrb.Horizontal(*spatial)]
    bottom = []
    if plots:
        bottom += [
            rrb.TimeSeriesView(origin="/plots/velocity", name="velocity (commanded / actual)"),
            rrb.TimeSeriesView(origin="/plots/contacts", name="foot contacts"),
        ]
    if notes:
        bottom.append(rrb.TextDocumentView(origin="/notes", name="notes"))
    if bottom:
        rows.append(rrb.Horizontal(*bottom))
    return rrb.Blueprint(rrb.Vertical(*rows, row_shares=[3, 1][: len(rows)]), collapse_panels=True)


def _time_columns(rr, n: int, fps: float):
    return [rr.TimeColumn("frame", sequence=np.arange(n)), rr.TimeColumn("time", duration=np.arange(n) / fps)]


def log_source(rr, motion: Motion, root: str = "source") -> None:
    """Joints as points and bones as line segments, per frame."""
    t, j = motion.positions_w.shape[:2]
    idx = _time_columns(rr, t, motion.fps)
    rr.send_columns(
        f"{root}/skeleton/joints",
        indexes=idx,
        columns=rr.Points3D.columns(positions=motion.positions_w.reshape(-1, 3)).partition(lengths=[j] * t),
    )
    kids = np.flatnonzero(motion.parents >= 0)
    seg = np.stack([motion.positions_w[:, motion.parents[kids]], motion.positions_w[:, kids]], axis=2)  # (T, B, 2, 3)
    rr.send_columns(
        f"{root}/skeleton/bones",
        indexes=idx,
        columns=rr.LineStrips3D.columns(strips=list(seg.reshape(-1, 2, 3))).partition(lengths=[len(kids)] * t),
    )
    rr.log(f"{root}/skeleton/joints", rr.Points3D.from_fields(radii=0.02, colors=[SKELETON_COLOR]), static=True)
    rr.log(f"{root}/skeleton/bones", rr.LineStrips3D.from_fields(radii=0.01, colors=[SKELETON_COLOR]), static=True)
    pel = motion.positions_w[:, 0]
    rr.send_columns(f"{root}/pelvis", indexes=idx, columns=rr.Transform3D.columns(translation=pel))


def _robot_geoms(h1):
    """Visual mesh geoms of the H1: (geom id, vertices, faces, normals, rgba)."""
    import mujoco

    m = h1.model
    out = []
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or m.geom_group[g] != 2:
            continue
        mid = m.geom_dataid[g]
        va, vn = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
        fa, fn = m.mesh_faceadr[mid], m.mesh_facenum[mid]
        verts = m.mesh_vert[va : va + vn].astype(np.float32)
        faces = m.mesh_face[fa : fa + fn].astype(np.uint32)
        tri = verts[faces]
        fnorm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals = np.zeros_like(verts)
        for k in range(3):
            np.add.at(normals, faces[:, k], fnorm)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
        out.append((g, verts, faces, normals, (np.asarray(rgba) * 255).astype(np.uint8)))
    return out


def log_robot(rr, motion: RobotMotion, root: str) -> np.ndarray:
    """H1 meshes (static) and their per-frame poses; returns geom world positions (T, G, 3) for checks."""

    h1 = load_h1(visual=True)
    geoms = _robot_geoms(h1)
    t = motion.num_frames
    tree = h1_tree(visual=True)
    pos, quat = geom_poses(tree, forward_kinematics(tree, motion.qpos()), [g for g, *_ in geoms])
    idx = _time_columns(rr, t, motion.fps)
    for k, (g, verts, faces, normals, rgba) in enumerate(geoms):
        path = f"{root}/robot/geom_{g:02d}"
        rr.log(
            path,
            rr.Mesh3D(vertex_positions=verts, triangle_indices=faces, vertex_normals=normals, albedo_factor=rgba),
            static=True,
        )
        rr.send_columns(
            path, indexes=idx, columns=rr.Transform3D.columns(translation=pos[:, k], quaternion=wxyz_to_xyzw(quat[:, k]))
        )
    rr.send_columns(f"{root}/pelvis", indexes=idx, columns=rr.Transform3D.columns(translation=motion.root_pos_w))
    return pos


def log_plots(rr, motion: RobotMotion, name: str, command: np.ndarray | None = None) -> None:
    """Actual (and commanded) forward/lateral/yaw velocity and foot contacts."""

    prof = velocity_profile(motion, 0.2)
    idx = _time_columns(rr, motion.num_frames, motion.fps)
    for k, ch in enumerate(("vx", "vy", "wz")):
        rr.send_columns(f"plots/velocity/{name}/{ch}", indexes=idx, columns=rr.Scalars.columns(scalars=prof[:, k]))
        if command is not None:
            rr.send_columns(f"plots/velocity/{name}/{ch}_cmd", indexes=idx, columns=rr.Scalars.columns(scalars=command[:, k]))
    if motion.contacts is not None:
        for k, side in enumerate(("left", "right")):
            rr.send_columns(
                f"plots/contacts/{name}/{side}",
                indexes=idx,
                columns=rr.Scalars.columns(scalars=motion.contacts[:, k].astype(float) + (0.0 if k == 0 else 1.1)),
            )


def record(
    path: str | Path,
    *,
    source: Motion | None = None,
    retargeted: RobotMotion | None = None,
    rollout: RobotMotion | None = None,
    rollout_command: np.ndarray | None = None,
    notes: str | None = None,
    app_id: str = "motionkit",
) -> dict:
    """Write an .rrd with any subset of the three views (and ``notes``, markdown shown in a text panel).
    Returns frame count and seconds taken."""
    rr, _ = _rr()
    t0 = time.perf_counter()
    views = [v for v, x in zip(VIEWS, (source, retargeted, rollout), strict=True) if x is not None]
    if not views:
        raise MotionkitError("nothing to record: give a source, a retargeted motion or a rollout")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    rec = rr.RecordingStream(app_id)
    with rec:
        bp = blueprint(views, plots=retargeted is not None or rollout is not None, notes=notes is not None)
        rr.save(str(tmp), default_blueprint=bp, recording=rec)
        rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if notes is not None:
            rr.log("notes", rr.TextDocument(notes, media_type=rr.MediaType.MARKDOWN), static=True)
        frames = 0
        if source is not None:
            log_source(rr, source)
            frames = max(frames, source.num_frames)
        if retargeted is not None:
            log_robot(rr, retargeted, "retargeted")
            log_plots(rr, retargeted, "retargeted")
            frames = max(frames, retargeted.num_frames)
        if rollout is not None:
            log_robot(rr, rollout, "policy")
            log_plots(rr, rollout, "policy", rollout_command)
            frames = max(frames, rollout.num_frames)
        rec.flush()
        rr.disconnect(recording=rec)
    tmp.replace(path)
    return {"frames": frames, "seconds": time.perf_counter() - t0, "views": views}


def record_from_files(inputs: list[str], out: str | Path, source: str | None = None, rollout: str | None = None) -> dict:
    """CLI helper: a BVH becomes the source view, a motion file the retargeted view."""

    src_m = load_bvh(source) if source else None
    ret = None
    for p in inputs:
        if p.lower().endswith(".bvh"):
            src_m = load_bvh(p)
        else:
            ret = read_motion(p)
    if src_m is not None and ret is not None:
        start = int(ret.meta.get("source_start_frame", 0))
        src_m = src_m.slice(start, start + ret.num_frames)
    roll, cmd = None, None
    if rollout:
        roll = read_motion(rollout)
        with np.load(rollout) as z:
            cmd = z["command"] if "command" in z else None
    return record(out, source=src_m, retargeted=ret, rollout=roll, rollout_command=cmd)


def has_display() -> bool:
    """True when a native viewer window can open: macOS and Windows always, elsewhere with X11 or Wayland."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_hint(path: str | Path) -> str:
    """How to look at a recording: ``open with: rerun PATH`` (and the browser viewer for a headless machine)."""
    p = Path(path).resolve()
    return f"open with: rerun {p}   (on a machine without a display: rerun --web-viewer {p})"


def open_viewer(path: str) -> int:
    """Open an .rrd in the Rerun viewer (the ``rerun`` CLI shipped with the wheel); without a display a
    :class:`MotionkitError` says how to view it instead (Rerun's own error there is a winit backtrace)."""
    if not Path(path).is_file():
        raise MotionkitError(f"{path}: no such recording")
    if not has_display():
        raise MotionkitError(
            f"no display to open the Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset): run `rerun --web-viewer {path}` "
            f"and open the address it prints in a browser, or copy {path} to a machine with a display and run `rerun {path}`"
        )
    exe = shutil.which("rerun")
    cmd = [exe, path] if exe else [sys.executable, "-m", "rerun", path]
    return subprocess.call(cmd)
