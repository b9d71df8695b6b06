"""The sans-I/O team core: a client session per connection and the team's step logic.

Bytes and typed messages go in, bytes to write and actions to send come out; no sockets,
no threads, no clock of its own (the clock is injected). The asyncio TCP driver
(:mod:`herdteam.runtime`), the in-process driver over ``fake_massim.core`` and the replay
driver (:mod:`herdteam.drivers`) all feed the same objects, so they agree by construction.
"""
