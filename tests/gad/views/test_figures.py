"""Every plot is produced from synthetic data: a non-empty PNG whose axes carry labels."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _labels_of_last_figure(monkeypatch):
    """Capture the labelled axes of the figures the plot functions save."""
    import matplotlib.figure

    seen: list[list[tuple[str, str]]] = []
    real = matplotlib.figure.Figure.savefig

    def spy(self, *a, **k):
        seen.append([(ax.get_xlabel(), ax.get_ylabel() or ax.get_title()) for ax in self.axes])
        return real(self, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    return seen


def _motion():
    from motionkit.robot.motion import RobotMotion
    from motionkit.rotations import yaw_quat

    t = np.arange(300) / 30.0
    v = np.where(t < 5, 0.6, 1.5)
    x = np.concatenate([[0.0], np.cumsum(v[:-1]) / 30.0])
    pos = np.stack([x, np.zeros_like(x), np.full_like(x, 1.0)], -1)
    return RobotMotion(
        30.0, pos, yaw_quat(np.zeros_like(t)), 0.2 * np.sin(t)[:, None] * np.ones(19), contacts=np.ones((300, 2), bool)
    )


def test_velocity_profile_plot(tmp_path, monkeypatch):
    from motionkit.data.segment import SegmentConfig
    from motionkit.views.plots import velocity_profile_plot

    seen = _labels_of_last_figure(monkeypatch)
    p = velocity_profile_plot(_motion(), SegmentConfig(), tmp_path / "profile.png")
    w, h = _png_size(p)
    assert w > 500 and h > 400 and p.stat().st_size > 10_000
    assert all(y for _, y in seen[-1]) and seen[-1][-1][0] == "time (s)"


def test_amp_feature_plot_and_cli(tmp_path, monkeypatch, capsys):
    from motionkit.cli import main
    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.formats import write_motion
    from motionkit.data.segment import SegmentConfig

    seen = _labels_of_last_figure(monkeypatch)
    e = input_entry(write_motion(_motion(), tmp_path / "m.npz"))
    ds = build_dataset([e], SegmentConfig(min_duration_s=1.0), root=tmp_path / "ds")
    assert main(["plot", "features", str(ds.path), "--out", str(tmp_path / "f.png")]) == 0
    assert _png_size(tmp_path / "f.png")[0] > 500 and all(x and y for x, y in seen[-1])
    assert main(["plot", "profile", str(tmp_path / "m.npz"), "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_learning_curves_and_comparison_bars(tmp_path, monkeypatch):
    from gad.rl.logger import RunLogger
    from gad.views.figures import comparison_bars, learning_curves

    seen = _labels_of_last_figure(monkeypatch)
    for name in ("teacher", "gad"):
        log = RunLogger(tmp_path / name, tensorboard=False)
        for i in range(1, 40):
            log.write(
                {
                    "steps": i * 1000,
                    "ep_length": 10.0 * i,
                    "ep_rew_tracking_lin_vel": 0.1 * i,
                    "ep_rew_tracking_ang_vel": 0.05 * i,
                },
                i,
            )
        log.close()
    p = learning_curves({"teacher": tmp_path / "teacher", "gad": tmp_path / "gad"}, tmp_path / "curves.png")
    assert _png_size(p)[0] > 800 and all(x for x, _ in seen[-1])
    res = {
        "Teacher": {"lin_track": 3.0, "ang_track": 2.0, "survival": 900, "energy": 0.01},
        "GAD": {"lin_track": 2.0, "ang_track": 1.8, "survival": 850, "energy": 0.005},
    }
    q = comparison_bars(res, tmp_path / "bars.png", paper={"Teacher": {"lin_track": 7.4}})
    assert _png_size(q)[0] > 800 and all(t for _, t in seen[-1])


def test_comparison_cli_marks_the_papers_values(tmp_path, monkeypatch):
    """``python -m gad.plots compare`` draws the paper's reported numbers beside ours unless --no-paper."""
    import json

    import gad.plots as gp
    import gad.views.figures
    from gad.metrics.comparison import PAPER_RESULTS

    given: list = []
    monkeypatch.setattr(gad.views.figures, "comparison_bars", lambda res, path, paper=None: given.append(paper) or Path(path))
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"gad": {"lin_track": 1.0, "ang_track": 1.0, "survival": 500, "energy": 0.1}}))
    assert gp.main(["compare", str(f), "--out", str(tmp_path / "b.png")]) == 0
    assert gp.main(["compare", str(f), "--out", str(tmp_path / "b.png"), "--no-paper"]) == 0
    assert given == [PAPER_RESULTS, None]
    assert PAPER_RESULTS["gad"]["lin_track"] == 5.485 and PAPER_RESULTS["teacher"]["survival"] == 925.9


