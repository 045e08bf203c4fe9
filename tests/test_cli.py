"""Command-line conventions shared by motionkit and gad: ``--version``, one clear line for a bad input."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import version

import pytest


def test_motionkit_version(capsys):
    from motionkit.cli import main

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"motionkit {version('motionkit')}"


@pytest.mark.parametrize("module", ["gad.train", "gad.evaluate", "gad.export", "gad.play", "gad.showcase"])
def test_gad_commands_print_their_version(module, capsys):
    import importlib

    with pytest.raises(SystemExit) as e:
        importlib.import_module(module).main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"gad {version('motionkit')}"


def test_gad_train_teacher_version():
    r = subprocess.run([sys.executable, "-m", "gad.train", "teacher", "--version"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"gad {version('motionkit')}"


def test_version_falls_back_to_the_source_trees_version(monkeypatch):
    from importlib import metadata

    import motionkit
    from gad.argtypes import version as gad_version
    from motionkit.cli.argtypes import version as motionkit_version

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    monkeypatch.setattr(motionkit, "__version__", "9.9.9")
    assert gad_version() == "9.9.9" and motionkit_version() == "9.9.9"


def test_evaluate_checks_the_source_against_the_recorded_take(tmp_path, capsys):
    from motionkit.cli import main
    from motionkit.data.formats import write_motion
    from motionkit.retarget import retarget
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    take = write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(duration=1.5))
    other = write_gait_bvh(tmp_path / "other.bvh", GaitConfig(duration=1.5, speed=0.5))
    motion = write_motion(retarget(load_bvh(take)), tmp_path / "walk.npz")
    assert main(["evaluate", str(motion), "--source", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not the take" in err and "walk.bvh" in err
    assert main(["evaluate", str(motion), "--source", str(other), "--any-source", "--json"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(motion), "--json"]) == 0  # the recorded take by default
    captured = capsys.readouterr()
    assert "recorded in the motion" in captured.err and "keypoint_err_all_m" in captured.out


@pytest.mark.parametrize(
    ("content", "args", "expected"),
    [
        (b"hello", ["info"], "not a BVH file"),
        (bytes(range(256)) * 2, ["evaluate"], "not a text CSV"),
        ("\n".join([",".join(["0"] * 26)] * 3).encode(), ["evaluate"], "zero root quaternion"),
        ("\n".join([",".join(["1e30"] + ["0"] * 5 + ["1"] + ["0"] * 19)] * 3).encode(), ["evaluate"], "beyond"),
        (b"", ["config", "show", "--set", "contact.nope=1"], "--set contact.nope: contact: unknown key(s) ['nope']"),
    ],
)
def test_bad_inputs_are_one_clear_line(tmp_path, capsys, content, args, expected):
    from motionkit.cli import main

    f = tmp_path / ("take.bvh" if args == ["info"] else "take.csv")
    f.write_bytes(content)
    argv = args if args[0] == "config" else [*args, str(f)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err


def test_gad_console_scripts_point_at_the_module_mains():
    from importlib.metadata import entry_points

    scripts = {e.name: e for e in entry_points(group="console_scripts") if e.name.startswith("gad-")}
    assert {"gad-train", "gad-evaluate", "gad-compare", "gad-play", "gad-export"} <= set(scripts)
    import gad.train

    assert scripts["gad-train"].load() is gad.train.main


def test_human_readable_output_has_no_python_reprs(tmp_path, capsys):
    from motionkit.cli import main
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    bvh = tmp_path / "walk.bvh"
    bvh.write_text(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(duration=1.0)).read_text().replace("Hips", "Pelvis_x"))
    assert main(["info", str(bvh)]) == 0
    out = capsys.readouterr().out
    assert "{" not in out and "inferred inferred" not in out and "root_speed_mps             mean " in out
    assert main(["retarget", str(bvh), "--out", str(tmp_path / "rt")]) == 0
    assert main(["segment", str(tmp_path / "rt"), "--root", str(tmp_path / "ds")]) in (0, 2)
    capsys.readouterr()
    assert main(["evaluate", str(tmp_path / "rt" / "walk.npz")]) == 0
    frames = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("frames"))
    assert frames.split()[1].isdigit()


def _one_error_line(capsys, expected: str) -> None:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["config", "show", "--preset", "nope"], "unknown preset 'nope'"),
        (["synth", "{tmp}/w.bvh", "--duration", "0"], "must be positive"),
        (["synth", "{tmp}/w.bvh", "--duration", "0.01"], "at least 2 frames"),
        (["render", "{tmp}/m.npz", "--out", "{tmp}/m.png", "--frames", "0"], "must be positive"),
        (["segment", "{tmp}/m.npz", "--fps", "0"], "must be positive"),
        (["segment", "{tmp}/m.npz", "--config", "{tmp}/missing.toml"], "missing.toml"),
    ],
)
def test_user_errors_of_the_motionkit_commands_are_one_line(tmp_path, capsys, argv, expected):
    from motionkit.cli import main

    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse refuses a bad value itself, with its usage line before the error
        rc = int(e.code or 0)
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and expected in err[-1] and err[-1].startswith("motionkit ")
        return
    assert rc == 2
    _one_error_line(capsys, expected)


@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ("run.stage2=bogus", "run.stage2 must be one of"),
        ("env.backend=gpu", "env.backend must be one of"),
        ("env.rewards.form=x", "rewards.form must be one of"),
        ("disc.form=y", "discriminator form 'y'"),
        ("method=zz", "method must be one of"),
        ('style_posture=["left_elbo"]', "unknown H1 joint(s) ['left_elbo']"),
    ],
)
def test_a_bad_config_value_is_one_line_before_training(tmp_path, capsys, setting, expected):
    import gad.train

    assert gad.train.main(["--log-dir", str(tmp_path / "run"), "--set", setting]) == 2
    _one_error_line(capsys, expected)
    assert not (tmp_path / "run").exists()


def test_an_unknown_reward_term_is_one_line(tmp_path, capsys):
    import gad.train

    argv = [
        "teacher",
        "--envs",
        "2",
        "--iterations",
        "1",
        "--log-dir",
        str(tmp_path / "t"),
        "--set",
        "env.rewards.stage1={nope=1.0}",
    ]
    assert gad.train.main(argv) == 2
    _one_error_line(capsys, "unknown reward terms ['nope']")


def test_the_mjx_backend_without_jax_is_one_line(tmp_path, capsys):
    import importlib.util

    import gad.train

    if importlib.util.find_spec("jax") is not None:
        pytest.skip("jax is installed: the MJX backend loads")
    argv = ["teacher", "--envs", "2", "--iterations", "1", "--backend", "mjx", "--log-dir", str(tmp_path / "t")]
    assert gad.train.main(argv) == 2
    _one_error_line(capsys, "the MJX backend needs the gad[gpu] extra")
