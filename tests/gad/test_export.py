"""gad.export: the exported actor (ONNX, TorchScript) acts as the checkpoint does, and its JSON describes the env."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from gad.checkpoint import CADENCE_TEACHER, PRETRAINED_TEACHER
from gad.export import main
from gad.policy import Policy, load_policy

TEACHER = PRETRAINED_TEACHER


def _train_tiny(root: Path, dataset: Path, teacher: Path, **kw) -> Path:
    """A 1-iteration GAD student of ``teacher`` on the two-style dataset (style posture on); ``kw``: StudentConfig."""
    import dataclasses

    from gad.distill.student import StudentConfig, train_student
    from gad.distill.teacher_data import TeacherDataConfig
    from gad.env import EnvConfig
    from gad.rl.run_config import RunConfig

    cfg = StudentConfig(
        env=EnvConfig(num_envs=4),
        run=RunConfig(iterations=1, steps_per_env=8, log_dir=str(root), stage2="never"),
        teacher_data=TeacherDataConfig(num_envs=4, steps_per_iter=8, prefill_steps=10, warmup_s=0.05),
        clips=("slow", "fast"),
        **kw,
    )
    small = {"batch_size": 16, "hidden": (32,)}
    cfg = dataclasses.replace(
        cfg, disc=dataclasses.replace(cfg.disc, **small), dataset_disc=dataclasses.replace(cfg.dataset_disc, **small)
    )
    train_student(cfg, teacher=str(teacher), dataset=str(dataset))
    return root / "last.pt"


@pytest.fixture(scope="module")
def tiny_student(tmp_path_factory, two_style_dataset) -> Path:
    """A 1-iteration GAD student of the committed teacher."""
    return _train_tiny(tmp_path_factory.mktemp("student"), two_style_dataset, TEACHER)


@pytest.fixture(scope="module")
def clocked_student(tmp_path_factory, two_style_dataset) -> Path:
    """A 1-iteration GAD student of the cadence teacher that reads the gait clock."""
    return _train_tiny(tmp_path_factory.mktemp("clocked"), two_style_dataset, CADENCE_TEACHER, clock_obs=True)


def _recorded(policy: Policy, steps: int = 8) -> tuple[list, np.ndarray, np.ndarray]:
    """(observations, actor inputs (steps * 2, D) float32, mean actions) of a short noiseless rollout of 2 envs."""
    from dataclasses import replace

    from gad.env import EnvConfig, H1Env
    from gad.env.commands import fixed_sampler

    base = EnvConfig()
    cfg = policy.env_config(EnvConfig(
        num_envs=2, seed=3, random_start_step=False, randomization=replace(base.randomization, obs_noise=0.0),
    ))  # fmt: skip
    env = H1Env(cfg, fixed_sampler((0.6, 0.0, 0.0)), posture=policy.posture)
    obs, inputs, actions = [], [], []
    for _ in range(steps):
        o = env.obs
        obs.append((o, env.qpos[:, 7:].copy(), env.commands.copy()))
        inputs.append(policy.inputs(o).numpy())
        actions.append(policy.act(o))
        env.step(actions[-1])
    return obs, np.concatenate(inputs).astype(np.float32), np.concatenate(actions)


def _run_onnx(path: Path, x: np.ndarray) -> np.ndarray:
    import onnx
    import onnxruntime as ort

    onnx.checker.check_model(onnx.load(str(path)))
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(["action"], {"obs": x})[0]


def _run_torchscript(path: Path, x: np.ndarray) -> np.ndarray:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit is deprecated in recent torch, still loads
        m = torch.jit.load(str(path))
    with torch.no_grad():
        return m(torch.from_numpy(x)).numpy()


@pytest.mark.parametrize("fmt", ["onnx", "torchscript"])
@pytest.mark.parametrize("which", ["teacher", "student"])
def test_exported_actor_matches_the_policy(which, fmt, tiny_student, tmp_path, capsys):
    ckpt = TEACHER if which == "teacher" else tiny_student
    out = tmp_path / ("actor.onnx" if fmt == "onnx" else "actor.ts")
    assert main([str(ckpt), "--format", fmt, "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    policy = load_policy(str(ckpt))
    _, x, expected = _recorded(policy)
    run = _run_onnx if fmt == "onnx" else _run_torchscript
    got = run(out, x)
    assert got.shape == expected.shape == (len(x), 19)
    assert np.abs(got - expected).max() <= 1e-5
    assert np.abs(run(out, x[:1]) - expected[:1]).max() <= 1e-5  # any batch size
    # the normaliser is inside the graph: the bare actor on the raw input acts differently
    with torch.no_grad():
        bare = policy.ac.actor(torch.from_numpy(x)).numpy()
    assert np.abs(bare - expected).max() > 1e-3
    spec = json.loads(out.with_name(out.name + ".json").read_text())
    assert spec["format"] == fmt and spec["kind"] == which and spec["input"]["dim"] == x.shape[1]


def test_student_spec_describes_the_env_observation_and_action(tiny_student, tmp_path):
    from gad.distill.posture import StylePosture
    from gad.env.config import EnvConfig
    from gad.env.observations import STUDENT_DIM, STUDENT_LAYOUT, student_obs
    from motionkit.robot.h1 import H1_JOINTS

    out = tmp_path / "s.onnx"
    assert main([str(tiny_student), "--out", str(out)]) == 0
    spec = json.loads((tmp_path / "s.onnx.json").read_text())
    policy = load_policy(str(tiny_student))
    h = int(policy.meta["history"])
    inp, act = spec["input"], spec["action"]
    assert inp["history"] == h and inp["dim"] == (h + 1) * STUDENT_DIM + 3
    assert [(b["name"], b["offset"], b["size"]) for b in inp["blocks"]] == [
        ("history", 0, h * STUDENT_DIM),
        ("current", h * STUDENT_DIM, STUDENT_DIM),
        ("command", (h + 1) * STUDENT_DIM, 3),
    ]
    assert [(c["name"], c["size"]) for c in inp["frame"]] == list(STUDENT_LAYOUT)
    ones = [np.ones((1, n)) for n in (3, 19, 19, 19, 3, 2)]
    scaled = student_obs(*ones)[0]  # each channel of an all-ones reading is its scale
    for c in inp["frame"]:
        assert scaled[c["offset"] : c["offset"] + c["size"]] == pytest.approx(c["scale"])
    assert act["joints"] == list(H1_JOINTS) and spec["deployable"] is True
    cfg = EnvConfig()
    assert act["default_pose"] == list(cfg.default_pose) and act["scale"] == cfg.action_scale and act["base"] == "default_pose"
    assert act["gait_clock"] == policy.meta["gait_clock"]  # the clock the checkpoint was trained on
    assert policy.posture is not None and act["posture"] == policy.posture.to_meta()
    # the layout read back from recorded inputs: history oldest first ending in the current frame, the command last,
    # and the observed joint positions are q - default_pose - posture offset of the command's style
    posture = StylePosture.from_meta(act["posture"])
    obs, x, _ = _recorded(policy, steps=4)
    (o, q, command), row = obs[-1], x[-2:]
    cur = row[:, h * STUDENT_DIM : (h + 1) * STUDENT_DIM]
    assert np.allclose(cur, o.student.numpy()) and np.allclose(row[:, (h - 1) * STUDENT_DIM : h * STUDENT_DIM], cur)
    assert np.allclose(row[:, -3:], command)
    jp = next(c for c in inp["frame"] if c["name"] == "joint_pos")
    offset = posture(command)
    assert np.abs(offset).max() > 1e-3  # the posture moves the arms: the check below tells it apart
    expected = q - np.asarray(act["default_pose"]) - offset
    assert np.allclose(cur[:, jp["offset"] : jp["offset"] + jp["size"]], expected, atol=1e-5)


def test_teacher_spec_names_its_privileged_input_and_gait_reference_base(tmp_path):
    from gad.env.observations import PRIVILEGED_DIM, PRIVILEGED_LAYOUT

    assert main([str(TEACHER), "--format", "torchscript", "--out", str(tmp_path / "t.ts")]) == 0
    spec = json.loads((tmp_path / "t.ts.json").read_text())
    assert spec["input"]["dim"] == PRIVILEGED_DIM and spec["input"]["history"] == 0
    assert [(c["name"], c["size"]) for c in spec["input"]["frame"]] == list(PRIVILEGED_LAYOUT)
    assert spec["action"]["base"] == "gait_reference" and spec["action"]["posture"] is None
    assert spec["deployable"] is False


def test_default_out_is_beside_the_checkpoint(tmp_path):
    import shutil

    ck = tmp_path / "last.pt"
    shutil.copy(TEACHER, ck)
    assert main([str(ck)]) == 0
    assert (tmp_path / "last.onnx").is_file() and (tmp_path / "last.onnx.json").is_file()


@pytest.mark.parametrize("setup", ["text", "missing", "overwrite"])
def test_bad_input_is_one_line_and_exit_code_2(setup, tmp_path, capsys):
    p = tmp_path / "x.pt"
    args = [str(p)]
    if setup == "text":
        p.write_text("not a checkpoint\n")
    elif setup == "overwrite":
        p.write_bytes(TEACHER.read_bytes())
        args += ["--out", str(p)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.onnx").exists()


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    from importlib.metadata import version

    assert capsys.readouterr().out.strip() == f"gad {version('motionkit')}"


def test_the_command_offers_every_export_format():
    import gad.export
    from gad.deployment import FORMATS

    assert gad.export.EXPORT_FORMATS == tuple(FORMATS)


def test_a_clocked_students_export_feeds_the_gait_clock_after_the_command(clocked_student, tmp_path):
    from gad.env.observations import STUDENT_DIM, clock_features

    out = tmp_path / "c.onnx"
    assert main([str(clocked_student), "--out", str(out)]) == 0
    spec = json.loads((tmp_path / "c.onnx.json").read_text())
    policy = load_policy(str(clocked_student))
    h = int(policy.meta["history"])
    assert policy.clock_obs and spec["input"]["dim"] == (h + 1) * STUDENT_DIM + 5
    clock = spec["input"]["blocks"][-1]
    assert (clock["name"], clock["offset"], clock["size"]) == ("clock", (h + 1) * STUDENT_DIM + 3, 2)
    assert spec["action"]["gait_clock"]["step_rate"] == policy.meta["gait_clock"]["step_rate"] != [0.0, 0.0]
    obs, x, expected = _recorded(policy, steps=6)
    assert np.abs(_run_onnx(out, x) - expected).max() <= 1e-5
    # the clock block is the env's phase: steps of dt at the cadence clock's rate for the command's vx
    a, b = spec["action"]["gait_clock"]["step_rate"]
    dt = spec["action"]["control_dt"]
    phase = np.arange(6) * dt * (a + b * 0.6) / 2.0  # from 0 at the reset
    assert np.allclose(x[::2, -2:], clock_features(phase), atol=1e-5)
    assert np.allclose(x[:, -5:-2], np.concatenate([o[2] for o in obs]))
