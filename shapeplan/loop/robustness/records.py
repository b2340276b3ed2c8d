"""The study file: one JSON line per finished trial, read back, and reopened to resume its study.

Each line is appended and flushed as its trial completes, so an interrupted study loses only the
trials in flight. :func:`read_records` skips a partly written last line; :func:`open_study_file`
refuses to resume a file written by another study and drops such a line before appending.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from ...errors import InputError
from .study import LAPS, SUCCESS_ERROR_M, Study, draw

__all__ = ["read_records", "open_study_file"]


def read_records(path: str | os.PathLike) -> list[dict]:
    """The JSON lines of a study file (a partly written last line, from an interrupted run, is skipped).

    Raises:
        InputError: A complete line is not a trial record (``option="out"``).
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    if not text.endswith("\n"):
        lines = lines[:-1]  # the trial in flight when the study stopped
    records = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            record = None
        if not isinstance(record, dict) or not isinstance(record.get("id"), int) or "inputs" not in record:
            raise InputError(f"{path}:{number} is not a trial line of a robustness study; give another --out",
                             option="out")
        records.append(record)
    return records


def _check_same_study(study: Study, records: Iterable[dict], path) -> None:
    """Refuse to resume a file written by another study (robot, seed, motions or ranges differ)."""
    for record in records:
        index = record["id"]
        if index >= study.trials:
            continue
        inputs = draw(study, index)
        stored = record["inputs"]
        same = (record.get("robot") == study.robot and record.get("seed") == study.seed
                and record.get("method", "exact") == study.method
                and record.get("tolerance_m", SUCCESS_ERROR_M) == study.tolerance
                and record.get("delay_s", 0.0) == study.delay and record.get("laps", LAPS) == study.laps
                and record.get("motion") == study.motion(index) and stored.get("mismatch") == list(inputs.mismatch)
                and stored.get("noise") == inputs.noise and (stored.get("impulse") is None) == (study.push_max == 0)
                and (study.push_max == 0 or stored.get("push_per_kg") == inputs.push_per_kg))
        if not same:
            other = (f"input delay {record.get('delay_s', 0.0):g} s, not {study.delay:g} s"
                     if record.get("delay_s", 0.0) != study.delay else
                     f"{record.get('laps', LAPS)} laps, not {study.laps}" if record.get("laps", LAPS) != study.laps
                     else "other draws")
            raise InputError(f"{path} holds trial {index} of another study ({record.get('robot')} "
                             f"{record.get('motion')}, seed {record.get('seed')}, {other}); resume it with the "
                             "options it was started with, or write to another --out", option="resume")


def open_study_file(path: Path, study: Study, resume: bool) -> tuple[list[dict], object]:
    """The records already in ``path`` (on resume) and the file, opened for appending."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not (resume and path.exists()):
        return [], path.open("w", encoding="utf-8")
    records = read_records(path)
    _check_same_study(study, records, path)
    with path.open("r+", encoding="utf-8") as fh:  # drop a partly written last line
        text = fh.read()
        if text and not text.endswith("\n"):
            fh.seek(0)
            fh.truncate(len(text.encode("utf-8")) - len(text.rsplit("\n", 1)[-1].encode("utf-8")))
    return records, path.open("a", encoding="utf-8")
