"""The dataset contract: golden on-disk format, typed reader, strict id resolution, and the behaviours
that one-line mutations of the dataset code used to break silently (each test names the mutation it kills)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motionkit.data.catalog import DEFAULT_ROOT, dataset_root, list_datasets
from motionkit.data.dataset import build_dataset, input_entry, load_dataset
from motionkit.data.dataset_info import DatasetInfo
from motionkit.data.features import motion_features, resample, transitions
from motionkit.data.formats import write_motion
from motionkit.data.segment import SegmentConfig, StyleBin, segment_motion
from motionkit.errors import DatasetError
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import yaw_quat

GOLDEN = Path(__file__).parent / "golden"
FPS = 30.0


def _walk(vx: float, seconds: float = 5.0, vy: float = 0.0, wz: float = 0.0, contacts=None) -> RobotMotion:
    n = int(round(seconds * FPS))
    t = np.arange(n) / FPS
    yaw = wz * t
    vw = np.stack([vx * np.cos(yaw) - vy * np.sin(yaw), vx * np.sin(yaw) + vy * np.cos(yaw)], -1)
    xy = np.concatenate([[[0.0, 0.0]], np.cumsum(vw[:-1], 0) / FPS])
    pos = np.concatenate([xy, np.full((n, 1), 1.0)], 1)
    joints = 0.3 * np.sin(2 * np.pi * 1.2 * t)[:, None] * np.linspace(0.2, 1.0, 19)
    c = np.ones((n, 2), bool) if contacts is None else contacts
    return RobotMotion(FPS, pos, yaw_quat(yaw), joints, contacts=c, valid=np.ones(n, bool))


def _entries(tmp_path: Path, specs: dict[str, dict]) -> list:
    out = []
    for name, kw in specs.items():
        out.append(input_entry(write_motion(_walk(**kw), tmp_path / "in" / f"{name}.npz")))
    return out


FOUR = {"slow": {"vx": 0.6}, "medium": {"vx": 1.5}, "fast": {"vx": 3.0}, "back": {"vx": -0.7}}


def _shape_of(x):
    """A manifest's structure: keys and value types, with numbers, hashes and names abstracted."""
    if isinstance(x, dict):
        return {k: _shape_of(v) for k, v in sorted(x.items())}
    if isinstance(x, list):
        return [_shape_of(x[0])] if x else []
    return type(x).__name__


def test_golden_manifest_structure(tmp_path):
    """An accidental change of the on-disk format (a key renamed, moved or retyped) fails here.
    To change the format on purpose: bump SCHEMA_VERSION, keep the old reader, regenerate the golden file."""
    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    golden = json.loads((GOLDEN / "manifest_v2_shape.json").read_text())
    assert _shape_of(r.manifest) == golden
    assert r.manifest["schema_version"] == 2 and r.manifest["conditioning"] == {"channel": "vx"}
    assert sorted(r.manifest["files"]) == ["amp.npz", *sorted(f"clips/{s}_000.npz" for s in FOUR), "summary.txt"]
    with np.load(r.path / "amp.npz") as z:
        assert sorted(z.files) == sorted(["mean", "std"] + [f"{s}/{k}" for s in FOUR for k in ("s", "s_next", "clip")])
        assert z["slow/s"].dtype == np.float32 and z["slow/s"].shape[1] == 47 and z["mean"].shape == (47,)


def test_schema_1_manifests_stay_readable():
    info = DatasetInfo.from_manifest(json.loads((GOLDEN / "manifest_v1.json").read_text()), "golden v1")
    assert info.schema_version == 1 and info.channel == "vx" and info.feature_fps == 50.0
    assert set(info.nonempty_styles) == {"slow", "back"} and info.styles["slow"].ranges["vx"] == pytest.approx((0.6, 0.6))
    assert info.styles["medium"].clips == 0 and info.styles["medium"].ranges == {}


@pytest.mark.parametrize("key", ["feature_fps", "amp_feature", "styles", "dataset_id", "conditioning"])
def test_missing_manifest_key_is_a_clear_error(tmp_path, key):
    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    man = dict(r.manifest)
    del man[key]
    with pytest.raises(DatasetError, match=f"missing key '{key}'"):
        DatasetInfo.from_manifest(man)


def test_id_does_not_depend_on_input_order(tmp_path):
    e = _entries(tmp_path, FOUR)
    a = build_dataset(e, SegmentConfig(), root=tmp_path / "a")
    b = build_dataset(list(reversed(e)), SegmentConfig(), root=tmp_path / "b")
    assert a.dataset_id == b.dataset_id
    assert (a.path / "manifest.json").read_bytes() == (b.path / "manifest.json").read_bytes()


