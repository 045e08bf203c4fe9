"""A policy's deterministic actor exported as ONNX or TorchScript, and the deployment spec written beside it.

The exported graph is the actor's mean action with its input normaliser inside (:func:`deterministic_actor`).
The spec (:func:`deployment_spec`) is what a deployment must feed and do: the input layout with each
channel's scale (:func:`input_layout`), the joint order, the action convention (:func:`action_convention`),
the PD gains and the control period. ``python -m gad.export`` is its command line.
"""

from __future__ import annotations

import inspect
import json
import warnings
from pathlib import Path
from typing import Any

from gad.argtypes import version
from gad.env.config import EnvConfig
from gad.env.observations import CLOCK_DIM, PRIVILEGED_LAYOUT, SCALE, STUDENT_DIM, STUDENT_LAYOUT, layout_starts
from gad.errors import GadError
from gad.policy import Policy
from motionkit.io_utils import atomic_write, atomic_write_text
from motionkit.robot.h1 import H1_JOINTS, NUM_JOINTS

FORMATS = {"onnx": ".onnx", "torchscript": ".torchscript.pt"}
"""Export formats and the suffix of their default file name."""
INPUT_NAME, OUTPUT_NAME = "obs", "action"
"""Names of the ONNX graph's input and output."""

CHANNEL_SCALE = {
    "joint_vel": SCALE["joint_vel"],
    "base_ang_vel": SCALE["ang_vel"],
    "base_lin_vel": SCALE["lin_vel"],
    "contact_force": SCALE["contact_force"],
    "body_mass": SCALE["mass"],
}
"""Factor each observation channel is multiplied by (channels not named: 1)."""
MEANING = {
    "command": "commanded (vx, vy) in m/s in the heading frame and yaw rate wz in rad/s",
    "joint_pos": "q - default_pose - posture_offset(command) (rad, `joints` order)",
    "joint_vel": "joint velocities (rad/s, `joints` order)",
    "last_action": "the previous action sent (after clipping to +-action.clip); 0 after a reset",
    "base_ang_vel": "pelvis angular velocity in the pelvis frame (rad/s)",
    "roll_pitch": "pelvis roll and pitch (rad, ZYX Euler)",
    "phase": "sin and cos of 2 pi phase; phase advances dt / cycle per step from 0 at the episode start, cycle = "
    "cycle_time, or 2 / (a + b |vx_command|) s for a clock with step_rate (a, b)",
    "ref_diff": "q - the gait reference pose (rad)",
    "base_lin_vel": "pelvis linear velocity in the pelvis frame (m/s)",
    "push": "horizontal velocity of the last push (m/s, decaying)",
    "friction": "floor friction coefficient",
    "body_mass": "mass added to the pelvis (kg)",
    "stance_mask": "gait clock's stance mask (left, right)",
    "contact_force": "foot contact forces (left, right; N)",
}


def frame_layout(layout: tuple[tuple[str, int], ...]) -> list[dict]:
    """Channels of one observation frame: name, offset, size, scale (value = raw * scale) and meaning."""
    at = layout_starts(layout)
    return [
        {"name": name, "offset": at[name], "size": size, "scale": CHANNEL_SCALE.get(name, 1.0), "meaning": MEANING[name]}
        for name, size in layout
    ]


def input_layout(policy: Policy) -> dict:
    """The actor input: its blocks (in order) and the layout of an observation frame."""
    if policy.kind == "teacher":
        dim = sum(n for _, n in PRIVILEGED_LAYOUT)
        blocks = [{"name": "privileged", "offset": 0, "size": dim, "frames": 1}]
        return {"dim": dim, "blocks": blocks, "frame": frame_layout(PRIVILEGED_LAYOUT), "history": 0}
    h = int(policy.meta.get("history", 5))
    blocks = [
        {
            "name": "history",
            "offset": 0,
            "size": h * STUDENT_DIM,
            "frames": h,
            "order": "oldest first; the last frame is the current observation; zeros after a reset",
        },
        {"name": "current", "offset": h * STUDENT_DIM, "size": STUDENT_DIM, "frames": 1},
        {"name": "command", "offset": (h + 1) * STUDENT_DIM, "size": 3, "meaning": MEANING["command"]},
    ]
    dim = (h + 1) * STUDENT_DIM + 3
    if policy.clock_obs:  # a clocked student: the gait clock of action.gait_clock after the command
        blocks.append({"name": "clock", "offset": dim, "size": CLOCK_DIM, "meaning": MEANING["phase"]})
        dim += CLOCK_DIM
    return {"dim": dim, "blocks": blocks, "frame": frame_layout(STUDENT_LAYOUT), "history": h}


