"""The legs the gait metrics know by name: the hexapod's legs and tripods, the quadruped's
legs, and the gait templates of each leg count (phase offsets relative to the first leg)."""

from __future__ import annotations

from dataclasses import dataclass

# The hexapod's legs: left and right, front (1) to hind (3).
LEGS: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
N_LEGS = len(LEGS)
TRIPOD_A: tuple[str, ...] = ("L1", "R2", "L3")
TRIPOD_B: tuple[str, ...] = ("R1", "L2", "R3")
TETRAPOD_PAIRS: tuple[tuple[str, str], ...] = (
    ("L2", "R1"),
    ("L3", "R2"),
    ("L1", "R3"),
    ("L1", "R2"),
    ("L2", "R3"),
    ("L3", "R1"),
)

# Phase offsets relative to L1 [cycles], legs in LEGS order; positive = the leg leads L1.
TEMPLATES: dict[str, tuple[float, ...]] = {
    "tripod": (0.0, 1 / 2, 0.0, 1 / 2, 0.0, 1 / 2),
    "tetrapod": (0.0, 1 / 3, 2 / 3, 2 / 3, 0.0, 1 / 3),
    "wave": (0.0, 1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6),
}

QUADRUPED_LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
# Hildebrand's symmetrical gaits (1965, 1977) and the bound and pronk: phase offsets relative
# to LF [cycles], legs in QUADRUPED_LEGS order; positive = the leg leads LF, as in TEMPLATES.
# The walk is the lateral-sequence walk: touchdowns LH, LF, RH, RF a quarter cycle apart, i.e.
# in Hildebrand's footfall timing (fraction of the stride after LF's touchdown) LF 0, RF 1/2,
# LH 3/4, RH 1/4; as leads over LF that is LF 0, RF 1/2, LH 1/4, RH 3/4. The other four are
# the same in both conventions.
QUADRUPED_TEMPLATES: dict[str, tuple[float, ...]] = {
    "walk": (0.0, 1 / 2, 1 / 4, 3 / 4),
    "trot": (0.0, 1 / 2, 1 / 2, 0.0),
    "pace": (0.0, 1 / 2, 0.0, 1 / 2),
    "bound": (0.0, 0.0, 1 / 2, 1 / 2),
    "pronk": (0.0, 0.0, 0.0, 0.0),
}


@dataclass(frozen=True)
class TemplateSet:
    """The gait templates of one leg count.

    Attributes:
        roles: the leg roles in template order (the hexapod's or the quadruped's leg names).
        templates: {name: phase offsets relative to the first leg [cycles], in role order}.
        mirror: the left-right mirror image as a permutation of the roles: leg j of the
            mirror image is leg ``mirror[j]`` of the original.
    """

    roles: tuple[str, ...]
    templates: dict[str, tuple[float, ...]]
    mirror: tuple[int, ...]


HEXAPOD_TEMPLATE_SET = TemplateSet(LEGS, TEMPLATES, (3, 4, 5, 0, 1, 2))
QUADRUPED_TEMPLATE_SET = TemplateSet(QUADRUPED_LEGS, QUADRUPED_TEMPLATES, (1, 0, 3, 2))
# Gait templates per leg count; other leg counts have none (their label is "unclassified").
TEMPLATE_SETS: dict[int, TemplateSet] = {6: HEXAPOD_TEMPLATE_SET, 4: QUADRUPED_TEMPLATE_SET}
