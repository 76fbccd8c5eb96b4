"""Reading the text files a user hands over (params files, tool paths, study specs, a bag's metadata, a model
file): UTF-8, or one line naming the file and what is wrong with it.

Every reader of such a file takes its text from ``read_text`` and its YAML from ``read_yaml``, so that a damaged
file (binary bytes, another encoding, a directory in its place, YAML cut mid-way) is refused the same way
everywhere, with the reader's own error type and without a traceback.
"""
from __future__ import annotations

import codecs
from pathlib import Path

UTF16_32 = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"), (codecs.BOM_UTF16_LE, "UTF-16"),
            (codecs.BOM_UTF16_BE, "UTF-16"))  # the UTF-32 marks first: UTF-32 LE's starts with UTF-16 LE's


def read_text(path, what: str, error: type[Exception] = ValueError) -> str:
    """The text of ``path``, ``what`` it should be (``a params file``), as UTF-8 (a byte order mark allowed);
    ``error`` (the reader's own type) naming the file and what is wrong: not there, a directory, unreadable,
    binary bytes, UTF-16 or UTF-32, not UTF-8."""
    path = Path(path)
    if path.is_dir():
        raise error(f"{path}: a directory, not {what}")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: no such file (it should be {what})") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    return decode(data, path, what, error)


def decode(data: bytes, path, what: str, error: type[Exception] = ValueError) -> str:
    """``data`` (the bytes of ``path``) as UTF-8 text, or ``error`` saying why it is not text of that kind."""
    for mark, name in UTF16_32:
        if data.startswith(mark):
            raise error(f"{path}: {name} text; {what} is read as UTF-8: save it as UTF-8")
    nul = data.find(b"\0")
    if nul >= 0:
        raise error(f"{path}: binary data (a NUL byte at byte {nul}), not {what}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise error(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}, column {column}); save "
                    f"{what} as UTF-8") from None


def read_yaml(path, what: str, error: type[Exception] = ValueError, text: str | None = None):
    """The YAML document of ``path`` (``text``: its text, already read), or ``error`` in one line: the file's
    problem (``read_text``) or where its YAML breaks and how."""
    import yaml

    if text is None:
        text = read_text(path, what, error)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{path}: {yaml_problem(exc)}") from None


def yaml_problem(exc) -> str:
    """A YAML error in one line: where (line, column) and what (``not valid YAML at line 7, column 10: ...``)."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    return f"not valid YAML{where}: {f'{context}, ' if context else ''}{problem}"