def test_rehashed_manifest_in_another_ids_folder_is_refused(tmp_path):
    """Edit a manifest, re-hash its id, put it where another id lives: the id asked for must be the manifest's."""
    from motionkit.data.dataset import dataset_id_of

    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    fake = tmp_path / "ds" / "0123456789abcdef"
    shutil.copytree(r.path, fake)
    man = json.loads((fake / "manifest.json").read_text())
    man["styles"]["slow"]["seconds"] = 123.0
    man["dataset_id"] = dataset_id_of(man)
    (fake / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(DatasetError, match="not the 0123456789abcdef asked for"):
        load_dataset("0123456789abcdef", root=tmp_path / "ds")
    with pytest.raises(DatasetError, match="not the 0123456789abcdef asked for"):
        load_dataset(fake)


@pytest.mark.parametrize("ref", ["", "*", "?", "..", "zz"])
def test_only_exact_ids_or_unique_prefixes_resolve(tmp_path, ref):
    build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    with pytest.raises(DatasetError):
        load_dataset(ref, root=tmp_path / "ds")


def test_dataset_list_skips_and_reports_a_broken_entry(tmp_path, capsys):
    from motionkit.cli import main

    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    bad = tmp_path / "ds" / "ffffffffffffffff"
    bad.mkdir()
    (bad / "manifest.json").write_text("{ not json")
    rows, broken = list_datasets(tmp_path / "ds")
    assert [x["id"] for x in rows] == [r.dataset_id] and broken and "ffffffffffffffff" in broken[0][0]
    assert main(["dataset", "list", "--root", str(tmp_path / "ds")]) == 1
    out = capsys.readouterr()
    assert r.dataset_id in out.out and "BROKEN" in out.err


def test_by_changes_the_cut(tmp_path):
    """Kills 'forcing --by': lateral and yaw-rate binning give other clips than forward binning."""
    side = _walk(0.1, vy=0.5, seconds=4.0)
    turn = _walk(0.8, wz=0.8, seconds=4.0)
    fwd = _walk(0.6, seconds=4.0)
    seg = lambda m, by: [s.style for s in segment_motion(m, SegmentConfig(by=by), "m")]
    assert seg(side, "vx") == [] and seg(side, "vy") == ["left"]
    assert seg(turn, "wz") == ["turn_left"] and seg(fwd, "wz") == []
    assert seg(fwd, "vx") == ["slow"] and seg(fwd, "vy") == []


def test_lateral_and_yaw_bin_limits_are_applied():
    """Kills 'ignoring lateral/yaw bin limits': a slow forward speed with too much lateral speed or yaw is no slow clip."""
    cfg = SegmentConfig(bins=(StyleBin("slow", (0.25, 1.0), (-0.2, 0.2), (-0.3, 0.3)),))
    assert [s.style for s in segment_motion(_walk(0.6), cfg, "m")] == ["slow"]
    assert segment_motion(_walk(0.6, vy=0.4), cfg, "m") == []
    assert segment_motion(_walk(0.6, wz=0.6), cfg, "m") == []


def test_stored_amp_mean_and_std_are_those_of_the_transitions(tmp_path):
    """Kills 'dropping the stored AMP mean'; gad starts its dataset discriminator's normaliser from it."""
    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    ds = load_dataset(r.path)
    s, s2 = ds.transitions()
    x = np.concatenate([s, s2]).astype(np.float64)
    np.testing.assert_allclose(ds.amp["mean"], x.mean(0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ds.amp["std"], np.maximum(x.std(0), 1e-6), rtol=1e-4, atol=1e-5)
    from gad.distill.discriminator import Discriminator

    d = Discriminator()
    d.init_normaliser(ds.amp["mean"], ds.amp["std"], len(s))
    assert np.allclose(d.norm.mean.numpy(), ds.amp["mean"]) and np.allclose(d.norm.var.sqrt().numpy(), ds.amp["std"], rtol=1e-5)


def test_style_aliases_resolve(tmp_path):
    """Kills 'ignoring aliases'."""
    ds = load_dataset(build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds").path)
    assert ds.select(["slow_forward", "move_backward"]) == ["slow", "back"]
    assert ds.select(["backward", "medium_forward"]) == ["back", "medium"]


def test_quaternion_sign_flips_do_not_reach_the_features():
    """Kills 'dropping quaternion sign continuity': q and -q are the same rotation; features and resampling must agree."""
    m = _walk(1.0, wz=0.5, seconds=3.0)
    flipped_q = m.root_quat_w.copy()
    flipped_q[::2] *= -1.0
    f = RobotMotion(m.fps, m.root_pos_w, flipped_q, m.joint_pos)
    np.testing.assert_allclose(motion_features(f), motion_features(m), atol=1e-9)
    r1, r2 = resample(m, 50.0), resample(f, 50.0)
    np.testing.assert_allclose(np.abs(np.sum(r1.root_quat_w * r2.root_quat_w, -1)), 1.0, atol=1e-9)
    np.testing.assert_allclose(transitions([f], 50.0).s, transitions([m], 50.0).s, atol=1e-9)


def test_contact_label_glitches_cut_the_clip():
    """Kills 'disabling contact-glitch cuts': a one-frame stance flicker splits the window."""
    n = int(6 * FPS)
    c = np.zeros((n, 2), bool)
    c[:, 0] = (np.arange(n) // 15) % 2 == 0  # regular stance/swing runs of 15 frames
    c[:, 1] = ~c[:, 0]
    c[97, 0] = not c[97, 0]  # one-frame glitch inside the stance run 90-104
    segs = segment_motion(_walk(0.6, seconds=6.0, contacts=c), SegmentConfig(min_duration_s=1.0), "m")
    assert len(segs) == 2 and segs[0].end <= 97 < segs[1].start


def test_interrupted_write_leaves_no_dataset_and_no_temp_folder(tmp_path, monkeypatch):
    """The write fails after the temporary folder exists (mid-copy): nothing partial is left."""
    import motionkit.data.dataset as dsmod

    e = _entries(tmp_path, FOUR)
    seen: list[Path] = []
    real = Path.write_bytes

    def failing(self, data):
        seen.append(self)
        if len(seen) == 3:
            raise KeyboardInterrupt  # mid-write, as Ctrl-C would
        return real(self, data)

    monkeypatch.setattr(dsmod.Path, "write_bytes", failing)
    root = tmp_path / "x"
    with pytest.raises(KeyboardInterrupt):
        build_dataset(e, SegmentConfig(), root=root)
    assert len(seen) == 3 and ".partial" in str(seen[0])  # the temp folder existed and was written into
    assert list(root.iterdir()) == []


def test_segment_cli_finishes_the_rest_when_one_input_is_bad(tmp_path, capsys):
    from motionkit.cli import main

    _entries(tmp_path, FOUR)
    (tmp_path / "in" / "truncated.npz").write_bytes(b"PK\x03\x04")
    (tmp_path / "in" / "corrupt.pkl").write_bytes(b"\x80\x04garbage")
    code = main(["segment", str(tmp_path / "in"), "--root", str(tmp_path / "ds"), "--allow-pickle"])
    out = capsys.readouterr()
    assert code == 1 and "truncated.npz" in out.err and "corrupt.pkl" in out.err
    assert "2 input(s) failed" in out.out and len(list_datasets(tmp_path / "ds")[0]) == 1


def test_the_manifest_is_written_and_read_through_one_record(tmp_path):
    """A built manifest is exactly its record's ``to_manifest()``: one definition of the schema."""
    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig(), root=tmp_path / "ds")
    on_disk = json.loads((r.path / "manifest.json").read_text())
    assert DatasetInfo.from_manifest(on_disk).to_manifest() == on_disk
    v1 = DatasetInfo.from_manifest(json.loads((GOLDEN / "manifest_v1.json").read_text()), "golden v1")
    again = DatasetInfo.from_manifest(v1.to_manifest())  # an old manifest is rewritten in the current schema
    assert again.schema_version == 2 and again.channel == v1.channel and again.styles == v1.styles


def test_dataset_root_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv("MOTIONKIT_DATASETS", raising=False)
    monkeypatch.delenv("MOTIONKIT_HOME", raising=False)
    assert dataset_root() == DEFAULT_ROOT and dataset_root(tmp_path) == tmp_path
    monkeypatch.setenv("MOTIONKIT_HOME", str(tmp_path / "home"))
    assert dataset_root() == tmp_path / "home" / "datasets"
    monkeypatch.setenv("MOTIONKIT_DATASETS", str(tmp_path / "ds"))
    assert dataset_root() == tmp_path / "ds"
    r = build_dataset(_entries(tmp_path, FOUR), SegmentConfig())  # no root: the environment's
    assert r.path.parent == tmp_path / "ds"
    assert [d["id"] for d in list_datasets()[0]] == [r.dataset_id]
    assert load_dataset(r.dataset_id[:6]).info.dataset_id == r.dataset_id
