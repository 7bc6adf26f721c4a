"""Text handling shared by the sensor readers: the file's head, delimiters, cells, numbers, the data table.

Every reader splits its file with these functions, so an error message has
the same shape whatever the format: the file, the 1-based line number and the
column name, e.g. ``log.csv, line 12, column 'ax': not a number: 'abc'``.

Only the head of a file (:data:`HEAD_BYTES`) is decoded into lines, for
format detection and the header. The rows below the header are read by
:func:`read_table` with ``pyarrow.csv`` straight into typed columns (the fast
path). Only when that fails (a broken row, a non-numeric cell, comment lines
between the rows) is the file read again line by line (the slow path), to
find the line and the column of the problem, or to read an irregular file
correctly. No line longer than :data:`MAX_LINE_BYTES` is ever decoded.
"""

from __future__ import annotations

import codecs
import csv
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputFileError
from ..userfiles import check_file, human_bytes
from ..userfiles import read_bytes as _read_checked

#: Largest file read by default [bytes] (1 GiB).
MAX_BYTES = 1 << 30

#: Bytes decoded for format detection and the header (the head of the file).
HEAD_BYTES = 1 << 20

#: Longest line accepted [bytes]; a longer one is no logger export (or has lost its line breaks).
MAX_LINE_BYTES = 1 << 20

#: Bytes looked at to tell text from binary data.
BINARY_CHECK_BYTES = 1 << 16

#: Block size of the fast CSV reader [bytes]; a row may not be longer.
BLOCK_BYTES = 1 << 22

#: Delimiters tried when sniffing, in order of preference on a tie.
DELIMITERS = (",", ";", "\t", "|")

DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", "|": "pipe", " ": "space"}

#: Cells read as a missing value (compared case-insensitively, after stripping).
NAN_TOKENS = frozenset({"", "nan", "-nan", "+nan", "na", "n/a", "null", "none"})

#: The same for pyarrow, which compares case-sensitively.
_ARROW_NULLS = sorted({v for t in NAN_TOKENS for v in (t, t.upper(), t.title(), t.capitalize())}
                      | {"NaN", "-NaN", "+NaN", "#N/A"})

_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+([eE][+-]?\d+)?$")
_DECIMAL_POINT = re.compile(r"^[+-]?\d*\.\d+([eE][+-]?\d+)?$")
_INTEGER = re.compile(r"^[+-]?\d+$")
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

csv.field_size_limit(max(csv.field_size_limit(), MAX_LINE_BYTES))


#: The end of the too-large message of a log.
_LIMIT_HINT = "of one ingest (--max-size); split it into shorter logs or raise the limit"


def _check_file(path: Path, max_bytes: int) -> int:
    """The size of a log once it is a regular file, not empty, not above ``max_bytes`` (:mod:`feedmix.userfiles`)."""
    size = check_file(path, max_bytes, _LIMIT_HINT)
    if size == 0:
        raise InputFileError(path, "file is empty")
    return size


def read_bytes(path: Path, max_bytes: int = MAX_BYTES, limit: int | None = None) -> bytes:
    """The file's bytes (at most ``limit`` of them), after checking that it is a regular file, not empty, not too large."""
    path = Path(path)
    raw = _read_checked(path, max_bytes, limit, _LIMIT_HINT)
    if not raw:
        raise InputFileError(path, "file is empty")
    return raw


def encoding_of(path: Path, raw: bytes) -> str:
    """The encoding of a text export from its first bytes: UTF-16 with BOM, UTF-8 (with or without BOM), else cp1252.

    Refuses binary data: a NUL byte, or other control characters, in the
    first :data:`BINARY_CHECK_BYTES` bytes of a file without a UTF-16 byte-order mark.
    """
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "utf-16"
    head = np.frombuffer(raw[:BINARY_CHECK_BYTES], dtype=np.uint8)
    control = (head < 0x20) & (head != 0x09) & (head != 0x0A) & (head != 0x0D) | (head == 0x7F)
    if control.any():
        offset = int(np.argmax(control))
        raise InputFileError(path, f"binary data, not a text export (byte 0x{head[offset]:02x} at offset {offset})")
    try:
        codecs.getincrementaldecoder("utf-8")().decode(raw, final=False)
    except UnicodeDecodeError:
        return "cp1252"
    return "utf-8-sig"


