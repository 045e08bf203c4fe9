"""``gad.train``'s flags are shortcuts of config fields: a flag and the ``--set`` it stands for give one config."""

from __future__ import annotations

import pytest

from gad.distill.student_config import StudentConfig
from gad.rl.teacher import TeacherConfig
from gad.train import FLAG_FIELDS, STUDENT_FLAG_FIELDS, build_parser, flag_overrides
from motionkit.config_io import apply_overrides, replace_from_dict

CASES = [
    (["--envs", "64"], "env.num_envs=64"),
    (["--time-limit", "90"], "run.time_limit_s=90.0"),
    (["--update-threads", "2"], "run.update_threads=2"),
    (["--w-dataset", "0.75"], "w_dataset=0.75"),
    (["--warmstart", "10"], "warmstart_iters=10"),
    (["--clips", "slow,fast"], 'clips=["slow", "fast"]'),
]


@pytest.mark.parametrize(("flags", "field"), CASES)
def test_a_flag_is_the_set_it_stands_for(flags, field):
    table = {**FLAG_FIELDS, **STUDENT_FLAG_FIELDS}
    by_flag = replace_from_dict(StudentConfig(), flag_overrides(build_parser("student").parse_args(flags), table))
    base = replace_from_dict(StudentConfig(), flag_overrides(build_parser("student").parse_args([]), table))
    assert by_flag == apply_overrides(base, [field]) != base


def test_every_flag_names_a_config_field():
    for cfg, table in ((TeacherConfig(), FLAG_FIELDS), (StudentConfig(), {**FLAG_FIELDS, **STUDENT_FLAG_FIELDS})):
        for path in table.values():
            node = cfg
            for k in path.split("."):
                node = getattr(node, k)  # AttributeError names the stale entry
