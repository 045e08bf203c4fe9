"""Fuzzing the BVH reader: seeded mutants of real (or synthetic) files either load or raise motionkit's
own error, in bounded time, and every clearly invalid mutant is refused.

Each mutation has a label: ``invalid`` mutants break the format (a value moved to the next line,
a missing brace, a bad frame time, ...) and must raise :class:`MotionkitError`; ``any`` mutants may
or may not stay valid (a flipped byte, a changed number) and must load or raise it. Anything else,
another exception type or a slow call, fails the test with the seed that reproduces it.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from motionkit.errors import MotionkitError
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, gait_bvh_text

MUTANTS = int(os.environ.get("MOTIONKIT_FUZZ_MUTANTS", "2000"))
FRAMES = 12
"""Frames kept of each seed file (the header is kept whole): small files keep 2,000 parses fast."""
PER_CALL_S = 2.0


def _shorten(text: str, frames: int) -> str:
    head, motion = text.split("MOTION", 1)
    lines = [ln for ln in motion.strip("\n").split("\n")]
    frame_lines = [ln for ln in lines[2:] if ln.strip()][:frames]
    return head + "MOTION\n" + f"Frames: {len(frame_lines)}\n" + lines[1].strip() + "\n" + "\n".join(frame_lines) + "\n"


def _seeds() -> list[tuple[str, str]]:
    out = [("synthetic", _shorten(gait_bvh_text(GaitConfig(duration=1.0)), FRAMES))]
    root = os.environ.get("MOTIONKIT_SHARED_DATA")
    if root:
        for sub in ("lafan1", "bandai", "cmu"):
            files = sorted(Path(root, sub).glob("*.bvh"))[:2]
            for f in files:
                out.append((f.name, _shorten(f.read_text(), FRAMES)))
    return out


def _parts(text: str) -> tuple[list[str], int, int]:
    lines = text.split("\n")
    m = lines.index("MOTION")
    return lines, m, m + 3  # MOTION, Frames, Frame Time, then frames


def _frame_rows(lines, first):
    return [k for k in range(first, len(lines)) if lines[k].strip()]


def m_move_value(text, rng):
    """A frame line with one value moved to the next line (the total count still matches)."""
    lines, _, first = _parts(text)
    rows = _frame_rows(lines, first)
    k = int(rng.integers(0, len(rows) - 1))
    a, b = lines[rows[k]].split(), lines[rows[k + 1]].split()
    lines[rows[k]], lines[rows[k + 1]] = " ".join(a[:-1]), " ".join([a[-1]] + b)
    return "\n".join(lines)


def m_drop_value(text, rng):
    lines, _, first = _parts(text)
    r = rng.choice(_frame_rows(lines, first))
    v = lines[r].split()
    del v[int(rng.integers(0, len(v)))]
    lines[r] = " ".join(v)
    return "\n".join(lines)


def m_extra_value(text, rng):
    lines, _, first = _parts(text)
    r = rng.choice(_frame_rows(lines, first))
    lines[r] = lines[r] + " 1.0"
    return "\n".join(lines)


def m_bad_value(text, rng):
    lines, _, first = _parts(text)
    r = rng.choice(_frame_rows(lines, first))
    v = lines[r].split()
    v[int(rng.integers(0, len(v)))] = str(rng.choice(["abc", "1.2.3", "--", "nan", "inf", "-inf", "1e308", "1e7", "0x10", "1,5"]))
    lines[r] = " ".join(v)
    return "\n".join(lines)


def m_frames_count(text, rng):
    d = int(rng.choice([-3, -1, 1, 2, 1000]))
    return re.sub(r"Frames:\s*(\d+)", lambda mm: f"Frames: {max(0, int(mm.group(1)) + d)}", text, count=1)


def m_frame_time(text, rng):
    bad = str(rng.choice(["0", "-0.0333", "1e-320", "inf", "nan", "abc", "1e9", ""]))
    return re.sub(r"Frame Time:\s*\S+", f"Frame Time: {bad}", text, count=1)


def m_drop_brace(text, rng):
    lines, m, _ = _parts(text)
    ks = [k for k in range(m) if lines[k].strip() in ("{", "}")]
    del lines[int(rng.choice(ks))]
    return "\n".join(lines)


def m_truncate_header(text, rng):
    m = text.index("MOTION")
    return text[: int(rng.integers(1, m))]


def m_no_motion(text, rng):
    return text.replace("MOTION", "MOTON", 1)


def m_duplicate_name(text, rng):
    names = re.findall(r"(?:ROOT|JOINT)\s+(\S+)", text)
    a, b = rng.choice(len(names), 2, replace=False)
    return re.sub(rf"(JOINT|ROOT)\s+{re.escape(names[max(a, b)])}\b", rf"\1 {names[min(a, b)]}", text, count=1)


def m_short_offset(text, rng):
    lines, m, _ = _parts(text)
    ks = [k for k in range(m) if lines[k].strip().startswith("OFFSET")]
    k = int(rng.choice(ks))
    lines[k] = " ".join(lines[k].split()[:-1])
    return "\n".join(lines)


def m_joint_in_end_site(text, rng):
    i = text.index("End Site")
    j = text.index("{", i) + 1
    return text[:j] + "\n JOINT Intruder\n {\n OFFSET 0 0 0\n }\n" + text[j:]


def m_end_site_no_offset(text, rng):
    i = text.index("End Site")
    j = text.index("OFFSET", i)
    k = text.index("\n", j)
    return text[:j] + text[k:]


def m_unknown_channel(text, rng):
    return text.replace("Xrotation", "Wrotation", 1)


def m_zero_frames(text, rng):
    head = text.split("Frames:")[0]
    return head + "Frames: 0\nFrame Time: 0.0333333\n"


def m_nul(text, rng):
    k = int(rng.integers(0, len(text)))
    return text[:k] + "\x00" + text[k:]


def m_deep_nesting(text, rng):
    i = text.index("End Site")
    chain = "".join(f"JOINT Deep{n}\n{{\nOFFSET 0 0 1\nCHANNELS 3 Zrotation Xrotation Yrotation\n" for n in range(300))
    return text[:i] + chain + "}\n" * 300 + text[i:]


INVALID = (
    m_move_value, m_drop_value, m_extra_value, m_bad_value, m_frames_count, m_frame_time, m_drop_brace, m_truncate_header,
    m_no_motion, m_duplicate_name, m_short_offset, m_joint_in_end_site, m_end_site_no_offset, m_unknown_channel,
    m_zero_frames, m_nul, m_deep_nesting,
)  # fmt: skip


def a_flip_byte(text, rng):
    b = bytearray(text.encode())
    k = int(rng.integers(0, len(b)))
    b[k] = int(rng.integers(32, 127))
    return b.decode("utf-8", "replace")


def a_perturb_number(text, rng):
    nums = list(re.finditer(r"-?\d+\.\d+", text))
    mm = nums[int(rng.integers(0, len(nums)))]
    return text[: mm.start()] + f"{float(mm.group()) * rng.uniform(0.5, 1.5):.4f}" + text[mm.end() :]


def a_whitespace(text, rng):
    return text.replace(" ", str(rng.choice(["  ", "\t", " \t "])))


def a_blank_lines(text, rng):
    k = int(rng.choice([text.index("MOTION"), len(text)]))
    return text[:k] + "\n" * int(rng.integers(1, 50)) + text[k:]


def a_one_frame(text, rng):
    lines, _, first = _parts(text)
    rows = _frame_rows(lines, first)
    out = "\n".join(lines[:first] + [lines[rows[0]]]) + "\n"
    return re.sub(r"Frames:\s*\d+", "Frames: 1", out, count=1)


def a_delete_line(text, rng):
    lines = text.split("\n")
    del lines[int(rng.integers(0, len(lines)))]
    return "\n".join(lines)


ANY = (a_flip_byte, a_perturb_number, a_whitespace, a_blank_lines, a_one_frame, a_delete_line)


def _check(text: str, path: Path) -> str:
    """'ok' (loaded), 'refused' (motionkit error); anything else raises."""
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_bvh(path, unit_scale=0.01)
    except MotionkitError:
        return "refused"
    return "ok"


def test_fuzz_bvh_reader(tmp_path):
    seeds = _seeds()
    rng = np.random.default_rng(20261214)
    t_start = time.perf_counter()
    accepted_invalid, crashes, slow = [], [], []
    counts = {"ok": 0, "refused": 0}
    for k in range(MUTANTS):
        name, text = seeds[k % len(seeds)]
        invalid = k % 3 != 2  # two in three mutants are invalid by construction
        fn = INVALID[int(rng.integers(0, len(INVALID)))] if invalid else ANY[int(rng.integers(0, len(ANY)))]
        mutant = fn(text, rng)
        t0 = time.perf_counter()
        try:
            res = _check(mutant, tmp_path / "m.bvh")
        except Exception as e:  # noqa: BLE001 - the point of the test: no other exception may escape
            crashes.append(f"#{k} {name} {fn.__name__}: {type(e).__name__}: {e}")
            continue
        if time.perf_counter() - t0 > PER_CALL_S:
            slow.append(f"#{k} {name} {fn.__name__}")
        counts[res] += 1
        if invalid and res == "ok":
            accepted_invalid.append(f"#{k} {name} {fn.__name__}")
    elapsed = time.perf_counter() - t_start
    print(f"{MUTANTS} mutants of {len(seeds)} seed files in {elapsed:.1f} s: {counts}")
    assert not crashes, crashes[:5]
    assert not slow, slow[:5]
    assert not accepted_invalid, accepted_invalid[:5]
    assert counts["ok"] > 0 and counts["refused"] > MUTANTS // 2


def test_blank_lines_are_linear(tmp_path):
    """40,000 blank lines before MOTION parse in well under a second (the old search was quadratic)."""
    text = gait_bvh_text(GaitConfig(duration=1.0))
    i = text.index("MOTION")
    p = tmp_path / "blank.bvh"
    p.write_text(text[:i] + "\n" * 40_000 + text[i:])
    t0 = time.perf_counter()
    load_bvh(p)
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("fn", INVALID, ids=lambda f: f.__name__)
def test_each_invalid_mutation_is_refused(fn, tmp_path):
    """Every invalid mutation kind, once on the synthetic seed: a typed error, never a silent load."""
    text = _shorten(gait_bvh_text(GaitConfig(duration=1.0)), FRAMES)
    assert _check(fn(text, np.random.default_rng(0)), tmp_path / "m.bvh") == "refused"
