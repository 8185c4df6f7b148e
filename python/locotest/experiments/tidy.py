"""Tidy tables of sweeps: one row per run, every configuration field a column, saved as Parquet.

A job's configuration (nested dicts included) becomes columns named by their path (``options.erp``,
``push.force``); a result's scalar fields (numbers, booleans, strings, None) become columns too, prefixed
``result.`` where a configuration field has the same name. Arrays (recordings) stay out: the table is for
querying across sweeps (pandas, DuckDB), the cache keeps the arrays.
"""
from __future__ import annotations

import numbers
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested dict as one level, keys joined with '.'; lists of scalars stay lists."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        elif isinstance(v, tuple):
            out[name] = list(v)
        else:
            out[name] = v
    return out


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, bool, np.bool_, numbers.Number))


def result_fields(result: Any) -> dict[str, Any]:
    """The scalar fields of a result (a dict's, or a bare scalar as ``value``); nested dicts flattened."""
    if isinstance(result, dict):
        flat = flatten({k: v for k, v in result.items() if k not in ("config", "job", "recording")})
        return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in flat.items() if _scalar(v)}
    if _scalar(result):
        return {"value": result}
    return {}


def runs_table(jobs: Sequence[dict], results: Sequence[Any], sweep: str = "") -> pd.DataFrame:
    """One row per run: the sweep's name, every configuration field, and the result's scalar fields."""
    rows = []
    for job, res in zip(jobs, results):
        row: dict[str, Any] = {"sweep": sweep}
        row.update(flatten(job))
        for k, v in result_fields(res).items():
            row[f"result.{k}" if k in row else k] = v
        rows.append(row)
    return pd.DataFrame(rows)


def _arrow_safe(df: pd.DataFrame) -> pd.DataFrame:
    # a column that mixes kinds (a number here, a word there, a list elsewhere) is written as text
    out = df.copy()
    for c in out.columns:
        if out[c].dtype != object:
            continue
        kinds = {type(v).__name__ for v in out[c] if v is not None and not (isinstance(v, float) and np.isnan(v))}
        if len(kinds) > 1 or kinds & {"dict", "tuple"}:
            out[c] = [None if v is None else str(v) for v in out[c]]
        elif kinds == {"list"}:
            inner = {type(x).__name__ for v in out[c] if isinstance(v, list) for x in v}
            if len(inner) > 1 and not inner <= {"int", "float"}:
                out[c] = [str(v) if isinstance(v, list) else None for v in out[c]]
            elif inner <= {"int", "float"}:
                out[c] = [[float(x) for x in v] if isinstance(v, list) else None for v in out[c]]
    return out


def write_parquet(df: pd.DataFrame, path: str | Path) -> Path:
    """Writes a tidy table as Parquet (pyarrow), creating the folder; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _arrow_safe(df).to_parquet(path, engine="pyarrow", index=False)
    return path
