"""Behavioural decomposer (Fig. 3, Section 3.2): six behaviours, one Q-table each.

    zone B                        -> (solo | group) transferring
    zone A, angle >  threshold    -> (solo | group) herding      (agent behind the herd)
    zone A, angle <= threshold    -> (solo | group) following    (agent must get behind)

"angle" is the angle at the herd's GCM between the agent and the target (for a group:
the members' mean, the angle term of Eq. 4). The paper's "120 +/- 10" is read as a
hysteresis band: an agent already herding keeps herding until the angle drops to 110, an
agent following starts herding only above 130, so noise in the GCM (cows move every third
step) does not flip the behaviour, and with it the Q-table, every step. An agent coming
from no behaviour or from transferring uses the plain 120.
"""

from __future__ import annotations

from enum import Enum

from herdteam import numerics
from herdteam.tactics.corral import Zone


class Behaviour(Enum):
    """The six behaviours; ``index`` is the Q-table's position in a (6, S, A) stack."""

    SOLO_HERDING = 0
    GROUP_HERDING = 1
    SOLO_FOLLOWING = 2
    GROUP_FOLLOWING = 3
    SOLO_TRANSFERRING = 4
    GROUP_TRANSFERRING = 5

    @property
    def index(self) -> int:
        return self.value

    @property
    def is_herding(self) -> bool:
        return self in (Behaviour.SOLO_HERDING, Behaviour.GROUP_HERDING)

    @property
    def is_following(self) -> bool:
        return self in (Behaviour.SOLO_FOLLOWING, Behaviour.GROUP_FOLLOWING)

    @property
    def is_transferring(self) -> bool:
        return self in (Behaviour.SOLO_TRANSFERRING, Behaviour.GROUP_TRANSFERRING)


BEHAVIOURS: tuple[Behaviour, ...] = tuple(Behaviour)


def decompose(
    zone: Zone,
    angle: float,
    group: bool,
    previous: Behaviour | None = None,
    threshold: float = 120.0,
    hysteresis: float = 10.0,
) -> Behaviour:
    """Classify one agent (or group) into one of the six behaviours."""
    if zone is Zone.B:
        return Behaviour.GROUP_TRANSFERRING if group else Behaviour.SOLO_TRANSFERRING
    limit = threshold
    if previous is not None and previous.is_herding:
        limit = threshold - hysteresis
    elif previous is not None and previous.is_following:
        limit = threshold + hysteresis
    herding = numerics.fixed(angle) > numerics.fixed(limit)  # an angle on the limit follows
    if herding:
        return Behaviour.GROUP_HERDING if group else Behaviour.SOLO_HERDING
    return Behaviour.GROUP_FOLLOWING if group else Behaviour.SOLO_FOLLOWING
