"""gad.play: a short walk of the committed teacher recorded, schedules switching the command on time, one-line errors."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from gl_probe import GL_MISSING

from gad.checkpoint import PRETRAINED_TEACHER
from gad.play import main
from gad.policy import Policy, load_policy
from gad.views.playback import Schedule, load_schedule, parse_command, play

TEACHER = PRETRAINED_TEACHER


@pytest.fixture(scope="module")
def teacher() -> Policy:
    return load_policy(str(TEACHER))


def test_short_play_writes_the_recording_and_prints_speed_survival_and_how_to_open(tmp_path, capsys):
    assert main([str(TEACHER), "--command", "1.0,0,0", "--steps", "20", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rrd = (tmp_path / "teacher.rrd").resolve()
    assert rrd.is_file() and rrd.stat().st_size > 10_000
    assert re.search(r"survived \d+/20 steps", out) and re.search(r"walked [+-]\d+\.\d\d m/s forward", out)
    assert f"wrote {rrd}" in out and f"open with: rerun {rrd}" in out and f"rerun --web-viewer {rrd}" in out
    assert not (tmp_path / "teacher.mp4").exists()


def test_schedule_switches_the_command_at_its_time(teacher):
    s = Schedule((0.0, 0.2), ((1.0, 0.0, 0.0), (0.3, 0.0, 0.5)))
    played = play(teacher, s, steps=20)
    assert played.survived == 20 and played.motion.num_frames == 20
    switch = int(round(0.2 / played.dt))  # step 10: the first whose observation carries the new command
    assert np.allclose(played.commands[:switch], [1.0, 0.0, 0.0])
    assert np.allclose(played.commands[switch:], [0.3, 0.0, 0.5])


def test_schedule_file_from_the_command_line(tmp_path, capsys):
    f = tmp_path / "s.json"
    f.write_text(json.dumps([{"t": 0.2, "command": [0.5, 0, 0]}, {"t": 0.3, "command": [0, 0, 0.5]}]))
    assert main([str(TEACHER), "--command", "1.0,0,0", "--schedule", str(f), "--steps", "20", "--out", str(tmp_path)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if " s  command " in ln]
    assert [re.search(r"command \(([^)]*)\)", ln).group(1) for ln in lines] == [  # type: ignore[union-attr]
        "+1.00, +0.00, +0.00",
        "+0.50, +0.00, +0.00",
        "+0.00, +0.00, +0.50",
    ]
    assert lines[0].split()[0] == "0.00-" and lines[1].split()[0] == "0.20-" and lines[2].split()[0] == "0.30-"
    sch = load_schedule(f, (1.0, 0.0, 0.0))
    assert sch.times == (0.0, 0.2, 0.3) and sch.at(0.25).tolist() == [0.5, 0.0, 0.0] and sch.at(0.0)[0] == 1.0


def test_play_takes_actions_around_the_policys_style_posture(teacher):
    from gad.distill.posture import StylePosture
    from gad.distill.styles import StyleTable
    from motionkit.robot.h1 import joint_ids

    shoulder = joint_ids("left_shoulder_roll", "right_shoulder_roll")
    offsets = np.zeros((1, 19))
    offsets[0, shoulder] = [0.6, -0.6]
    posture = StylePosture(StyleTable(("walk",), "vx", {"walk": {"vx": (0.0, 2.0)}}), offsets)

    class Posed(Policy):
        @property
        def posture(self) -> StylePosture | None:
            return posture

    posed = play(Posed(teacher.ac, teacher.kind, teacher.meta), Schedule.constant((0.5, 0.0, 0.0)), steps=3)
    plain = play(teacher, Schedule.constant((0.5, 0.0, 0.0)), steps=3)
    arms = posed.motion.joint_pos[:, shoulder] - plain.motion.joint_pos[:, shoulder]
    assert np.all(arms[:, 0] > 0.3) and np.all(arms[:, 1] < -0.3)


@pytest.mark.parametrize("command", ["1.0,0", "fast,0,0", "nan,0,0", "1,2,3,4"])
def test_bad_command_is_one_line_and_exit_code_2(command, tmp_path, capsys):
    assert main([str(TEACHER), "--command", command, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --command") and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())
    with pytest.raises(Exception, match="vx,vy,wz"):
        parse_command(command)


@pytest.mark.parametrize(
    "text",
    ["{not json", "[]", '[{"t": -1, "command": [1, 0, 0]}]', '[{"t": 1, "command": [1, 0]}]', '[{"t": 1}, {"t": 1}]'],
)
def test_bad_schedule_is_one_line_and_exit_code_2(text, tmp_path, capsys):
    f = tmp_path / "s.json"
    f.write_text(text)
    assert main([str(TEACHER), "--schedule", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {f}") and len(err.strip().splitlines()) == 1


def test_non_checkpoint_is_one_line_and_exit_code_2(tmp_path, capsys):
    (tmp_path / "x.pt").write_text("hello")
    assert main([str(tmp_path / "x.pt"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "checkpoint" in err and len(err.strip().splitlines()) == 1


@pytest.mark.skipif(GL_MISSING is not None, reason=str(GL_MISSING))
def test_video_is_an_mp4_of_every_frame(tmp_path, capsys):
    assert main([str(TEACHER), "--steps", "5", "--out", str(tmp_path), "--video"]) == 0
    mp4 = (tmp_path / "teacher.mp4").resolve()
    data = mp4.read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 1000
    assert f"wrote {mp4} (5 frames at 50 fps)" in capsys.readouterr().out
