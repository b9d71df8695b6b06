"""Drivers of the team core besides TCP (:mod:`herdteam.runtime`): in-process and replay."""