def decode(path: Path, raw: bytes, final: bool = True) -> str:
    """Decode the bytes of a text export (see :func:`encoding_of`)."""
    enc = encoding_of(path, raw)
    try:
        return codecs.getincrementaldecoder(enc)(errors="strict" if enc != "cp1252" else "replace").decode(
            raw, final=final)
    except UnicodeDecodeError as exc:
        raise InputFileError(path, f"not valid {enc.upper()} text at byte {exc.start}") from None


@dataclass
class Source:
    """A text export as the readers see it: its path, its head decoded into complete lines, and how to read on."""

    path: Path
    lines: list[str]  # the complete lines of the head (all lines when ``complete``)
    encoding: str
    size: int
    complete: bool  # the head is the whole file
    max_bytes: int = MAX_BYTES

    def all_lines(self) -> list[str]:
        """Every line of the file, read line by line (the slow path); a line above :data:`MAX_LINE_BYTES` is an error."""
        if self.complete:
            return self.lines
        out = []
        enc = "utf-8-sig" if self.encoding == "utf-8-sig" else self.encoding
        with open(self.path, encoding=enc, errors="replace" if enc == "cp1252" else "strict", newline="") as f:
            for i, line in enumerate(iter(lambda: f.readline(MAX_LINE_BYTES + 1), "")):
                if len(line) > MAX_LINE_BYTES and not line.endswith(("\n", "\r")):
                    raise InputFileError(self.path, f"line longer than {human_bytes(MAX_LINE_BYTES)}: not a logger "
                                                    "export (or its line breaks are lost)", line=i + 1)
                out.append(line.rstrip("\r\n"))
        return out


def open_source(path: Path, max_bytes: int = MAX_BYTES) -> Source:
    """The :class:`Source` of ``path``: size checks, binary check, the decoded head."""
    path = Path(path)
    size = _check_file(path, max_bytes)
    raw = read_bytes(path, max_bytes, limit=HEAD_BYTES)
    enc = encoding_of(path, raw)
    complete = len(raw) >= size
    text = decode(path, raw, final=complete)
    if enc == "utf-16" and not complete:
        raise InputFileError(path, f"UTF-16 text above {human_bytes(HEAD_BYTES)}; save the export as UTF-8")
    lines = text.splitlines()
    if not complete:
        if len(lines) <= 1:
            raise InputFileError(path, f"line longer than {human_bytes(MAX_LINE_BYTES)}: not a logger export "
                                       "(or its line breaks are lost)", line=1)
        lines = lines[:-1]  # the last one may be cut by the head's end
    return Source(path, lines, enc, size, complete, max_bytes)


def split_row(line: str, delimiter: str) -> list[str]:
    """Cells of one line, quotes removed and whitespace stripped."""
    if '"' not in line:
        return [c.strip() for c in line.split(delimiter)]
    try:
        return [c.strip() for c in next(csv.reader([line], delimiter=delimiter, quotechar='"',
                                                   skipinitialspace=True))]
    except (csv.Error, StopIteration):
        return [c.strip().strip('"') for c in line.split(delimiter)]


def sniff_delimiter(lines: list[str]) -> str:
    """The delimiter that splits ``lines`` (header first) into the same number (> 1) of cells.

    Falls back to the delimiter giving the header the most cells, so a file
    whose rows do not follow its header fails later with a line number.
    """
    sample = [ln for ln in lines[:30] if ln.strip()]
    best, best_count = None, 1
    for delim in DELIMITERS:
        counts = {len(split_row(ln, delim)) for ln in sample}
        if len(counts) == 1 and (n := counts.pop()) > best_count:
            best, best_count = delim, n
    if best is None:
        header_counts = {d: len(split_row(sample[0], d)) for d in DELIMITERS} if sample else {",": 1}
        best = max(header_counts, key=header_counts.get)
    return best


def sniff_decimal(cells: list[str], delimiter: str) -> str:
    """``','`` when the numbers in ``cells`` are written with a decimal comma, else ``'.'``."""
    if delimiter == ",":
        return "."
    comma = sum(bool(_DECIMAL_COMMA.match(c)) for c in cells)
    point = sum(bool(_DECIMAL_POINT.match(c)) for c in cells)
    return "," if comma > point else "."


