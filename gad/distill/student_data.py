"""What a student takes from a motionkit dataset: its styles, the mocap transitions the dataset critic learns
from and their statistics, the style posture and the reference states."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gad.distill.discriminator import ExpertSet
from gad.distill.posture import StylePosture
from gad.distill.student_config import StudentConfig
from gad.distill.styles import StyleTable, check_dataset, mocap_set
from gad.env.reference_init import ReferenceStates
from motionkit.data.dataset import load_dataset
from motionkit.robot.h1 import NUM_JOINTS


@dataclass(frozen=True)
class StyleData:
    """What a student takes from a motionkit dataset: its styles, mocap transitions and their statistics,
    the style posture and the reference states (None where the config turns them off)."""

    dataset_id: str
    styles: StyleTable
    mocap: ExpertSet
    stats: tuple[np.ndarray, np.ndarray]
    posture: StylePosture | None
    reference: ReferenceStates | None


def style_data(cfg: StudentConfig, dataset: str) -> StyleData:
    """Load and check ``dataset`` for ``cfg`` (its clips, the env's rate and layout)."""

    ds = load_dataset(dataset)
    clips = tuple(ds.select(list(cfg.clips)))
    check_dataset(ds.info, cfg.env.dt, clips)
    styles = StyleTable.from_info(ds.info, clips)
    q = {c: ds.amp[f"{c}/s"][:, :NUM_JOINTS] for c in clips}
    default = np.asarray(cfg.env.default_pose)
    posture = StylePosture.from_clips(styles, q, default, cfg.style_posture, cfg.style_swing) if cfg.style_posture else None
    frames = tuple(ds.amp[f"{c}/s"] for c in clips)
    reference = ReferenceStates(styles, frames, cfg.reference_init) if cfg.reference_init > 0 else None
    mocap = mocap_set(ds.amp, styles).to(cfg.run.device)
    return StyleData(ds.info.dataset_id, styles, mocap, (ds.amp["mean"], ds.amp["std"]), posture, reference)
