"""Joint names of any humanoid BVH, normalised: prefixes (``mixamorig:``, ``Bip01``) and side markers
(``L/R/Left/Right/l_/_L/.L``) taken off, words split at separators and camel-case humps, and scored
against the keywords of each canonical joint kind."""

from __future__ import annotations

import re

_PREFIXES = re.compile(r"^(mixamorig\d*[:_]|bip0?\d*[ _]+|[a-z0-9]+:)", re.I)
_SIDES = {"left": "left", "l": "left", "right": "right", "r": "right"}


def _tokens(base: str) -> list[str]:
    """Lower-case words of a name, split at separators and camel-case humps (``LHipJoint`` -> l, hip, joint)."""
    out: list[str] = []
    for part in re.split(r"[_.\-:\s]+", base):
        out += re.findall(r"[A-Z]+(?=[A-Z][a-z]|\d|$)|[A-Z]?[a-z]+|[A-Z]+|\d+", part) or ([part] if part else [])
    return [t.lower() for t in out if t]


KEYWORDS: dict[str, tuple[str, ...]] = {
    "hip": ("upleg", "upperleg", "thigh", "femur", "hip"),
    "knee": ("lowerleg", "loleg", "shin", "calf", "knee", "tibia", "leg"),
    "ankle": ("foot", "ankle"),
    "toe": ("toebase", "toes", "toe", "ball"),
    "shoulder": ("upperarm", "uparm", "humerus", "arm"),
    "elbow": ("forearm", "lowerarm", "loarm", "elbow", "radius"),
    "wrist": ("hand", "wrist"),
    "clavicle": ("clavicle", "collar", "shoulder", "scapula"),
    "pelvis": ("hips", "pelvis", "hip", "root"),
    "spine": ("spine", "abdomen", "lowerback", "back", "waist", "torso"),
    "chest": ("chest", "thorax", "upperback", "spine"),
    "neck": ("neck",),
    "head": ("head",),
}
NUB = re.compile(r"(nub|end|tip|top|site|end\d*)$")


def normalise(name: str) -> tuple[str, str | None]:
    """(the name's words without prefix and side markers, joined; its side or None)."""
    toks = _tokens(_PREFIXES.sub("", name.strip()))
    sides = {_SIDES[t] for t in toks if t in _SIDES}
    side = sides.pop() if len(sides) == 1 else None
    return "".join(t for t in toks if t not in _SIDES), side


def kind_score(norm: str, kind: str) -> float:
    """1 for the kind's first keyword at the start, less for later ones or inside the name; 0 if none."""
    best = 0.0
    for k, kw in enumerate(KEYWORDS[kind]):
        if kw in norm:
            s = (1.0 if norm.startswith(kw) else 0.8) - 0.05 * k
            best = max(best, s)
    return best