def is_number(cell: str, decimal: str = ".") -> bool:
    """True when ``cell`` is a number written with ``decimal`` (or a missing-value token)."""
    c = cell.strip()
    if decimal == ",":
        c = c.replace(",", ".")
    return bool(_NUMBER.match(c)) or c.lower() in NAN_TOKENS - {""}


@dataclass
class Table:
    """The cells of a delimited file below its header, with their line numbers.

    ``cells`` maps a header position to a column: a NumPy array (float64 or
    int64, read by the fast path) or a pandas Series of strings.
    """

    path: Path
    names: list[str]
    cells: dict
    lines: np.ndarray  # 1-based line number in the file of each row
    delimiter: str
    decimal: str
    header_line: int
    units: list[str] | None = None
    dropped: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def has(self, name: str) -> bool:
        return name in self.names

    def position(self, name: str) -> int:
        return self.names.index(name)

    def unit_of(self, name: str) -> str | None:
        """The unit written for column ``name`` in a units row, if the file has one."""
        if self.units is None:
            return None
        i = self.position(name)
        return self.units[i] if i < len(self.units) and self.units[i] else None

    def strings(self, name: str) -> pd.Series:
        """Column ``name`` as strings (numbers as the fast path read them)."""
        col = self.cells[self.position(name)]
        if isinstance(col, pd.Series):
            return col
        if col.dtype.kind == "f":
            return pd.Series(np.where(np.isnan(col), "", col.astype(str)), dtype=object)
        return pd.Series(col.astype(str), dtype=object)

    def floats(self, name: str) -> np.ndarray:
        """Column ``name`` as float64 [the file's unit]; missing cells are NaN, other text is an error."""
        col = self.cells[self.position(name)]
        if not isinstance(col, pd.Series):
            return col.astype(np.float64, copy=False)
        s = col.str.strip()
        if self.decimal == ",":
            s = s.str.replace(",", ".", regex=False)
        try:
            return s.astype(np.float64).to_numpy()
        except ValueError:
            pass
        values = pd.to_numeric(s, errors="coerce")
        missing = s.str.lower().isin(NAN_TOKENS)
        bad = values.isna() & ~missing
        if bad.any():
            i = int(np.argmax(bad.to_numpy()))
            raise InputFileError(self.path, f"not a number: {col.iloc[i]!r}", line=int(self.lines[i]), column=name)
        return values.to_numpy(dtype=np.float64)

    def integers(self, name: str) -> np.ndarray | None:
        """Column ``name`` as int64 when every cell is an integer, else None.

        Keeps the precision of epoch clocks in nanoseconds, which float64 would round.
        """
        col = self.cells[self.position(name)]
        if not isinstance(col, pd.Series):
            return col if col.dtype.kind in "iu" else None
        s = col.str.strip()
        if not s.str.fullmatch(_INTEGER.pattern).all():
            return None
        return s.astype(np.int64).to_numpy()

    def drop_rows(self, mask: np.ndarray, reason: str) -> None:
        """Remove the rows where ``mask`` is true, counting them under ``reason``."""
        n = int(mask.sum())
        if n:
            keep = ~mask
            self.cells = {k: (v[keep].reset_index(drop=True) if isinstance(v, pd.Series) else v[keep])
                          for k, v in self.cells.items()}
            self.lines = self.lines[keep]
            self.dropped[reason] = self.dropped.get(reason, 0) + n


