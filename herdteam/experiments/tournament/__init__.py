"""``herdteam tournament``: a round-robin league between policies.

:mod:`.spec` says what a league is (policies, maps, games, the seed rule), :mod:`.play`
plays one game in process and keeps its record, :mod:`.league` runs the games
resumably through the one job runner and tallies them, :mod:`.report` writes the table.
Playing over TCP is wiring, in :mod:`herdteam.cli.tournament`.
"""
