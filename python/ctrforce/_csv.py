"""Reading CSV files and writing text files, with errors that name the file (shared by
calibrate, sweep, replay, view and study)."""

import csv
import os
import sys


def read_rows(path, error=ValueError):
    """Every row of the CSV file at path (lists of strings, header first); `error` (a
    ValueError type) is raised naming the file when it cannot be read or is empty."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
    if not rows:
        raise error(f"{path}: empty file (a header row is required)")
    return rows


def read_dicts(path, error=ValueError):
    """The data rows of the CSV file as dicts by header name; `error` as for read_rows."""
    rows = read_rows(path, error)
    head = [h.strip().lstrip("\ufeff") for h in rows[0]]
    out = [dict(zip(head, r)) for r in rows[1:] if r and any(c.strip() for c in r)]
    if not out:
        raise error(f"{path}: no rows")
    return out


def write_text(path, text, error=ValueError):
    """Write text to the file at path, or to stdout for None, "" or "-", flushed and synced;
    `error` is raised naming the file when any part of the write fails."""
    try:
        if path in (None, "", "-"):
            sys.stdout.write(text)
            sys.stdout.flush()
        else:
            with open(path, "w") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
    except OSError as e:
        raise error(f"{path or 'stdout'}: write failed ({e.strerror})") from None
    return path