def test_a_style_has_one_colour_in_every_plot():
    from motionkit.views.plots import STYLE_COLOURS, style_colour

    assert style_colour("fast") == STYLE_COLOURS[2] and style_colour("turn_left") == style_colour("left")
    assert style_colour("limp") == style_colour("limp") and style_colour("limp") in STYLE_COLOURS
    assert len({style_colour(s) for s in ("slow", "medium", "fast", "back")}) == 4


def test_smoothing_keeps_the_length_of_short_logs():
    import numpy as np

    from gad.views.figures import _smooth

    y = np.array([1.0, np.nan, 3.0])
    assert _smooth(y).shape == (3,) and _smooth(np.arange(50.0)).shape == (50,)


def test_plots_command_errors_are_one_line(tmp_path, capsys):
    import gad.plots as gp

    assert gp.main(["compare", str(tmp_path / "missing.json"), "--out", str(tmp_path / "b.png")]) == 2
    (tmp_path / "bad.json").write_text("{not json")
    assert gp.main(["compare", str(tmp_path / "bad.json"), "--out", str(tmp_path / "b.png")]) == 2
    assert gp.main(["tradeoff", "1:only-two", "--out", str(tmp_path / "t.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("error: ") for line in err)


def test_tradeoff_points_average_the_evaluations_and_leave_the_teacher_out(tmp_path, monkeypatch):
    from gad.views.figures import tradeoff_plot, tradeoff_points

    evs = []
    for k, lin in enumerate((4.0, 5.0)):  # two evaluation seeds of one student
        evs.append(tmp_path / f"e{k}.json")
        evs[-1].write_text(json.dumps({"gad": {"lin_track": lin}}))
    rows = [{"policy": "gad:0", "style": "slow", "g": 0.4}, {"policy": "teacher", "style": "slow", "g": 0.0}]
    (tmp_path / "s.json").write_text(json.dumps({"rows": rows}))
    (tmp_path / "e2.json").write_text(json.dumps({"gad": {"lin_track": 5.5}}))
    pts = tradeoff_points([f"2:{evs[0]},{evs[1]}:{tmp_path / 's.json'}", f"0:{tmp_path / 'e2.json'}:{tmp_path / 's.json'}"])
    assert [p["w_dataset"] for p in pts] == [0.0, 2.0]  # sorted by weight
    assert pts[1]["lin_track"] == pytest.approx(4.5) and pts[1]["g"] == {"slow": 0.4}
    seen = _labels_of_last_figure(monkeypatch)
    assert _png_size(tradeoff_plot(pts, tmp_path / "t.png"))[0] > 100
    assert all(x and y for x, y in seen[-1])


def test_tradeoff_tracking_relative_to_the_teacher_and_seeds_averaged_per_weight(tmp_path):
    from gad.views.figures import _by_weight, tradeoff_points

    def ev(name, lin):
        (tmp_path / name).write_text(json.dumps({"x": {"lin_track": lin}}))
        return str(tmp_path / name)

    def style(name, g):
        (tmp_path / name).write_text(json.dumps({"rows": [{"policy": "gad:0", "style": "slow", "g": g}]}))
        return str(tmp_path / name)

    teacher = f"{ev('t1.json', 4.0)},{ev('t2.json', 6.0)}"  # mean 5.0
    specs = [f"1.5:{ev('a.json', 4.0)}:{style('sa.json', 0.6)}", f"1.5:{ev('b.json', 3.0)}:{style('sb.json', 0.4)}"]
    specs.append(f"0:{ev('c.json', 5.0)}:{style('sc.json', 0.2)}")
    pts = tradeoff_points(specs, teacher)
    assert [p["lin_track"] for p in pts] == pytest.approx([1.0, 0.8, 0.6]) and all(p["relative"] for p in pts)
    mean = _by_weight(pts)
    assert [m["w_dataset"] for m in mean] == [0.0, 1.5] and [m["n"] for m in mean] == [1, 2]
    assert mean[1]["lin_track"] == pytest.approx(0.7) and mean[1]["g"]["slow"] == pytest.approx(0.5)
    assert tradeoff_points(specs[2:])[0]["lin_track"] == pytest.approx(5.0)  # without a teacher: absolute
