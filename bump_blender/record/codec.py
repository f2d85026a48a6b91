r"""Bytes on the command line and in the bumprc: ``"\\'\\n"`` -> ``b"'\n"`` and back."""

from __future__ import annotations

__all__ = ["format_bytes", "parse_bytes"]

_ESCAPES = {
    "\\": b"\\", "'": b"'", '"': b'"', "n": b"\n", "r": b"\r", "t": b"\t", "0": b"\0",
    "a": b"\a", "b": b"\b", "f": b"\f", "v": b"\v", "e": b"\x1b",
}


def parse_bytes(text: str | bytes) -> bytes:
    r"""Turn a command-line or config string with backslash escapes into bytes.

    ``\n \r \t \0 \a \b \f \v \\ \' \"``, ``\e`` (ESC) and ``\xHH`` are understood; other
    characters stand for themselves (non-ASCII ones in UTF-8).  Shells make the report's
    command awkward to type, so ``"'\n"`` and ``"\'\n"`` both give ``b"'\n"``.
    Raises ValueError on an unknown or incomplete escape, rather than guessing.  Bytes are
    returned unchanged (already parsed, e.g. from :func:`load_config`).
    """
    if isinstance(text, bytes | bytearray):
        return bytes(text)
    out = bytearray()
    i = 0
    while i < len(text):
        ch = text[i]
        if ch != "\\":
            out += ch.encode("utf-8")
            i += 1
            continue
        if i + 1 >= len(text):
            raise ValueError(f"{text!r}: a lone backslash at the end")
        esc = text[i + 1]
        if esc == "x":
            digits = text[i + 2:i + 4]
            if len(digits) != 2 or not all(c in "0123456789abcdefABCDEF" for c in digits):
                raise ValueError(f"{text!r}: \\x needs two hex digits")
            out.append(int(digits, 16))
            i += 4
        elif esc in _ESCAPES:
            out += _ESCAPES[esc]
            i += 2
        else:
            raise ValueError(f"{text!r}: unknown escape \\{esc}")
    return bytes(out)


def format_bytes(data: bytes) -> str:
    """The inverse of :func:`parse_bytes` for messages: ``b"'\\n"`` -> ``'\\n``."""
    out = []
    names = {v[0]: k for k, v in _ESCAPES.items() if k not in "'\"0"}
    for byte in data:
        if byte in names:
            out.append("\\" + names[byte])
        elif 0x20 <= byte < 0x7F:
            out.append(chr(byte))
        else:
            out.append(f"\\x{byte:02x}")
    return "".join(out)
