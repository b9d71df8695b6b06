"""The opponents by the names ``--policy`` / ``--opponent`` take (herdteam.policies)."""

from __future__ import annotations

from collections.abc import Callable

from herdteam.opponents.brainbug import BrainbugPolicy
from herdteam.opponents.contester import ContesterPolicy
from herdteam.opponents.formation import FormationPolicy
from herdteam.opponents.jason import JasonPolicy
from herdteam.opponents.raider import RaiderPolicy
from herdteam.opponents.strombom import StrombomPolicy
from herdteam.policy import TeamPolicy

OPPONENTS: dict[str, Callable[[], TeamPolicy]] = {
    "formation": FormationPolicy,
    "strombom": StrombomPolicy,
    "brainbug": BrainbugPolicy,
    "raider": RaiderPolicy,
    "jason": JasonPolicy,
    "contester": ContesterPolicy,
}
