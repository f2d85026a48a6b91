"""The recorder's one exception family: :class:`RecordError` (a frame could not be recorded)
and :class:`ConfigError` (the bumprc holds something bump does not understand)."""

from __future__ import annotations

__all__ = ["ConfigError", "RecordError"]


class RecordError(Exception):
    """Recording a frame failed; the message names the frame and what happened.

    ``reason`` is one of ``"open"`` (the port cannot be opened), ``"vanished"`` (the port went
    away: a read or write failed), ``"timeout"`` (no acknowledgement after all the attempts),
    ``"wrong-answer"`` (the recorder sent bytes that are not the acknowledgement; they are in
    ``received``) and ``"closed"`` (``record`` called on a closed Recorder).
    """

    def __init__(self, message: str, *, reason: str, frame: int | None = None,
                 received: bytes = b""):
        super().__init__(message)
        self.reason = reason
        self.frame = frame
        self.received = received


class ConfigError(ValueError):
    """The bumprc file is not valid TOML or holds a key or value bump does not understand."""
