"""Reading a scenario file: size limit, UTF-8 check, a BOM removed. Missing files raise OSError
(the CLI turns that into a usage error)."""

from __future__ import annotations

import errno
from pathlib import Path

from atcctl.diagnostics import Diagnostic, Severity, Span

MAX_SOURCE_BYTES = 1 << 20


def _position(data: bytes, offset: int) -> tuple[int, int]:
    line = data.count(b"\n", 0, offset) + 1
    start = data.rfind(b"\n", 0, offset) + 1
    column = len(data[start:offset].decode("utf-8", errors="replace")) + 1
    return line, column


def read_source(path: Path | str) -> tuple[str | None, list[Diagnostic]]:
    """The file's text, or None and the diagnostic that says why it cannot be read as one."""
    name = str(path)
    p = Path(path)
    if not p.is_file():
        # a directory, a FIFO or a device (/dev/zero) is not a scenario: never read it
        kind = "a directory" if p.is_dir() else "not a regular file"
        raise (
            OSError(errno.EINVAL, f"{kind}, not a scenario file", name)
            if p.exists()
            else (FileNotFoundError(errno.ENOENT, "No such file or directory", name))
        )
    with p.open("rb") as f:
        data = f.read(MAX_SOURCE_BYTES + 1)
    return decode_source(data, name)


def decode_source(data: bytes, name: str) -> tuple[str | None, list[Diagnostic]]:
    """``data`` (at most MAX_SOURCE_BYTES + 1 of a file's or a stream's bytes, named ``name``)
    as a scenario's text, or None and the diagnostic that says why it is not one."""
    if len(data) > MAX_SOURCE_BYTES:
        return None, [
            Diagnostic(
                "E011",
                Severity.ERROR,
                f"the file is larger than {MAX_SOURCE_BYTES >> 20} MiB, the most a scenario "
                "file may be",
                None,
                "check the path: this is too large to be a scenario file",
            )
        ]
    nul = data.find(b"\x00")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line, column = _position(data, e.start)
        return None, [
            Diagnostic(
                "E010",
                Severity.ERROR,
                f"the file is not UTF-8 text: byte 0x{data[e.start]:02x} at line {line}, "
                f"column {column} is not valid UTF-8",
                Span.point(name, line, column),
                "save the file as UTF-8 (is it a binary file or another encoding?)",
            )
        ]
    if nul != -1:
        line, column = _position(data, nul)
        return None, [
            Diagnostic(
                "E010",
                Severity.ERROR,
                f"the file is not text: it contains a NUL byte at line {line}, column {column}",
                Span.point(name, line, column),
                "is this a binary file? scenario files are UTF-8 text",
            )
        ]
    # One kind of line break, the parser's: CRLF and lone CR become "\n" (columns unchanged).
    text = text.removeprefix("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    return text, []
