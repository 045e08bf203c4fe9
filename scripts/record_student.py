"""Record a student rollout next to the dataset clip of the same style: .rrd + PNG filmstrips.

    python scripts/record_student.py runs/gad/last.pt DATASET_ID_OR_PATH medium runs/views

Outputs derived from licensed mocap stay local (runs/ is ignored).
"""

import json
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")
from pathlib import Path

import numpy as np

from gad.evaluate import evaluate_policy, load_policy
from motionkit.dataset import load_dataset
from motionkit.ingest import load_bvh
from motionkit.render import filmstrip, png_bytes
from motionkit.robot_motion import RobotMotion
from motionkit.viz import record

ck, ds_ref, style, out = sys.argv[1], sys.argv[2], sys.argv[3], Path(sys.argv[4])
ds = load_dataset(ds_ref)
clips = [c for c in ds.manifest["clips"] if c["style"] == style]
clip_e = max(clips, key=lambda c: c["frames"])
clip = ds.clip(clip_e)
vx = float(np.mean(clip_e["vx_range"]))
ac, kind, meta = load_policy(ck)
res, rec = evaluate_policy(ac, kind, episodes=4, max_steps=500, record_env=0, fixed_command=(vx, 0.0, 0.0))
q = rec["qpos"]
roll = RobotMotion(50.0, q[:, :3], q[:, 3:7], q[:, 7:], contacts=rec["contacts"])
src_name = clip_e["source"].replace(".npz", ".bvh")
src = None
for cand in Path(os.environ.get("MOTIONKIT_SHARED_DATA", "../shared/data")).rglob(src_name):
    full = load_bvh(cand)
    # the retarget dropped a T-pose prefix for full takes: the clip's frames index the retargeted motion
    src = full.slice(clip_e["start"], clip_e["end"]) if full.num_frames >= clip_e["end"] else None
out.mkdir(parents=True, exist_ok=True)
r = record(out / f"student_{style}.rrd", source=src, retargeted=clip, rollout=roll, rollout_command=rec["command"])
(out / f"student_{style}_policy.png").write_bytes(png_bytes(filmstrip(roll, 6)))
(out / f"student_{style}_clip.png").write_bytes(png_bytes(filmstrip(clip, 6)))
print(
    json.dumps(
        {
            "style": style,
            "command_vx": vx,
            "survival": res.survival,
            "lin": res.lin_track,
            "rrd": str(out / f"student_{style}.rrd"),
            **{k: v for k, v in r.items() if k != "views"},
        }
    )
)
