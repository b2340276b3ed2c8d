"""Reading a URDF's text: the file or string, its XML with every element's line, and its numbers.

:class:`_Reader` is the state of one parse: it reads numbers and vectors as urdfdom does (a
decimal number, finite), collects one warning line per convention accepted, and makes each
:class:`~shapeplan.errors.ModelError` name the file, line and element at fault.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ..errors import ModelError

__all__: list[str] = []

# A decimal number as urdfdom reads it; Python's float() also takes "1_0", "inf", "nan".
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class _Reader:
    """State of one parse: where we are, for messages."""

    def __init__(self, path: Path | None, lines: dict):
        self.path = path
        self.lines = lines
        self.label = path.name if path is not None else "<string>"
        #: One line per convention accepted.
        self.warnings: list[str] = []
        #: Changes to the tree for the text Pinocchio gets, applied once validation is done.
        self.edits: list = []

    def warn(self, who: str, el: ET.Element | None, message: str) -> None:
        line = self.lines.get(el) if el is not None else None
        self.warnings.append(f"{who}{f' (line {line})' if line else ''}: {message}")

    def error(self, message: str, el: ET.Element | None = None, element: str | None = None) -> ModelError:
        line = self.lines.get(el) if el is not None else None
        if element and not message.startswith(element):
            message = f"{element}: {message}"
        return ModelError(message, path=self.path, element=element, line=line)

    def number(self, el: ET.Element, attr: str, element: str, *, default: float | None = None) -> float:
        text = el.get(attr)
        if text is None:
            if default is None:
                raise self.error(f"<{el.tag}> has no '{attr}' attribute", el, element)
            return default
        return self._to_float(text.strip(), f'<{el.tag} {attr}="{text}">', el, element)

    def vector(self, el: ET.Element | None, attr: str, element: str, default=(0.0, 0.0, 0.0)) -> np.ndarray:
        if el is None or el.get(attr) is None:
            return np.array(default, dtype=float)
        text = el.get(attr)
        parts = text.split()
        what = f'<{el.tag} {attr}="{text}">'
        if len(parts) != 3:
            raise self.error(f"{what} must have 3 numbers, got {len(parts)}", el, element)
        return np.array([self._to_float(p, what, el, element) for p in parts])

    def _to_float(self, text: str, what: str, el: ET.Element, element: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is not None and math.isfinite(value) and _NUMBER.fullmatch(text):
            return value
        if value is not None and not math.isfinite(value):  # "inf", "nan", also "1e400"
            raise self.error(f"{what} is not finite ('{text}')", el, element)
        raise self.error(f"{what} is not a number ('{text}')", el, element)


def _load_text(source, path) -> tuple[bytes, Path | None]:
    """The bytes to parse and the file they came from."""
    if isinstance(source, bytes):
        return source, (Path(path) if path is not None else None)
    if isinstance(source, str) and (path is not None or source.lstrip().startswith("<")
                                    or "\n" in source or not source.strip()):
        try:
            return source.encode("utf-8"), (Path(path) if path is not None else None)
        except UnicodeEncodeError as exc:
            raise ModelError(f"URDF text cannot be encoded as UTF-8: {exc}", path=path) from None
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"parse_urdf() takes a path or URDF text, not {type(source).__name__}")
    file = Path(source)
    try:
        if not file.exists():
            raise ModelError("file does not exist", path=file)
        if file.is_dir():
            raise ModelError("is a directory, not a URDF file", path=file)
        return file.read_bytes(), file
    except OSError as exc:
        raise ModelError(f"cannot be read: {exc.strerror or exc}", path=file) from None


def _parse_xml(data: bytes, path: Path | None) -> tuple[ET.Element, dict]:
    """ElementTree from expat, with the 1-based line of every element (ElementTree drops it)."""
    builder = ET.TreeBuilder()
    lines: dict = {}
    parser = expat.ParserCreate()
    parser.buffer_text = True

    def start(tag, attrs):
        lines[builder.start(tag, attrs)] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise ModelError(f"not well-formed XML: {expat.ErrorString(exc.code)} "
                         f"(line {exc.lineno}, column {exc.offset + 1})",
                         path=path, line=exc.lineno) from None
    return builder.close(), lines
