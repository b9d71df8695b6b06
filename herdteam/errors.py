"""The project's exception tree (one root, like httpx's).

Everything herdteam raises on purpose derives from :class:`HerdteamError`, so a caller
(the CLI above all) can catch one class and print a clear message instead of a traceback.

    HerdteamError
    ├── ProtocolError            bad bytes on the wire (carries the raw bytes)
    │   └── FrameTooLarge        a frame grew past the configured cap
    ├── LocalProtocolError       we tried to send what the protocol does not allow
    ├── RecordingError           an unreadable or truncated session recording
    ├── ConfigError              a bad config file or value (names the field)
    ├── QTableFileError          a Q-table file that is unreadable or does not fit
    ├── ResultsError             experiment results (or an output file) missing or unusable
    ├── EnvError                 a bad action for herdteam.env (also a ValueError)
    ├── PolicyCheckError         a policy failing herdteam.testing.check_policy
    └── TransportError           anything network-side (raised as one of its leaves)
        ├── ConnectError         could not connect (after retries)
        └── AuthenticationFailed the server said "fail" for an account
"""

from __future__ import annotations


class HerdteamError(Exception):
    """Root of every error herdteam raises on purpose."""


class ProtocolError(HerdteamError):
    """A frame that is not a valid MASSIM 2008 message.

    ``raw`` holds the offending bytes (possibly cut to ``RAW_KEEP`` bytes for huge
    frames) so a log can show exactly what arrived; ``reason`` says why in words.
    """

    RAW_KEEP = 4096

    def __init__(self, reason: str, raw: bytes = b"") -> None:
        self.reason = reason
        self.raw = bytes(raw[: self.RAW_KEEP])
        self.raw_length = len(raw)
        super().__init__(reason)

    def __str__(self) -> str:
        preview = self.raw[:80].decode("utf-8", "replace").replace("\n", " ")
        if not self.raw:
            return self.reason
        more = "..." if self.raw_length > 80 else ""
        return f"{self.reason} (frame of {self.raw_length} bytes: {preview!r}{more})"


class FrameTooLarge(ProtocolError):
    """The peer sent more than ``max_frame`` bytes without a 0x00 terminator."""


class LocalProtocolError(HerdteamError):
    """Our side broke the protocol (h11's LocalProtocolError): e.g. an action for a
    request we were not sent or already answered. A bug of ours, never the server's."""


class RecordingError(HerdteamError):
    """A session recording that cannot be read."""


class ConfigError(HerdteamError):
    """A configuration file or value that is invalid; the message names the field."""


class QTableFileError(HerdteamError):
    """A Q-table file that cannot be read or does not match the current settings."""


class ResultsError(HerdteamError):
    """Experiment results (or a file to write) that are missing, unreadable or unusable."""


class TransportError(HerdteamError):
    """Network-side failure."""


class ConnectError(TransportError):
    """Could not connect to the server."""


class AuthenticationFailed(TransportError):
    """The server rejected an account's credentials."""

    def __init__(self, username: str) -> None:
        self.username = username
        super().__init__(f"the server rejected the credentials of account {username!r}")
