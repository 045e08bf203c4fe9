"""Ingest on the real shared data (LaFAN1, Bandai Namco, CMU)."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit.source.ingest import load_bvh
from motionkit.source.measure import bone_lengths, human_height, is_tpose


def test_every_shared_bvh_parses(shared):
    files = sorted(shared.rglob("*.bvh"))
    assert len(files) >= 19
    for f in files:
        m = load_bvh(f)
        assert m.mapping is not None, f
        assert m.num_frames > 50 and np.isfinite(m.positions_w).all()


def test_lafan1_bone_lengths_constant(shared):
    for f in sorted((shared / "lafan1").glob("*.bvh")):
        m = load_bvh(f)
        bl = bone_lengths(m)
        assert bl.std(axis=0).max() < 1e-9, f


def test_lafan1_tpose_height(shared):
    for name in ("dance1_subject1", "walk4_subject1", "push1_subject2"):
        m = load_bvh(shared / "lafan1" / f"{name}.bvh")
        assert is_tpose(m, 0)
        assert 1.6 < human_height(m) < 1.9


@pytest.mark.parametrize("sub", ["bandai", "cmu"])
def test_other_skeleton_heights(shared, sub):
    for f in sorted((shared / sub).glob("*.bvh")):
        m = load_bvh(f)
        assert 1.45 < human_height(m) < 1.95, f
        # bones that carry no translation channel are rigid
        rigid = [k for k, n in enumerate(m.joint_names) if m.parents[k] >= 0 and n not in ("Hips",)]
        assert bone_lengths(m)[:, rigid].std(axis=0).max() < 1e-6
