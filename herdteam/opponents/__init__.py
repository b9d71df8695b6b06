"""Rule-based opponent teams to train and test against (docs/opponents.md).

Each is a :class:`~herdteam.policy.TeamPolicy` registered by name in
:mod:`herdteam.policies`: ``formation`` (after the 2008 Jason team), ``strombom`` (the
Strömbom collect/drive heuristic per shepherd), ``brainbug`` (after the 2010 winner),
``raider`` (herds some, steals and blocks the rest of the time), and, held out of
training, ``jason`` (the 2008 Jason team's rules taken literally) and ``contester``
(fights for the herds the other team works). They share the herding tactics of
:mod:`herdteam.tactics` and the plumbing of :class:`~.base.RuleTeam`.
"""
