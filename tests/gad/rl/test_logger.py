"""The run logger: CSV always, TensorBoard events the way TensorBoard reads them, W&B when configured."""

from __future__ import annotations

import math
import sys
import types

import pytest

from gad.rl.logger import RunLogger, read_log

ROW = {"steps": 1000, "ep_rew_tracking_lin_vel": 0.5, "d_teacher_score": 0.2, "steps_per_s": 9000.0, "kl": math.nan}


def test_tensorboard_events_hold_every_finite_number(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    log = RunLogger(tmp_path)
    for i in (1, 2):
        log.write({**ROW, "steps": 1000 * i}, 1000 * i)
    log.close()
    acc = EventAccumulator(str(tmp_path / "tb"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"Episode_Reward/tracking_lin_vel", "Discriminator/teacher_score", "Perf/steps_per_s"} <= tags
    assert "Train/kl" not in tags  # NaN is not written
    assert [e.step for e in acc.Scalars("Episode_Reward/tracking_lin_vel")] == [1000, 2000]
    assert read_log(tmp_path / "log.csv")["steps"] == [1000.0, 2000.0]


def test_wandb_gets_the_rows_only_when_a_project_is_set(tmp_path, monkeypatch):
    calls: list = []

    class Run:
        def log(self, data, step):
            calls.append(("log", data, step))

        def finish(self):
            calls.append(("finish",))

    fake = types.SimpleNamespace(init=lambda **kw: calls.append(("init", kw)) or Run())
    monkeypatch.setitem(sys.modules, "wandb", fake)
    monkeypatch.delenv("WANDB_PROJECT", raising=False)
    RunLogger(tmp_path / "off", tensorboard=False).write(ROW, 1000)
    assert calls == []
    monkeypatch.setenv("WANDB_PROJECT", "gad-test")
    log = RunLogger(tmp_path / "on", tensorboard=False)
    log.write(ROW, 1000)
    log.close()
    assert calls[0][0] == "init" and calls[0][1]["project"] == "gad-test" and calls[0][1]["name"] == "on"
    assert calls[1] == ("log", _tb_rows(), 1000)
    assert calls[-1] == ("finish",)


def _tb_rows() -> dict:
    from gad.rl.logger import _tb_name

    return {_tb_name(k): v for k, v in ROW.items() if math.isfinite(v)}


def test_console_row_leaves_out_what_a_run_does_not_log_and_shows_the_eta(capsys):
    from gad.rl.logger import print_row

    print_row({"iteration": 7, "steps_per_s": 1234.0, "mean_reward": 0.5, "cmd_vx_hi": float("nan"), "lr": 1e-4, "eta_s": 3725.0})
    out = capsys.readouterr().out
    assert "vx<=" not in out and "nan" not in out and "lr 1.0e-04" in out and "eta 1:02:05" in out
    print_row({"iteration": 8, "steps_per_s": 1.0, "mean_reward": 0.0, "cmd_vx_hi": 1.5})
    assert "vx<= 1.50" in capsys.readouterr().out
