"""A small corpus of damaged files, for the tests that walk every reader of the workbench over them.

Each damage turns what a reader should get (the bytes of a good file, and the kind of file it is) into what it
may get instead: binary bytes, the file cut mid-way, nothing, another encoding, a directory in its place, words
where numbers go. ``make(folder, name, good, damage)`` writes one and returns its path.
"""
from __future__ import annotations

import os
from pathlib import Path

DAMAGES = ("binary", "cut", "empty", "utf16", "latin1", "directory", "words")
TEXT_ONLY = ("utf16", "latin1")  # the encodings: damages of a text file (a binary one has none)


def binary(good: bytes) -> bytes:
    """Bytes no text file holds: every byte value, NUL first, repeated."""
    return bytes(range(256)) * 8


def cut(good: bytes) -> bytes:
    """The file cut mid-way where no reader could take it for a whole, shorter file (a text cut at a line's end
    may read as one: nobody can tell): a YAML file inside the first flow list or mapping past its first third, a CSV
    file just after the first comma of a line past its middle; a binary file in the middle."""
    if b"\0" in good:
        return good[:len(good) // 2]
    import re

    flow = re.compile(rb":\s*[\[{]").search(good, len(good) // 3) or re.compile(rb":\s*[\[{]").search(good)
    if flow:
        return good[:flow.end() + 2]
    line = good.find(b"\n", len(good) // 2) + 1
    comma = good.find(b",", line)
    return good[:comma + 1] if comma > 0 else good[:len(good) // 2]


def utf16(good: bytes) -> bytes:
    """The same text saved as UTF-16 (with its byte order mark), as some editors on Windows save it."""
    return good.decode("utf-8").encode("utf-16")


def latin1(good: bytes) -> bytes:
    """The text with a Latin-1 comment line (é as the single byte 0xe9): not UTF-8."""
    return b"# r\xe9glage\n" + good


def make(folder: Path, name: str, good: bytes, damage: str, words: bytes | None = None) -> Path:
    """``folder / name`` holding ``good`` damaged by ``damage`` (``words``: the file with words where numbers go,
    which only the caller knows how to write). Returns the path."""
    path = Path(folder) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if damage == "directory":
        os.mkdir(path)
        (path / "inside.txt").write_text("a directory where a file should be\n")
        return path
    content = {"binary": binary, "cut": cut, "utf16": utf16, "latin1": latin1}.get(damage)
    if damage == "empty":
        data = b""
    elif damage == "words":
        if words is None:
            raise ValueError("the words damage needs the caller's file with words where numbers go")
        data = words
    else:
        data = content(good)
    path.write_bytes(data)
    return path
