"""One sweep runner for every experiment: independent runs on all local cores, a tqdm bar, a disk cache.

A *job* is a plain dict of configuration (engine, options, character, style, parameters, dt, ...). Its
result is cached under a key made of the whole configuration, the build's source hash (C++ and data) and a
hash of the package's Python sources, so a changed figure, a rebuilt core or an edited analysis never reuses
a stale result, and an interrupted sweep resumes where it stopped.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable, Iterable

from .. import _core


def default_cache_dir() -> Path:
    return Path(os.environ.get("LOCOTEST_CACHE", Path.home() / ".cache" / "locotest"))


PACKAGE_DIR = Path(__file__).resolve().parents[1]


def python_sources() -> list[Path]:
    """The package's Python files (run_walk, the analysis, ...), whose bytes go into every cache key."""
    return sorted(PACKAGE_DIR.rglob("*.py"))


@functools.lru_cache(maxsize=8)
def _python_hash(files: tuple[Path, ...], stamps: tuple[tuple[int, int], ...]) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(PACKAGE_DIR)).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def python_source_hash() -> str:
    """A digest of the package's Python sources (the build's source hash covers C++ and data only)."""
    files = tuple(python_sources())
    # re-read when a file's size or modification time changes, so an edit in a live session counts too
    stamps = tuple((st.st_size, st.st_mtime_ns) for st in (f.stat() for f in files))
    return _python_hash(files, stamps)


def job_key(fn_name: str, job: dict[str, Any]) -> str:
    """A stable digest of a job: the function, its full configuration, the build (C++ and data), the engine
    libraries it links (a new MuJoCo pin moves the walks without a C++ change) and the package's Python sources
    (a change to run_walk or the analysis must not reuse a stale result)."""
    info = _core.build_info()
    blob = json.dumps({"fn": fn_name, "job": job, "build": info["source_hash"], "version": info["version"],
                       "libraries": info["libraries"], "python": python_source_hash()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


class Sweep:
    """Runs ``fn(job)`` for many jobs, in processes, with caching.

    Args:
        cache_dir: where results are kept (default ``$LOCOTEST_CACHE`` or ``~/.cache/locotest``); None
            disables the cache.
        processes: worker processes (default: every local core); 1 runs in this process.
        progress: show a tqdm bar.
    """

    def __init__(self, cache_dir: str | os.PathLike | None = "default", processes: int | None = None,
                 progress: bool = True):
        self.cache_dir = default_cache_dir() if cache_dir == "default" else (Path(cache_dir) if cache_dir else None)
        self.processes = processes or os.cpu_count() or 1
        self.progress = progress

    def _path(self, fn: Callable, job: dict) -> Path | None:
        if self.cache_dir is None:
            return None
        return self.cache_dir / fn.__name__ / f"{job_key(fn.__module__ + '.' + fn.__name__, job)}.pkl"

    def run(self, fn: Callable[[dict], Any], jobs: Iterable[dict], desc: str = "") -> list[Any]:
        """Results in the order of ``jobs``; cached ones are read, the rest computed and stored."""
        jobs = list(jobs)
        results: list[Any] = [None] * len(jobs)
        todo = []
        for i, job in enumerate(jobs):
            p = self._path(fn, job)
            if p is not None and p.is_file():
                with open(p, "rb") as f:
                    results[i] = pickle.load(f)
            else:
                todo.append(i)
        bar = None
        if self.progress and todo:
            from tqdm.auto import tqdm
            bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc or fn.__name__, unit="run")

        def store(i, r):
            results[i] = r
            p = self._path(fn, jobs[i])
            if p is not None:
                p.parent.mkdir(parents=True, exist_ok=True)
                tmp = p.with_suffix(".tmp")
                with open(tmp, "wb") as f:
                    pickle.dump(r, f)
                os.replace(tmp, p)
            if bar is not None:
                bar.update(1)

        if self.processes <= 1 or len(todo) <= 1:
            for i in todo:
                store(i, fn(jobs[i]))
        else:
            with ProcessPoolExecutor(max_workers=min(self.processes, len(todo))) as pool:
                futures = {pool.submit(fn, jobs[i]): i for i in todo}
                from concurrent.futures import as_completed
                for fut in as_completed(futures):
                    store(futures[fut], fut.result())
        if bar is not None:
            bar.close()
        return results
