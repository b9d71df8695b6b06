"""Typed in-process messages of Algorithms 1 and 2, and the bus that carries them.

The paper's agents talk through JIAC's message infrastructure; here the six
:class:`~herdteam.learning.player.PlayerAgent` objects and the
:class:`~herdteam.learning.coordinator.Coordinator` live inside one TeamPolicy and exchange
these frozen messages through a :class:`MessageBus` (a FIFO queue: whatever a handler
sends is delivered in the same :meth:`MessageBus.deliver` call, in order).

Message types, by the paper's ``message.type``:

=================  ==========================  =============================================
paper type          class                       direction
=================  ==========================  =============================================
'coordinate'       :class:`Coordinate`          player -> coordinator (step 1)
'closer'           :class:`Closer`              coordinator -> the agent nearest the corral
'entrances'        :class:`Entrances`           scout -> coordinator -> every player
'Q-table'          :class:`QTableReport`        player -> coordinator, every step
'Q-table'          :class:`MergedQTable`        coordinator -> every player, once all reported
'cooperation'      :class:`Cooperation`         player -> ally in sight (join / group herd)
=================  ==========================  =============================================

A Q-table message carries only the cells that changed since the last round (normally the
one pair the agent updated): everything else is identical on both sides, so sending the
whole (6, S, 9) stack would only cost time. See docs/learning.md.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt

from herdteam.learning.qlearning import CellUpdate
from herdteam.tactics.corral import Entrance
from herdteam.tactics.herd import Herd

COORDINATOR = "coordinator"

IdxArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class Coordinate:
    sender: str
    x: int
    y: int


@dataclass(frozen=True, slots=True)
class Closer:
    """You are the agent closest to the corral's middle: find the entrances."""

    recipient: str


@dataclass(frozen=True, slots=True)
class Entrances:
    sender: str
    entrances: tuple[Entrance, ...]


@dataclass(frozen=True, slots=True)
class QTableReport:
    """The changed cells (behaviour, state, action) of one agent, with Q and own count."""

    sender: str
    cells: tuple[CellUpdate, ...] = ()

    def __len__(self) -> int:
        return len(self.cells)


@dataclass(frozen=True, slots=True, eq=False)
class MergedQTable:
    """Eq. 5 results for the cells touched this round, per behaviour index.

    ``flat``: the same cells as flat indices into a (behaviours, states, actions) table,
    when the sender has them (a receiver then writes all values with one ``put``).
    ``gate``: confidence-gated sharing (``LearningConfig.transfer_gate``; 0 = Eq. 5 as in
    the paper): a receiver takes a value only where its own visit count is below it."""

    behaviours: IdxArray
    states: IdxArray
    actions: IdxArray
    values: FloatArray
    flat: IdxArray | None = None
    gate: int = 0


class CooperationKind(Enum):
    JOIN = "join"  # "I see you and we push the same herd": carries the sender's herd
    GROUP = "group"  # the group leader's answer: the aggregated herd and the members


@dataclass(frozen=True, slots=True, eq=False)
class Cooperation:
    sender: str
    recipient: str
    kind: CooperationKind
    herd: Herd
    members: tuple[tuple[str, int, int], ...]  # (name, x, y) of every group member


PlayerMessage = Closer | Entrances | MergedQTable | Cooperation
CoordinatorMessage = Coordinate | Entrances | QTableReport
AnyMessage = PlayerMessage | CoordinatorMessage


class MessageBus:
    """FIFO in-process delivery; counts messages for the O(L*M) cost check."""

    def __init__(self) -> None:
        self._queue: deque[tuple[str, AnyMessage]] = deque()
        self.sent = 0
        self.sent_by_type: dict[str, int] = {}

    def send(self, recipient: str, message: AnyMessage) -> None:
        self._queue.append((recipient, message))
        self.sent += 1
        key = type(message).__name__
        self.sent_by_type[key] = self.sent_by_type.get(key, 0) + 1

    def deliver(self, handlers: Mapping[str, Callable[[AnyMessage], None]]) -> int:
        """Hand every queued message (and those sent meanwhile) to its recipient."""
        n = 0
        while self._queue:
            recipient, message = self._queue.popleft()
            handler = handlers.get(recipient)
            if handler is None:
                raise KeyError(f"no recipient {recipient!r} on the bus")
            handler(message)
            n += 1
        return n

    def pending(self) -> int:
        return len(self._queue)
