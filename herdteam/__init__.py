"""herdteam: MAPC 2008 herder agents with Q-learning and knowledge transfer."""

__version__ = "0.1.0"
