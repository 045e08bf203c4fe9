"""Retarget human motion to the Unitree H1 (mink by default, placo as an alternative)."""

from motionkit.retarget.config import PRESETS, BodyTarget, ContactConfig, RetargetConfig, preset_for
from motionkit.retarget.pipeline import retarget

__all__ = ["PRESETS", "BodyTarget", "ContactConfig", "RetargetConfig", "preset_for", "retarget"]