def read_table(src: Source, header: int, delimiter: str | None = None, decimal: str | None = None,
               comment: str | None = None, units_row: bool = False, skip_after_header: int = 0,
               names: list[str] | None = None) -> Table:
    """The rows below ``src.lines[header]`` as a :class:`Table`.

    Parameters
    ----------
    src : Source
        The file.
    header : int
        0-based index of the header line.
    delimiter, decimal : str, optional
        Sniffed from the header and the first rows when not given.
    comment : str, optional
        Lines starting with this prefix (after whitespace) are skipped anywhere.
    units_row : bool
        The line after the header (and after ``skip_after_header`` lines) holds one unit per column.
    skip_after_header : int
        Lines between the header and the units row or the data to skip (e.g. Consensys' CAL/RAW row).
    names : list of str, optional
        Column names to use instead of the header's cells (same count).

    A row with more cells than the header is an error; a row with fewer is
    an error too (usually a wrong delimiter), unless it is the last row,
    which a logger cut off by a power loss leaves short: it is dropped and
    counted.
    """
    path, lines = src.path, src.lines
    if header >= len(lines):
        raise InputFileError(path, "no header line", line=header + 1)
    first = header + 1 + skip_after_header
    sample = _data_sample(lines[first + (1 if units_row else 0):], comment)
    if delimiter is None:
        delimiter = sniff_delimiter([lines[header]] + sample)
    header_cells = split_row(lines[header], delimiter)
    names = list(names) if names is not None else header_cells
    units = None
    if units_row:
        if first >= len(lines):
            raise InputFileError(path, "header but no units row and no data rows", line=header + 1)
        units = split_row(lines[first], delimiter)
        first += 1
    # The header may end with a delimiter (Consensys): trailing empty names are no columns.
    width = len(names)
    while width > 1 and not names[width - 1]:
        width -= 1
    if decimal is None:
        cells = [c for ln in sample for c in split_row(ln, delimiter)]
        decimal = sniff_decimal(cells, delimiter)
    if not sample and first >= len(lines) and src.complete:
        raise InputFileError(path, "header but no data rows", line=header + 1)
    fast = _read_fast(src, first, names, width, delimiter, decimal, sample, comment)
    if fast is not None:
        cells, line_no, dropped = fast
    else:
        cells, line_no, dropped = _read_slow(src, first, header, names, width, delimiter, comment)
    return Table(path=path, names=names, cells=cells, lines=line_no, delimiter=delimiter, decimal=decimal,
                 header_line=header + 1, units=units, dropped=dropped)


def _column_kinds(sample: list[str], delimiter: str, decimal: str, width: int) -> list[str]:
    """Per column, from the sample rows: ``"int"``, ``"float"`` (decimal point) or ``"str"``."""
    kinds = []
    rows = [split_row(ln, delimiter) for ln in sample]
    for i in range(width):
        cells = [r[i] for r in rows if i < len(r) and r[i].strip().lower() not in NAN_TOKENS]
        if decimal == "." and cells and all(_INTEGER.match(c) for c in cells):
            kinds.append("int")
        elif decimal == "." and all(_NUMBER.match(c) for c in cells):
            kinds.append("float")
        else:
            kinds.append("str")
    return kinds


