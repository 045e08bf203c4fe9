"""PNG filmstrips of H1 motion with MuJoCo's offscreen renderer (``MUJOCO_GL=egl`` works on CPU)."""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from motionkit.data.formats import read_motion
from motionkit.errors import MotionkitError
from motionkit.io_utils import atomic_write, atomic_write_bytes
from motionkit.robot.h1 import h1_spec
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import yaw_of


def png_bytes(img: np.ndarray) -> bytes:
    """Encode an (H, W, 3) uint8 image as PNG (no dependency beyond zlib)."""
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )


def render_frames(motion: RobotMotion, frames: list[int], width: int = 320, height: int = 400) -> list[np.ndarray]:
    """Images of the given frames, camera tracking the pelvis from the side-front of the motion's mean heading
    (so that two motions walking in different directions are seen from the same side)."""
    return list(iter_frames(motion, frames, width, height))


def iter_frames(
    motion: RobotMotion, frames: Iterable[int], width: int = 320, height: int = 400, shadows: bool = True
) -> Iterator[np.ndarray]:
    """:func:`render_frames` one image at a time (one model and renderer for them all); without ``shadows``
    about three times faster on a CPU renderer."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    spec = h1_spec(floor=True)
    spec.visual.headlight.ambient = [0.5, 0.5, 0.5]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    for m in spec.materials:
        if m.name == "black":
            m.rgba = [0.22, 0.22, 0.25, 1.0]  # lift the black a little so it reads against the floor
    spec.geom("floor").rgba = [0.55, 0.57, 0.62, 1.0]
    model = spec.compile()
    data = mujoco.MjData(model)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 3.2, 115.0, -10.0
    qpos = motion.qpos()
    heading = np.angle(np.exp(1j * yaw_of(motion.root_quat_w)).mean())
    cam.azimuth = 115.0 + float(np.rad2deg(heading))
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as e:  # noqa: BLE001 - whatever the GL backend raises when there is no offscreen context
        raise MotionkitError(
            f"cannot render offscreen ({type(e).__name__}: {e}); MUJOCO_GL=egl or MUJOCO_GL=osmesa selects a headless backend"
        ) from None
    with renderer as r:
        for f in frames:
            data.qpos[:] = qpos[f]
            mujoco.mj_forward(model, data)
            cam.lookat[:] = [qpos[f, 0], qpos[f, 1], 0.9]
            r.update_scene(data, camera=cam)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
            yield r.render().copy()


def filmstrip(motion: RobotMotion, n: int = 6, **kw) -> np.ndarray:
    """n evenly spaced frames side by side: (H, n*W, 3) uint8."""
    idx = np.linspace(0, motion.num_frames - 1, n).round().astype(int).tolist()
    return np.concatenate(render_frames(motion, idx, **kw), axis=1)


def render_files(inputs: list[str], out: str | Path, frames: int = 6, video: bool = False) -> list[Path]:
    """CLI helper: one filmstrip PNG (or, with ``video``, one mp4 of every frame) per motion file; ``out`` is a
    .png / .mp4 path for one input or a folder."""
    out = Path(out)
    suffix = ".mp4" if video else ".png"
    paths = []
    for p in inputs:
        m = read_motion(p)
        dest = out if (out.suffix == suffix and len(inputs) == 1) else out / (Path(p).name.split(".")[0] + suffix)
        if video:
            write_mp4(m, dest)
        else:
            atomic_write_bytes(dest, png_bytes(filmstrip(m, frames)))
        paths.append(dest)
    return paths


def write_mp4(motion: RobotMotion, path: str | Path, width: int = 640, height: int = 480, shadows: bool = False) -> Path:
    """An H.264 mp4 of every frame of ``motion`` at its frame rate (imageio-ffmpeg, the ``viz`` extra);
    ``width`` and ``height`` multiples of 16, at most MuJoCo's default offscreen buffer of 640 x 480."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MotionkitError("imageio-ffmpeg is not installed: pip install 'motionkit[viz]'") from None

    def write(tmp: Path) -> None:
        out = imageio_ffmpeg.write_frames(
            str(tmp), (width, height), fps=motion.fps, codec="libx264", macro_block_size=16, output_params=["-f", "mp4"]
        )
        out.send(None)  # start ffmpeg
        try:
            for img in iter_frames(motion, range(motion.num_frames), width, height, shadows):
                out.send(np.ascontiguousarray(img))
        finally:
            out.close()

    return atomic_write(Path(path), write)