def action_convention(policy: Policy) -> dict:
    """How an action becomes PD targets on the robot (defaults of :class:`gad.env.config.EnvConfig`)."""
    cfg = policy.clocked(EnvConfig())
    posture = policy.posture
    base = "gait_reference(phase, command)" if policy.action_reference else "default_pose + posture_offset(command)"
    return {
        "size": NUM_JOINTS,
        "joints": list(H1_JOINTS),
        "q_target": f"{base} + scale * clip(action, -clip, clip)",
        "base": "gait_reference" if policy.action_reference else "default_pose",
        "scale": cfg.action_scale,
        "clip": cfg.action_clip,
        "default_pose": list(cfg.default_pose),
        "posture": posture.to_meta() if posture is not None else None,
        "posture_offset": (
            "offsets[k] of the style k whose ranges[style][channel] lies nearest to the command's channel value"
            " (distance 0 inside a range, the first style on ties); 0 when posture is null"
        ),
        "torque": "kp * (q_target - q) - kd * qd (within the H1's effort limits), at every physics step of the control period",
        "kp": list(cfg.kp),
        "kd": list(cfg.kd),
        "control_dt": cfg.dt,
        "gait_clock": {"cycle_time": cfg.rewards.cycle_time, "step_rate": list(cfg.rewards.step_rate)},
    }


def deployment_spec(policy: Policy, fmt: str, exported: Path, checkpoint: str) -> dict:
    """What a deployment must feed the exported actor and do with its output (the ``<out>.json``)."""
    layout = input_layout(policy)
    return {
        "gad_version": version(),
        "checkpoint": str(checkpoint),
        "kind": policy.kind,
        "name": policy.name,
        "format": fmt,
        "file": exported.name,
        "input": {"name": INPUT_NAME, "shape": ["batch", layout["dim"]], "dtype": "float32", **layout},
        "output": {"name": OUTPUT_NAME, "shape": ["batch", NUM_JOINTS], "dtype": "float32", "meaning": "mean action"},
        "action": action_convention(policy),
        "deployable": policy.kind == "student",
    }


def deterministic_actor(policy: Policy):
    """The actor's mean with its input normaliser: ``actor(actor_norm(x))``, as :meth:`ActorCritic.act_mean`."""
    import torch

    return torch.nn.Sequential(policy.ac.actor_norm, policy.ac.actor).eval()


def _write_onnx(module, example, path: Path) -> None:
    import torch

    kw: dict[str, Any] = {"dynamo": False} if "dynamo" in inspect.signature(torch.onnx.export).parameters else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript-based exporter is deprecated; it needs no onnxscript
        torch.onnx.export(
            module, (example,), str(path), input_names=[INPUT_NAME], output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}}, **kw,
        )  # fmt: skip


def _write_torchscript(module, example, path: Path) -> None:
    import torch

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.jit.save(torch.jit.trace(module, example), str(path))


def export_policy(policy: Policy, fmt: str, out: str | Path, checkpoint: str = "") -> tuple[Path, Path]:
    """Write the deterministic actor of ``policy`` to ``out`` in ``fmt`` and its spec to ``<out>.json``."""
    import torch

    if fmt not in FORMATS:
        raise GadError(f"unknown export format {fmt!r}; one of {', '.join(FORMATS)}")
    out = Path(out)
    spec = deployment_spec(policy, fmt, out, checkpoint)
    module = deterministic_actor(policy)
    example = torch.zeros(2, spec["input"]["dim"])
    write = _write_onnx if fmt == "onnx" else _write_torchscript
    try:
        atomic_write(out, lambda tmp: write(module, example, tmp))
    except OSError as e:
        raise GadError(f"{out}: cannot write: {e.strerror or e}") from None
    meta = atomic_write_text(out.with_name(out.name + ".json"), json.dumps(spec, indent=1) + "\n")
    return out, meta


def default_out(checkpoint: str, fmt: str) -> Path:
    """Beside the checkpoint: ``last.pt`` -> ``last.onnx`` / ``last.torchscript.pt``."""
    p = Path(checkpoint)
    return p.with_name(p.name.removesuffix(".pt") + FORMATS[fmt])
