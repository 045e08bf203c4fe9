"""The student methods, one table: what each one trains with (kept free of heavy imports so ``--help`` stays fast).

A method's reward is r_task plus the rewards of its discriminators; ``imitation`` methods add the DAgger
loss on the teacher's actions to every update (and ``rl=False`` leaves the RL objective out).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MethodSpec:
    """What a student method uses."""

    name: str
    teacher_d: bool = False
    """A discriminator on online teacher rollouts (weight ``w_teacher``)."""
    dataset_d: bool = False
    """A style-conditioned discriminator on the dataset's clips (weight ``w_dataset``)."""
    full_d: bool = False
    """One discriminator whose real samples are half teacher rollouts, half clips (weight ``w_teacher``)."""
    imitation: bool = False
    """The DAgger action-imitation loss in every update."""
    rl: bool = True
    """A PPO objective on the shaped reward."""

    @property
    def teacher_data(self) -> bool:
        """Needs the online teacher stream."""
        return self.teacher_d or self.full_d

    @property
    def discriminators(self) -> int:
        """How many discriminators the method trains (each a reward source of its own)."""
        return int(self.teacher_d) + int(self.dataset_d) + int(self.full_d)

    @property
    def mocap(self) -> bool:
        """Needs a dataset."""
        return self.dataset_d or self.full_d


SPECS: dict[str, MethodSpec] = {
    s.name: s
    for s in (
        MethodSpec("gad", teacher_d=True, dataset_d=True),
        MethodSpec("gad-sd", teacher_d=True),
        MethodSpec("dagger", imitation=True, rl=False),
        MethodSpec("sd-motion", dataset_d=True),
        MethodSpec("sd-full", full_d=True),
        MethodSpec("dagger-style", dataset_d=True, imitation=True),
    )
}
METHODS = tuple(SPECS)
"""Names of the student methods."""
