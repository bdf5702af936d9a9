"""Skill sets by name: add one by adding an entry."""

from __future__ import annotations

from collections.abc import Callable

from jigless.errors import UnknownNameError
from jigless.skills.base import Skill
from jigless.skills.cad_guided import CadGrasp, CadPlaceInsert


def _learned(use_stn: bool, search: bool = True) -> tuple[Skill, Skill]:
    from jigless.skills.learned import PLACE_SEARCH_M, learned_skills  # torch only when asked for

    return learned_skills(use_stn, PLACE_SEARCH_M if search else 0.0)


SKILL_SETS: dict[str, Callable[[], tuple[Skill, Skill]]] = {
    "baseline": lambda: (CadGrasp(), CadPlaceInsert()),
    "learned": lambda: _learned(True),
    "learned-no-stn": lambda: _learned(False),
    # the paper's straight top-down insertion: a part that stalls on the face is pushed, not searched
    "learned-no-search": lambda: _learned(True, search=False),
    "learned-no-stn-no-search": lambda: _learned(False, search=False),
}


def skill_set(name: str) -> tuple[Skill, Skill]:
    """(grasp skill, place-and-insert skill) of set ``name``."""
    if name not in SKILL_SETS:
        raise UnknownNameError("skill set", name, list(SKILL_SETS))
    return SKILL_SETS[name]()
