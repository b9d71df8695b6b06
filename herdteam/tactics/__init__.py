"""General herding tactics, shared by the rule-based baseline and the learning team.

Movement on the grid (:mod:`~herdteam.tactics.navigation`: feasible moves, greedy steps,
BFS distance fields), exploration of the map (:mod:`~herdteam.tactics.explore`), cow
clustering into herds (:mod:`~herdteam.tactics.herd`) and the corral's geometry
(:mod:`~herdteam.tactics.corral`: entrances, the discovery lap, zones). Pure functions of
the team view and the perceptions; no policy and no learning lives here.
"""
