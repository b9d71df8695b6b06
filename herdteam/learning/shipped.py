"""The learning team as users get it: the shipped Q-tables and their contest exploration.

``herdteam run`` and ``match`` (and a league's ``learning``) build the learning policy
through :func:`contest_config`: unless the options say otherwise the team starts from the
tables trained by ``herdteam train`` and shipped as package data
(``herdteam/data/qtables-contest.npz``, reproduced by ``scripts/train_contest.sh``), and
plays them at the file's contest exploration rate (a constant epsilon). The options
(a team file's ``[policy]`` table, or the flags):

- ``qtables = PATH`` (``--qtables``): start from another file (its contest rate, if it has
  one, applies too);
- ``fresh = true`` (``--fresh``): start from empty tables, with the learning schedule;
- ``epsilon_start`` / ``epsilon_end`` / ``epsilon_decay_steps``: the schedule given wins
  over the file's contest rate;
- ``save_qtables = PATH`` (``--save-qtables``): save the tables after every simulation
  (nothing is written otherwise).

:class:`~herdteam.learning.config.LearningConfig` itself defaults to empty tables and the
paper's mode: the paper's experiments and the tests build it directly and learn from
scratch. The policy ``learning`` plays the contest mode (:func:`team_options`), and
``learning-paper`` the paper's mode from empty tables.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning.config import EpsilonSchedule, LearningConfig, PlayMode
from herdteam.typedconfig import coerce

SHIPPED_NAME = "qtables-contest.npz"
FRESH = "fresh"


def shipped_path() -> Path | None:
    """The shipped tables' file in the installed package, or None if it is missing."""
    entry = resources.files("herdteam") / "data" / SHIPPED_NAME
    return Path(str(entry)) if entry.is_file() else None


def team_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """The ``learning`` policy's options: the contest mode unless they say otherwise (the
    trainer's ``[learner]`` table takes the same default, so it trains that team)."""
    return {"mode": PlayMode.CONTEST.value, **options}


def contest_config(options: Mapping[str, Any]) -> LearningConfig:
    """The learning policy's config from a ``[policy]`` table (see the module's text)."""
    options = team_options(options)
    fresh = coerce(bool, options.pop(FRESH, False), f"policy.{FRESH}")
    if fresh:
        if options.get("qtables") is not None:
            raise ConfigError(
                "policy.fresh: starts from empty tables; leave out policy.qtables (--qtables)"
            )
        return LearningConfig.from_mapping(options)
    if options.get("qtables") is None:
        shipped = shipped_path()
        if shipped is not None:
            options["qtables"] = str(shipped)
    config = LearningConfig.from_mapping(options)
    if config.qtables is None or any(k.startswith("epsilon_") for k in options):
        return config
    rate = knowledge_io.read_header(config.qtables).get("contest_epsilon")
    if rate is None:
        return config  # a file of earlier days: its own schedule on its clock
    return dataclasses.replace(config, epsilon=EpsilonSchedule(float(rate), float(rate), 1))
