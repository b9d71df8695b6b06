"""XML bombs are refused quickly and in bounded memory (checked in a capped subprocess)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

BILLION_LAUGHS = (
    b'<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
    + b"".join(
        b'<!ENTITY lol%d "%s">' % (i, (b"&lol%d;" % (i - 1) if i > 1 else b"&lol;") * 10)
        for i in range(1, 10)
    )
    + b']><message type="bye" timestamp="&lol9;"/>'
)
QUADRATIC = (
    b'<?xml version="1.0"?><!DOCTYPE q [<!ENTITY a "' + b"x" * 50000 + b'">]>'
    b'<message type="pong" timestamp="1"><payload value="' + b"&a;" * 50000 + b'"/></message>'
)
EXTERNAL = (
    b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY ext SYSTEM "file:///etc/passwd">]>'
    b'<message type="pong" timestamp="1"><payload value="&ext;"/></message>'
)
PARAMETER = (
    b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY % p SYSTEM "http://127.0.0.1:9/x.dtd"> %p;]>'
    b'<message type="bye" timestamp="1"/>'
)
UNDECLARED_ENTITY = b'<message type="pong" timestamp="1"><payload value="&zzz;"/></message>'
DEEP = b"<message>" + b"<a>" * 100000 + b"</a>" * 100000 + b"</message>"

BOMBS = {
    "billion_laughs": BILLION_LAUGHS,
    "quadratic": QUADRATIC,
    "external": EXTERNAL,
    "parameter": PARAMETER,
    "undeclared": UNDECLARED_ENTITY,
    "deep": DEEP,
}

# The child caps its own address space at 1 GiB and must finish within the timeout. It
# times the refusals on its CPU clock: work that load cannot stretch (wall time would
# count the time spent waiting for a core on a busy machine).
CHILD = textwrap.dedent(
    """
    import resource, sys, time
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
    from herdteam.errors import ProtocolError
    from herdteam.protocol import codec
    raw = sys.stdin.buffer.read()
    start = time.process_time()
    for decode in (codec.decode_server_message, codec.decode_agent_message, codec.decode_message):
        try:
            decode(raw)
        except ProtocolError as exc:
            print("refused:", exc.reason)
        else:
            print("ACCEPTED")
    print("seconds", time.process_time() - start)
    """
)


@pytest.mark.parametrize("name", sorted(BOMBS))
def test_bombs_are_refused_fast_in_bounded_memory(name: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", CHILD],
        input=BOMBS[name],
        capture_output=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    out = proc.stdout.decode()
    assert "ACCEPTED" not in out
    assert out.count("refused:") == 3
    seconds = float(out.rsplit("seconds", 1)[1])
    assert seconds < 5.0  # CPU seconds, a generous bound: refusals take microseconds
