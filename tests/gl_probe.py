"""Whether offscreen MuJoCo rendering works here: the only reason a rendering test may skip."""

from __future__ import annotations

import os


def gl_missing() -> str | None:
    """None when an offscreen MuJoCo GL context can be made here, else why not."""
    if os.environ.get("MOTIONKIT_SKIP_RENDER") == "1":
        return "rendering disabled by MOTIONKIT_SKIP_RENDER=1"
    import mujoco

    try:
        ctx = mujoco.GLContext(16, 16)
        ctx.make_current()
        ctx.free()
    except Exception as exc:  # noqa: BLE001 - any failure to make a context means no offscreen GL
        return f"offscreen GL unavailable ({os.environ.get('MUJOCO_GL')}): {exc}"
    return None


GL_MISSING = gl_missing()
