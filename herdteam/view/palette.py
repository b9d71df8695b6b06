"""The viewer's colours and cell geometry, shared by the page and the PNG frames (and
checked pixel by pixel by the tests)."""

from __future__ import annotations

RGB = tuple[int, int, int]

PASTURE: RGB = (238, 234, 218)
OBSTACLE: RGB = (46, 82, 52)
UNSEEN: RGB = (150, 150, 150)
COW: RGB = (125, 74, 32)
TEAM: tuple[RGB, RGB] = ((30, 100, 220), (210, 40, 50))
CORRAL: tuple[RGB, RGB] = ((190, 212, 246), (246, 200, 204))
#: Per behaviour name (``herdteam.recording.BEHAVIOUR_NAMES``); others get OTHER_BEHAVIOUR.
BEHAVIOUR: dict[str, RGB] = {
    "solo_herding": (0, 160, 70),
    "group_herding": (0, 105, 45),
    "solo_following": (245, 150, 0),
    "group_following": (185, 95, 0),
    "solo_transferring": (170, 80, 210),
    "group_transferring": (100, 30, 150),
}
OTHER_BEHAVIOUR: RGB = (60, 60, 60)
#: Short labels drawn beside an agent.
BEHAVIOUR_LABEL: dict[str, str] = {
    "solo_herding": "SH",
    "group_herding": "GH",
    "solo_following": "SF",
    "group_following": "GF",
    "solo_transferring": "ST",
    "group_transferring": "GT",
}


#: Short labels of the roles (``herdteam.policy.AgentNote.role``); others: their first
#: two letters.
ROLE_LABEL: dict[str, str] = {
    "herding": "HE",
    "walking": "WA",
    "exploring": "EX",
    "guarding": "GU",
    "scouting": "SC",
}


def behaviour_colour(name: str) -> RGB:
    return BEHAVIOUR.get(name, OTHER_BEHAVIOUR)


def note_label(behaviour: str, role: str) -> str:
    """The label beside an agent: its behaviour's, then its role's unless the behaviour
    says it ("herding"), as ``GH``, ``ST/SC``, ``EX`` ("" for neither; the page's
    script does the same)."""
    parts = []
    if behaviour:
        parts.append(BEHAVIOUR_LABEL.get(behaviour, behaviour[:2].upper()))
    if role and not (behaviour and role == "herding"):
        parts.append(ROLE_LABEL.get(role, role[:2].upper()))
    return "/".join(parts)


def cell_size(width: int, height: int, board_px: int = 760) -> int:
    """Pixels per cell: the board fits in about ``board_px``, between 2 and 20 px a cell."""
    return max(2, min(20, board_px // max(width, height, 1)))


def cow_inset(cell: int) -> int:
    """A cow is a square ``inset`` pixels inside its cell (room for a herd outline)."""
    return 1 if cell >= 4 else 0


def hex_colour(rgb: RGB) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def palette_json() -> dict[str, object]:
    """The colours as the page's script reads them."""
    return {
        "pasture": hex_colour(PASTURE),
        "obstacle": hex_colour(OBSTACLE),
        "unseen": hex_colour(UNSEEN),
        "cow": hex_colour(COW),
        "team": [hex_colour(c) for c in TEAM],
        "corral": [hex_colour(c) for c in CORRAL],
        "behaviour": {k: hex_colour(v) for k, v in BEHAVIOUR.items()},
        "other_behaviour": hex_colour(OTHER_BEHAVIOUR),
        "label": BEHAVIOUR_LABEL,
        "role_label": ROLE_LABEL,
    }
