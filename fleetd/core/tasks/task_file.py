"""Task files: CSV with a header row ``x,y`` and an optional ``priority`` column."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path


class TaskFileError(ValueError):
    """The task file cannot be read at all (missing, not CSV, no ``x,y`` header)."""


@dataclass(frozen=True, slots=True)
class TaskRow:
    """One row of a task file.

    Attributes
    ----------
    line : int
        Line number in the file (the header is line 1).
    x, y : float
        Goal, m (NaN when the cell did not hold a number; see ``problem``).
    priority : int
        0 when the file has no ``priority`` column.
    problem : str
        Why the row cannot become a task ("" when it can).
    """

    line: int
    x: float
    y: float
    priority: int = 0
    problem: str = ""


def read_task_file(path: Path) -> list[TaskRow]:
    """Every data row of a task file, in file order; malformed rows carry their problem.

    Raises
    ------
    TaskFileError
        Naming the file: unreadable, empty, or a header without ``x`` and ``y`` columns.
    """
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as error:
        raise TaskFileError(f"{path}: cannot read the task file ({error.strerror})") from error
    reader = csv.DictReader(text.splitlines())
    header = [name.strip() for name in (reader.fieldnames or [])]
    if "x" not in header or "y" not in header:
        raise TaskFileError(
            f"{path}: the first row must be a header with columns x,y (and optionally "
            f"priority), got {','.join(header) or 'nothing'}"
        )
    reader.fieldnames = header
    rows = []
    for record in reader:
        rows.append(_row(reader.line_num, record))
    return rows


def _row(line: int, record: dict[str, str | None]) -> TaskRow:
    values: dict[str, float] = {}
    for column in ("x", "y"):
        text = (record.get(column) or "").strip()
        try:
            values[column] = float(text)
        except ValueError:
            return TaskRow(line, math.nan, math.nan, 0, f"{column} is not a number: {text!r}")
        if not math.isfinite(values[column]):
            return TaskRow(line, math.nan, math.nan, 0, f"{column} must be finite, got {text}")
    priority_text = (record.get("priority") or "").strip()
    priority = 0
    if priority_text:
        try:
            priority = int(priority_text)
        except ValueError:
            problem = f"priority is not an integer: {priority_text!r}"
            return TaskRow(line, values["x"], values["y"], 0, problem)
    return TaskRow(line, values["x"], values["y"], priority)
