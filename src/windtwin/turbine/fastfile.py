"""A reader for OpenFAST's value-label input format (.fst, ElastoDyn, AeroDyn, ServoDyn,
AirfoilInfo), tolerant of the spellings OpenFAST v3 to v5 accept.

An OpenFAST input line holds one or more values, then a label, then a free description:
``   63.0   TipRad   - The distance from the rotor apex to the blade tip (meters)``.
Section rules (``---- ... ----``, ``==== ... ====``) and lines starting with ``!`` or ``#``
are comments. The module files (.fst, ElastoDyn, AeroDyn, ServoDyn and their blade and tower
files) begin with two header lines, a rule and a free title, which OpenFAST reads as text
and never as values (the title of the rosco package's MHK deck reads "Floating MHK
turbine ...": read as a value line it would set MHK). Tables follow a count line
(``NumAlf``, ``NBlInpSt``, ``NumBlNds``...): some header lines, then the rows (OpenFAST
documentation, "Input file formats").

Labels are matched as OpenFAST matches them, without regard to case, and an array index may
be written with or without parentheses: ElastoDyn's ``BldFile(1)`` of the v3 decks is
``BldFile1`` in the v4 and v5 decks (IEA-15-240-RWT, BAR_10, NREL-2p8-127 of the rosco
package), likewise ``BldFlDmp(1)``/``BldFlDmp1``, ``TwrFADmp(1)``/``TwrFADmp1``,
``PreCone(1)``/``PreCone1``. Numbers must be finite (a NaN or Inf is refused, with its line).
The file is read through `windtwin.yamlio.read_text` (size limit, UTF-8). Every error is an
InputError naming the file and the line.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import numpy as np

from windtwin.errors import InputError
from windtwin.yamlio import read_text

MAX_BYTES = 16 * 1024 * 1024  # the largest text file of a rosco deck is about 1 MB


def _is_comment(line: str) -> bool:
    text = line.strip()
    return (
        not text
        or text[0] in "!#"
        or text.startswith("---")
        or text.startswith("===")
    )


def _tokens(line: str) -> list[str]:
    text = line.replace(",", " ")
    if '"' not in text and "'" not in text:
        return text.split()  # the same tokens as shlex's, ten times faster (a table row)
    try:
        return shlex.split(text, posix=True, comments=False)
    except ValueError:  # an unbalanced quote: fall back on whitespace
        return text.split()


def label_key(label: str) -> str:
    """The form labels are compared in: lower case, array parentheses dropped
    (``BldFile(1)`` and ``bldfile1`` are one label)."""
    return label.lower().replace("(", "").replace(")", "")


def _parses(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _is_number(token: str) -> bool:
    """A finite number (NaN and Inf are not accepted as values of a turbine)."""
    return _parses(token) and math.isfinite(float(token))


def _label_index(tokens: list[str]) -> int:
    """Where the label stands: after the value, or after a run of numeric values (a list
    such as ``0, 0, 0   TwrGagNd``); the words after it are description, never labels
    (a v3 .fst has no MHK line, but its Patm line says "used only for an MHK turbine")."""
    index = 1
    if tokens and _parses(tokens[0]):
        while index < len(tokens) and _parses(tokens[index]):
            index += 1
    return index


class FastFile:
    """One OpenFAST text input file, read into memory with a cursor for sequential reads.

    header_lines: lines at the top that are text, never values (2 for the module files;
    0 for AirfoilInfo files, whose header lines are ! comments anyway).
    """

    def __init__(self, path: str | Path, header_lines: int = 2, field: str = "file"):
        self.path = Path(path)
        self.lines = read_text(self.path, field, MAX_BYTES).splitlines()
        if not any(not _is_comment(line) for line in self.lines[header_lines:]):
            raise InputError(field, str(self.path), "an OpenFAST input file (it holds no value lines)")
        self.first_line = min(header_lines, len(self.lines))
        self.cursor = self.first_line
        self._tokens: list[list[str] | None] = [None] * len(self.lines)

    def tokens(self, index: int) -> list[str]:
        """The tokens of line `index` (split once)."""
        if self._tokens[index] is None:
            self._tokens[index] = _tokens(self.lines[index])
        return self._tokens[index]

    def where(self, index: int | None = None) -> str:
        """`file, line n` (1-based) for error messages."""
        if index is None:
            return str(self.path)
        return f"{self.path}, line {index + 1}"

    def find(self, label: str, start: int | None = None, required: bool = True,
             anywhere: bool = False) -> int | None:
        """Index of the next value line (from `start`, default the cursor) whose label is
        `label`; moves the cursor past it. `anywhere`: the word may also be the first token
        (a table's column-name line)."""
        wanted = label_key(label)
        begin = self.cursor if start is None else max(start, self.first_line)
        for index in range(begin, len(self.lines)):
            if _is_comment(self.lines[index]):
                continue
            tokens = self.tokens(index)
            if anywhere:
                found = any(label_key(token) == wanted for token in tokens)
            else:
                at = _label_index(tokens)
                found = at < len(tokens) and label_key(tokens[at]) == wanted
            if found:
                self.cursor = index + 1
                return index
        if required:
            raise InputError(label, None, "a line with this label", where=str(self.path))
        return None

    def has(self, label: str) -> bool:
        """Whether a value line with this label exists (the cursor is kept)."""
        cursor = self.cursor
        found = self.find(label, start=0, required=False) is not None
        self.cursor = cursor
        return found

    def values(self, label: str, start: int | None = None) -> tuple[list[str], int]:
        """The value tokens in front of `label` and the line index."""
        index = self.find(label, start)
        tokens = self.tokens(index)
        return tokens[:_label_index(tokens)], index

    def raw(self, label: str, start: int | None = None) -> tuple[str, int]:
        tokens, index = self.values(label, start)
        return tokens[0], index

    def float(self, label: str, start: int | None = None, default: float | None = None) -> float:
        token, index = self.raw(label, start)
        if not _is_number(token):
            if default is not None and token.strip('"').lower() == "default":
                return default
            raise InputError(label, token[:40], "a finite number", where=self.where(index))
        return float(token)

    def int(self, label: str, start: int | None = None) -> int:
        token, index = self.raw(label, start)
        try:
            return int(token)
        except ValueError:
            raise InputError(label, token[:40], "an integer", where=self.where(index)) from None

    def bool(self, label: str, start: int | None = None) -> bool:
        token, index = self.raw(label, start)
        lowered = token.lower()
        if lowered in ("true", "t"):
            return True
        if lowered in ("false", "f"):
            return False
        raise InputError(label, token[:40], "True or False", where=self.where(index))

    def string(self, label: str, start: int | None = None) -> str:
        token, _ = self.raw(label, start)
        return token

    def list_after(self, label: str, count: int) -> list[str]:
        """`count` quoted strings: the value of line `label` and the lines that follow
        (AeroDyn's AFNames)."""
        first, index = self.raw(label)
        items = [first]
        position = index + 1
        while len(items) < count:
            if position >= len(self.lines):
                raise InputError(label, f"{len(items)} entries", f"{count} entries", where=self.where(index))
            if not _is_comment(self.lines[position]):
                items.append(self.tokens(position)[0])
            position += 1
        self.cursor = position
        return items

    def file_path(self, label: str, start: int | None = None) -> Path:
        """The existing file named by `label`, relative to this file's folder (as OpenFAST
        resolves it)."""
        token, index = self.raw(label, start)
        path = (self.path.parent / token.lstrip("@")).resolve()
        if not path.is_file():
            raise InputError(label, token[:80], f"an existing file (not found: {path})",
                             where=self.where(index))
        return path

    def table(self, count_label: str, min_columns: int, start: int | None = None,
              header: str | None = None) -> tuple[np.ndarray, int]:
        """The numeric table announced by the count line `count_label`.

        Header lines (column names, units) and comments before the first row are skipped;
        when other value lines sit between the count and the table (ElastoDyn's NBlInpSt),
        `header` names a column label of the table's header line to start after.
        Returns (rows x columns array, index of the first row). A short, truncated or
        non-numeric (or NaN) table raises InputError naming the file and the line.
        """
        n_rows = self.int(count_label, start)
        count_index = self.cursor - 1
        if n_rows < 1:
            raise InputError(count_label, n_rows, "at least 1 table row", where=self.where(count_index))
        if header is not None:
            self.find(header, anywhere=True)
        index = self.cursor
        while index < len(self.lines):
            tokens = self.tokens(index)
            if not _is_comment(self.lines[index]) and tokens and _parses(tokens[0]):
                break  # the first row (a NaN in it is refused below, with its line)
            index += 1
        first = index
        rows: list[list[float]] = []
        while len(rows) < n_rows:
            if index >= len(self.lines):
                raise InputError(
                    f"{count_label} table", f"{len(rows)} rows",
                    f"{n_rows} rows (file ends early)", where=self.where(len(self.lines) - 1))
            line = self.lines[index]
            tokens = self.tokens(index)
            numbers = []
            for token in tokens[:min_columns] if len(tokens) >= min_columns else tokens:
                if not _is_number(token):
                    break
                numbers.append(float(token))
            if len(numbers) < min_columns:
                raise InputError(
                    f"{count_label} table row {len(rows) + 1}", line.strip()[:60],
                    f"at least {min_columns} finite numbers", where=self.where(index))
            # keep every further numeric column
            for token in tokens[min_columns:]:
                if not _is_number(token):
                    break
                numbers.append(float(token))
            rows.append(numbers)
            index += 1
        width = min(len(r) for r in rows)
        self.cursor = index
        return np.array([r[:width] for r in rows], dtype=float), first

    def columns(self, header_label: str, count_label: str) -> tuple[dict[str, np.ndarray], int]:
        """The table after the count line `count_label` whose column-name line holds
        `header_label`, as ({column name in label_key form: values}, first row index)."""
        header_index = self.find(header_label, start=0, anywhere=True)
        names = self.tokens(header_index)
        self.cursor = self.first_line
        rows, first = self.table(count_label, len(names), header=header_label)
        return {label_key(name): rows[:, i] for i, name in enumerate(names)}, first
