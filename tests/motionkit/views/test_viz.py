"""Rerun recordings read back with Rerun's own reader; PNG rendering."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from gl_probe import GL_MISSING

rr = pytest.importorskip("rerun")


def _motions(tmp_path):
    from motionkit.retarget import preset_for, retarget
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    src = load_bvh(write_gait_bvh(tmp_path / "g.bvh", GaitConfig(duration=2.0)))
    r = retarget(src, dataclasses.replace(preset_for("lafan1"), skip_tpose=False))
    return src, r


def _chunks(path):
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        reader = RrdReader(str(path))
        rec = reader.stream(store=reader.recordings()[0]).to_chunks()
        bp = reader.stream(store=reader.blueprints()[0]).to_chunks()
    return rec, bp


def test_recording_round_trip(tmp_path):
    from motionkit.views.viz import _robot_geoms, record

    src, r = _motions(tmp_path)
    res = record(tmp_path / "clip.rrd", source=src, retargeted=r, rollout=r)
    assert res["views"] == ["source", "retargeted", "policy"]
    rec, bp = _chunks(tmp_path / "clip.rrd")
    paths = {str(c.entity_path) for c in rec}
    for p in (
        "/source/skeleton/joints",
        "/source/skeleton/bones",
        "/retargeted/pelvis",
        "/policy/pelvis",
        "/plots/velocity/retargeted/vx",
    ):
        assert p in paths
    rows = {}
    for c in rec:
        b = c.to_record_batch()
        if "frame" in b.schema.names:  # temporal chunks only (static styling has no timeline)
            rows[str(c.entity_path)] = rows.get(str(c.entity_path), 0) + b.num_rows
    assert rows["/source/skeleton/joints"] == src.num_frames
    assert rows["/retargeted/pelvis"] == r.num_frames
    # a sample transform equals the clip's FK
    from motionkit.robot.h1 import load_h1

    h1 = load_h1(visual=True)  # the meshes the view draws
    g, *_ = _robot_geoms(h1)[3]
    name = f"/retargeted/robot/geom_{g:02d}"
    batch = [c for c in rec if str(c.entity_path) == name and "Transform3D:translation" in c.to_record_batch().schema.names][
        0
    ].to_record_batch()
    tr = np.array(batch.column("Transform3D:translation").to_pylist()[7][0])
    frame = batch.column("frame").to_pylist()[7]
    d = mujoco.MjData(h1.model)
    d.qpos[:] = r.qpos()[frame]
    mujoco.mj_kinematics(h1.model, d)
    np.testing.assert_allclose(tr, d.geom_xpos[g], atol=1e-5)
    blueprint_text = " ".join(str(c.to_record_batch()) for c in bp)
    assert blueprint_text.count("3D") >= 3 or blueprint_text.count("Spatial3D") >= 1
    assert "source" in blueprint_text and "retargeted" in blueprint_text and "policy" in blueprint_text


def test_subset_and_missing_input(tmp_path):
    from motionkit.errors import MotionkitError
    from motionkit.views.viz import record

    src, r = _motions(tmp_path)
    assert record(tmp_path / "s.rrd", source=src)["views"] == ["source"]
    with pytest.raises(MotionkitError):
        record(tmp_path / "none.rrd")


@pytest.mark.skipif(GL_MISSING is not None, reason=str(GL_MISSING))
def test_png_render_differs_between_frames(tmp_path):
    from motionkit.views.render import png_bytes, render_frames

    _, r = _motions(tmp_path)
    a, b = render_frames(r, [0, r.num_frames - 1], width=96, height=120)
    assert a.shape == (120, 96, 3) and a.std() > 1.0
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 0.5
    data = png_bytes(a)
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 500


def test_view_render_synth_urdf_commands(tmp_path, capsys):
    from motionkit.cli import main

    assert main(["synth", str(tmp_path / "g.bvh"), "--speed", "1.0", "--duration", "2.0"]) == 0
    assert main(["retarget", str(tmp_path / "g.bvh"), "--out", str(tmp_path / "out")]) == 0
    assert (
        main(["view", str(tmp_path / "out" / "g.npz"), "--source", str(tmp_path / "g.bvh"), "--out", str(tmp_path / "v.rrd")])
        == 0
    )
    assert (tmp_path / "v.rrd").stat().st_size > 10_000
    assert main(["urdf", str(tmp_path / "h1.urdf")]) == 0
    assert "<robot" in (tmp_path / "h1.urdf").read_text()
    if GL_MISSING is not None:
        pytest.skip(GL_MISSING)
    rc = main(["render", str(tmp_path / "out" / "g.npz"), "--out", str(tmp_path / "g.png"), "--frames", "2"])
    assert rc == 0 and (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.skipif(GL_MISSING is not None, reason=str(GL_MISSING))
def test_render_writes_an_mp4_of_every_frame(tmp_path, capsys):
    from motionkit.cli import main

    motion = _rrd_of_a_motion(tmp_path)
    assert main(["render", str(motion), "--out", str(tmp_path / "m.mp4")]) == 0
    data = (tmp_path / "m.mp4").read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 1000
    assert main(["render", str(motion), "--video", "--out", str(tmp_path / "videos")]) == 0
    assert (tmp_path / "videos" / "m.mp4").read_bytes()[4:8] == b"ftyp"


def _rrd_of_a_motion(tmp_path):
    from motionkit.data.formats import write_motion
    from motionkit.robot.motion import RobotMotion
    from motionkit.rotations import yaw_quat

    n = 20
    m = RobotMotion(50.0, np.tile([0.0, 0.0, 1.0], (n, 1)), yaw_quat(np.zeros(n)), np.zeros((n, 19)))
    return write_motion(m, tmp_path / "m.npz")


def test_view_prints_the_recordings_absolute_path_and_how_to_open_it(tmp_path, capsys, monkeypatch):
    from motionkit.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["view", str(_rrd_of_a_motion(tmp_path)), "--out", "rec.rrd"]) == 0
    out = capsys.readouterr().out
    rrd = (tmp_path / "rec.rrd").resolve()
    assert rrd.is_file() and f"wrote {rrd} (" in out
    assert f"open with: rerun {rrd}" in out and f"rerun --web-viewer {rrd}" in out


def test_view_without_a_display_says_how_to_open_the_recording(tmp_path, capsys, monkeypatch):
    import subprocess
    import sys

    from motionkit.cli import main

    rrd = tmp_path / "r.rrd"
    rrd.write_bytes(b"RRF2")
    calls = []
    monkeypatch.setattr(subprocess, "call", lambda cmd: calls.append(cmd) or 0)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["view", str(rrd)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no display" in err
    assert f"rerun --web-viewer {rrd}" in err and f"run `rerun {rrd}`" in err
    assert calls == []
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")  # with a display the viewer is started
    assert main(["view", str(rrd)]) == 0
    assert calls and calls[0][-1] == str(rrd)


def test_render_without_offscreen_gl_is_one_line(tmp_path, capsys, monkeypatch):
    from motionkit.cli import main

    assert main(["synth", str(tmp_path / "g.bvh"), "--duration", "1.0"]) == 0
    assert main(["retarget", str(tmp_path / "g.bvh"), "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()

    def no_gl(*args, **kwargs):
        raise RuntimeError("gladLoadGL error")

    monkeypatch.setattr(mujoco, "Renderer", no_gl)
    assert main(["render", str(tmp_path / "out" / "g.npz"), "--out", str(tmp_path / "g.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot render offscreen (RuntimeError: gladLoadGL error)" in err and "MUJOCO_GL" in err
    assert not (tmp_path / "g.png").exists()
