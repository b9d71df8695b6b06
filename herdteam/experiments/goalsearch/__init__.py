"""Cooperative goal search (paper Section 4, Fig. 15-18, Tables 4-6) against reference [2].

Modules: ``config``/``configfile`` (settings), ``env`` (the world), ``proposed`` (the
paper's method), ``ref2``/``ref2_model`` (the baseline), ``independent`` (no sharing),
``trial``/``methods``/``runner`` (running), ``plots`` and ``cli``.
"""
