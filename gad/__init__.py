"""gad: Generative Adversarial Distillation trainer (StyleLoco) on MuJoCo."""

import os

if not os.environ.get("DISPLAY"):
    # before anything imports mujoco: with no X display (and no MUJOCO_GL chosen), offscreen rendering
    # (videos, filmstrips) goes through EGL, which works on CPU-only machines too (as in motionkit.views.render)
    os.environ.setdefault("MUJOCO_GL", "egl")