def _read_fast(src: Source, first: int, names, width: int, delimiter: str, decimal: str, sample, comment):
    """The rows from line ``first`` on with ``pyarrow.csv``, or None when the slow path must read them."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    if delimiter not in DELIMITERS or src.encoding == "utf-16" or not sample:
        return None
    if comment and any(ln.lstrip().startswith(comment) for ln in src.lines[first:]):
        return None
    ncols = len(names)
    kinds = _column_kinds(sample, delimiter, decimal, width)
    types = {f"c{i}": {"int": pa.int64(), "float": pa.float64()}.get(k, pa.string()) for i, k in enumerate(kinds)}
    for i in range(width, ncols):
        types[f"c{i}"] = pa.string()
    invalid = []

    def on_invalid(row):
        invalid.append((row.expected_columns, row.actual_columns, row.text))
        return "skip"

    try:
        table = pacsv.read_csv(
            src.path,
            read_options=pacsv.ReadOptions(skip_rows=first, column_names=[f"c{i}" for i in range(ncols)],
                                           block_size=BLOCK_BYTES, encoding=src.encoding.replace("-sig", "")),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, quote_char='"', ignore_empty_lines=False,
                                              invalid_row_handler=on_invalid),
            convert_options=pacsv.ConvertOptions(column_types=types, null_values=_ARROW_NULLS,
                                                 strings_can_be_null=False, quoted_strings_can_be_null=False,
                                                 include_columns=[f"c{i}" for i in range(width)]))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, OSError, UnicodeError, ValueError):
        return None
    dropped = {}
    n = table.num_rows
    if invalid:
        # only a last line cut short by a power loss is dropped on the fast path; anything else goes slow
        if len(invalid) > 1 or invalid[0][1] >= invalid[0][0] or _last_line(src) != invalid[0][2] or n < 1:
            return None
        dropped["truncated last line"] = 1
    cells = {}
    blank = np.ones(n, dtype=bool)
    columns = table.columns
    del table  # each column's Arrow buffers are freed as soon as it is converted
    for i in range(width):
        col = columns[i]
        columns[i] = None
        if kinds[i] == "str":
            s = col.to_pandas()
            blank &= (s.str.strip() == "").to_numpy()
            cells[i] = s.astype(object)
        else:
            arr = col.to_numpy(zero_copy_only=False)
            if arr.dtype.kind != "f" and col.null_count:
                arr = col.cast(pa.float64()).to_numpy(zero_copy_only=False)
            blank &= np.isnan(arr) if arr.dtype.kind == "f" else False
            cells[i] = arr
        del col
    pa.default_memory_pool().release_unused()  # give the reader's buffers back to the system now
    line_no = np.arange(first + 1, first + 1 + n, dtype=np.int64 if first + n >= 2**31 else np.int32)
    if blank.any():  # blank lines (read as rows of nulls) are no rows
        keep = ~blank
        line_no = line_no[keep]
        cells = {k: (v[keep].reset_index(drop=True) if isinstance(v, pd.Series) else v[keep]) for k, v in cells.items()}
    if len(line_no) == 0:
        raise InputFileError(src.path, "header but no data rows", line=first)
    return cells, line_no, dropped


def _last_line(src: Source) -> str:
    """The last non-empty line of the file (from its last bytes)."""
    with open(src.path, "rb") as f:
        f.seek(max(0, src.size - MAX_LINE_BYTES))
        tail = f.read()
    text = tail.decode(src.encoding.replace("-sig", ""), errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def _read_slow(src: Source, first: int, header: int, names, width: int, delimiter: str, comment):
    """The rows, line by line: exact line numbers, and the line and column of any problem."""
    path = src.path
    lines = src.all_lines()
    idx = [i for i in range(first, len(lines))
           if lines[i].strip() and not (comment and lines[i].lstrip().startswith(comment))]
    if not idx:
        raise InputFileError(path, "header but no data rows", line=header + 1)
    kept = [lines[i] for i in idx]
    line_no = np.asarray(idx, dtype=np.int64) + 1
    counts = np.fromiter((ln.count(delimiter) + 1 if '"' not in ln else len(split_row(ln, delimiter))
                          for ln in kept), dtype=np.int64, count=len(kept))
    dropped = {}
    short = counts < width
    if len(kept) > 1 and short[-1] and not short[:-1].any():
        kept, line_no, counts, short = kept[:-1], line_no[:-1], counts[:-1], short[:-1]
        dropped["truncated last line"] = 1
    if short.any():
        i = int(np.argmax(short))
        raise InputFileError(path, f"{counts[i]} cell(s) where the header has {width} "
                                   f"({DELIMITER_NAMES.get(delimiter, repr(delimiter))}-delimited): "
                                   "wrong delimiter or a broken row", line=int(line_no[i]))
    long_rows = counts > len(names)
    if long_rows.any():
        i = int(np.argmax(long_rows))
        raise InputFileError(path, f"{counts[i]} cells where the header has {len(names)} "
                                   f"({DELIMITER_NAMES.get(delimiter, repr(delimiter))}-delimited)",
                             line=int(line_no[i]))
    try:
        frame = pd.read_csv(io.StringIO("\n".join(kept)), sep=delimiter, header=None,
                            names=list(range(len(names))), dtype=str, keep_default_na=False,
                            quotechar='"', skipinitialspace=True, engine="c", index_col=False,
                            skip_blank_lines=False)
    except pd.errors.ParserError as exc:
        m = re.search(r"line (\d+)", str(exc))
        line = int(line_no[int(m.group(1)) - 1]) if m and int(m.group(1)) <= len(line_no) else None
        raise InputFileError(path, f"cannot be split into cells: {exc}", line=line) from None
    cells = {i: frame[i] for i in range(width)}
    return cells, line_no, dropped


def _data_sample(lines: list[str], comment: str | None, n: int = 20) -> list[str]:
    out = []
    for ln in lines:
        if ln.strip() and not (comment and ln.lstrip().startswith(comment)):
            out.append(ln)
            if len(out) >= n:
                break
    return out
