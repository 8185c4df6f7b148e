"""One sweep runner for every experiment: independent runs on local processes or a Dask cluster, a tqdm
bar, a disk cache, and a tidy table of every run.

A *job* is a plain dict of configuration (engine, options, character, style, parameters, dt, ...). Its
result is cached under a key made of the whole configuration, the build's source hash (C++ and data), the
engine libraries, the versions of the numerical libraries and a hash of the Python sources that run it (the
package's and, for a function defined elsewhere, its own file), so a changed figure, a rebuilt core or an
edited analysis never reuses a stale result, and an interrupted sweep resumes where it stopped.

Where the runs execute is the back end's business only: the local process pool (the default), this process
(``processes=1``), or a Dask ``distributed`` cluster (``Sweep(client=...)``, ``Sweep(scheduler="tcp://...")``
or ``Sweep(workers=N)`` for a ``LocalCluster`` here). The client reads and writes the cache and keeps the
bar; workers only compute, so they need locotest installed (the same build: each run checks) and no shared
disk. A worker that dies costs only the runs it held, which the scheduler runs again elsewhere.
"""
from __future__ import annotations

import functools
import hashlib
import inspect
import json
import os
import pickle
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Callable, Iterable

from .. import _core


def default_cache_dir() -> Path:
    return Path(os.environ.get("LOCOTEST_CACHE", Path.home() / ".cache" / "locotest"))


PACKAGE_DIR = Path(__file__).resolve().parents[1]


def python_sources() -> list[Path]:
    """The package's Python files (run_walk, the analysis, ...), whose bytes go into every cache key."""
    return sorted(PACKAGE_DIR.rglob("*.py"))


@functools.lru_cache(maxsize=32)
def _python_hash(files: tuple[Path, ...], stamps: tuple[tuple[int, int], ...], root: Path) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root) if f.is_relative_to(root) else f).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _files_hash(files: list[Path], root: Path) -> str:
    # re-read when a file's size or modification time changes, so an edit in a live session counts too
    stamps = tuple((st.st_size, st.st_mtime_ns) for st in (f.stat() for f in files))
    return _python_hash(tuple(files), stamps, root)


def python_source_hash() -> str:
    """A digest of the package's Python sources (the build's source hash covers C++ and data only)."""
    return _files_hash(python_sources(), PACKAGE_DIR)


def _functions(fn: Callable) -> list[Callable]:
    """fn, or for a functools.partial the function and every callable among its arguments."""
    if isinstance(fn, functools.partial):
        out = _functions(fn.func)
        for v in list(fn.args) + list(fn.keywords.values()):
            if callable(v):
                out += _functions(v)
        return out
    return [fn]


def function_name(fn: Callable) -> str:
    """The dotted name of a run function (for a partial: the function and its arguments, callables by name)."""
    if isinstance(fn, functools.partial):
        args = [function_name(v) if callable(v) else repr(v) for v in fn.args]
        args += [f"{k}={function_name(v) if callable(v) else repr(v)}" for k, v in sorted(fn.keywords.items())]
        return f"{function_name(fn.func)}({', '.join(args)})"
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', getattr(fn, '__name__', repr(fn)))}"


def _outside_sources(fn: Callable) -> str:
    """A digest of the source files of the run functions that live outside the package (a user's script)."""
    files = []
    for f in _functions(fn):
        try:
            src = inspect.getsourcefile(f)
        except TypeError:
            src = None
        if src and not Path(src).resolve().is_relative_to(PACKAGE_DIR):
            files.append(Path(src).resolve())
    return _files_hash(sorted(set(files)), Path("/")) if files else ""


def environment() -> dict[str, Any]:
    """What besides the job can change a result: the build (C++ and data), the version, the engine
    libraries, the numerical Python libraries and the package's Python sources."""
    import numpy
    import pandas
    info = _core.build_info()
    return {"build": info["source_hash"], "version": info["version"], "libraries": info["libraries"],
            "numpy": numpy.__version__, "pandas": pandas.__version__, "python": python_source_hash()}


def job_key(fn_name: str, job: dict[str, Any], outside: str = "", env: dict[str, Any] | None = None) -> str:
    """A stable digest of a job: the function, its full configuration, the build (C++ and data), the engine
    libraries it links (a new MuJoCo pin moves the walks without a C++ change), numpy and pandas, and the
    Python sources (the package's, and ``outside``: those of a run function defined elsewhere), so a change
    to run_walk or the analysis never reuses a stale result."""
    blob = json.dumps({"fn": fn_name, "job": job, **(env if env is not None else environment()), "outside": outside},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


class BuildMismatchError(RuntimeError):
    """A Dask worker runs another locotest build or other sources than the client."""


def _run_checked(fn: Callable, job: dict, expected: dict[str, Any]) -> Any:
    # on a worker: a run computed with another build would be cached under this build's key
    here = environment()
    diff = sorted(k for k in here if k != "libraries" and here[k] != expected.get(k))
    # engines registered at run time in the client are not on the worker (a run on one fails by its name);
    # the libraries both sides have must be the same
    libs_here, libs_there = here["libraries"], expected.get("libraries") or {}
    if any(libs_here[e] != libs_there[e] for e in set(libs_here) & set(libs_there)):
        diff.append("libraries")
    if diff:
        raise BuildMismatchError(f"this Dask worker's locotest differs from the client's in {', '.join(diff)}: "
                                 "install the same locotest build on every worker")
    return fn(job)


def _pool_for(workers: int | None, scheduler: str | None, client, connect_timeout: float | None = None):
    if client is not None:
        return client, None
    from distributed import Client, LocalCluster
    if scheduler:
        kw = {} if connect_timeout is None else dict(timeout=connect_timeout)
        try:
            return Client(scheduler, **kw), None
        except TypeError as e:
            if not scheduler.startswith("tls://"):
                raise
            # distributed's words for a TLS address without the client's certificates
            raise ConnectionError(f"Sweep: {scheduler!r} is a TLS address, but Dask has no TLS configuration for "
                                  "this client: set distributed.comm.tls.ca-file, .client.cert and .client.key (e.g. "
                                  f"DASK_DISTRIBUTED__COMM__TLS__CA_FILE=ca.pem in the environment) ({e})") from None
        except (OSError, TimeoutError, ValueError) as e:
            within = f" within {connect_timeout:g} s" if connect_timeout is not None else ""
            # distributed's own words (e.g. "Timed out trying to connect to ...") end the message
            raise ConnectionError(f"Sweep: no Dask scheduler answered at {scheduler!r}{within}: is `dask scheduler` "
                                  f"running there, and is the address right? ({e})") from None
    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster), cluster


class Sweep:
    """Runs ``fn(job)`` for many jobs, with caching, on local processes or a Dask cluster.

    Args:
        cache_dir: where results are kept (default ``$LOCOTEST_CACHE`` or ``~/.cache/locotest``); None
            disables the cache.
        processes: local worker processes (default: every local core); 1 runs in this process. Not used
            with Dask.
        progress: show a tqdm bar (on the client, whatever the back end).
        client: a ``distributed.Client`` to run on (the sweep leaves it open).
        scheduler: the address of a running Dask scheduler (``tcp://host:8786``); the sweep connects on first use
            (or at ``connect()``).
        connect_timeout: seconds to wait for that scheduler to answer (default Dask's,
            ``distributed.comm.timeouts.connect``, 30 s); the command line waits 2 s.
        workers: start a Dask ``LocalCluster`` of this many single-threaded worker processes here.
        retries: times Dask runs a job again after it raised (a worker that dies is handled by the scheduler
            itself: its runs go to another worker).

    Raises:
        ValueError: for more than one of client, scheduler and workers, a workers count under 1, or a
            connect_timeout that is not a number > 0.
        ConnectionError: (from ``connect()`` or the first run) when no scheduler answers at ``scheduler``.

    ``tables`` holds the tidy table of every ``run`` call (one row per run), by its description; ``tidy()``
    joins them and ``save_tables(folder)`` writes them as Parquet. Use the sweep as a context manager (or
    call ``close()``) to shut down a cluster or connection it opened.
    """

    def __init__(self, cache_dir: str | os.PathLike | None = "default", processes: int | None = None,
                 progress: bool = True, client=None, scheduler: str | None = None, workers: int | None = None,
                 retries: int = 0, connect_timeout: float | None = None):
        self.cache_dir = default_cache_dir() if cache_dir == "default" else (Path(cache_dir) if cache_dir else None)
        self.processes = processes or os.cpu_count() or 1
        self.progress = progress
        given = [n for n, v in (("client", client), ("scheduler", scheduler), ("workers", workers)) if v is not None]
        if len(given) > 1:
            raise ValueError(f"Sweep: give one of client, scheduler and workers, got {', '.join(given)}")
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise ValueError(f"Sweep: workers must be an integer >= 1, got {workers!r}")
        if scheduler is not None and not (isinstance(scheduler, str) and scheduler.strip()):
            raise ValueError(f"Sweep: scheduler must be an address such as 'tcp://host:8786', got {scheduler!r}")
        if connect_timeout is not None and not (isinstance(connect_timeout, (int, float))
                                                and not isinstance(connect_timeout, bool) and connect_timeout > 0
                                                and connect_timeout < float("inf")):
            raise ValueError(f"Sweep: connect_timeout must be a number of seconds > 0, got {connect_timeout!r}")
        self._client_arg, self._scheduler, self._workers = client, scheduler, workers
        self.connect_timeout = connect_timeout
        self._client = self._cluster = None
        self.retries = int(retries)
        self.tables: dict[str, Any] = {}
        self._env: dict[str, Any] | None = None

    # ---- back ends --------------------------------------------------------------------------------------
    @property
    def backend(self) -> str:
        """'dask' (a client, a scheduler address or a LocalCluster), 'processes' or 'inline'."""
        if self._client_arg is not None or self._scheduler or self._workers:
            return "dask"
        return "processes" if self.processes > 1 else "inline"

    @property
    def client(self):
        """The Dask client (opened on first use); None for the local back ends."""
        if self.backend != "dask":
            return None
        if self._client is None:
            self._client, self._cluster = _pool_for(self._workers, self._scheduler, self._client_arg,
                                                    self.connect_timeout)
        return self._client

    def connect(self) -> "Sweep":
        """Opens the back end now (connects to the scheduler, starts the LocalCluster), so that an unreachable
        scheduler is an error before any work rather than at the first run; returns the sweep."""
        self.client
        return self

    def close(self) -> None:
        """Closes the client and cluster this sweep opened (a client given to it stays open)."""
        if self._client is not None and self._client is not self._client_arg:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- cache ------------------------------------------------------------------------------------------
    def _key(self, fn: Callable, job: dict, outside: str) -> str:
        # the environment is read once per run() call (it stats every source file)
        return job_key(function_name(fn), job, outside, self._env)

    def _path(self, fn: Callable, job: dict, outside: str = "") -> Path | None:
        if self.cache_dir is None:
            return None
        base = _functions(fn)[0]
        return self.cache_dir / getattr(base, "__name__", "fn") / f"{self._key(fn, job, outside)}.pkl"

    def run(self, fn: Callable[[dict], Any], jobs: Iterable[dict], desc: str = "") -> list[Any]:
        """Results in the order of ``jobs``; cached ones are read, the rest computed and stored."""
        jobs = list(jobs)
        outside = _outside_sources(fn)
        self._env = environment()
        results: list[Any] = [None] * len(jobs)
        todo = []
        for i, job in enumerate(jobs):
            p = self._path(fn, job, outside)
            if p is not None and p.is_file():
                with open(p, "rb") as f:
                    results[i] = pickle.load(f)
            else:
                todo.append(i)
        bar = None
        if self.progress and todo:
            from tqdm.auto import tqdm
            bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc or _functions(fn)[0].__name__,
                       unit="run")

        def store(i, r):
            results[i] = r
            p = self._path(fn, jobs[i], outside)
            if p is not None:
                p.parent.mkdir(parents=True, exist_ok=True)
                tmp = p.with_suffix(f".{os.getpid()}.tmp")
                with open(tmp, "wb") as f:
                    pickle.dump(r, f)
                os.replace(tmp, p)
            if bar is not None:
                bar.update(1)

        try:
            if not todo:
                pass
            elif self.backend == "dask":
                self._run_dask(fn, jobs, todo, outside, store)
            elif self.processes <= 1 or len(todo) <= 1:
                for i in todo:
                    store(i, fn(jobs[i]))
            else:
                with ProcessPoolExecutor(max_workers=min(self.processes, len(todo))) as pool:
                    futures = {pool.submit(fn, jobs[i]): i for i in todo}
                    for fut in as_completed(futures):
                        store(futures[fut], fut.result())
        finally:
            if bar is not None:
                bar.close()
        from .tidy import runs_table
        name = desc or _functions(fn)[0].__name__
        table = runs_table(jobs, results, sweep=name)
        if name in self.tables:
            import pandas as pd
            table = pd.concat([self.tables[name], table], ignore_index=True)
        self.tables[name] = table
        return results

    def _run_dask(self, fn, jobs, todo, outside, store) -> None:
        from distributed import as_completed as dask_completed
        client = self.client
        expected = self._env
        # the task key is the cache key: a job listed twice is computed once
        by_key: dict[str, list[int]] = {}
        for i in todo:
            by_key.setdefault(f"locotest-{self._key(fn, jobs[i], outside)}", []).append(i)
        futures = {key: client.submit(_run_checked, fn, jobs[idx[0]], expected, key=key, pure=False,
                                      retries=self.retries) for key, idx in by_key.items()}
        try:
            for fut in dask_completed(list(futures.values())):
                r = fut.result()
                for i in by_key[fut.key]:
                    store(i, r)
        finally:
            for fut in futures.values():
                fut.release()

    # ---- tidy tables ------------------------------------------------------------------------------------
    def tidy(self):
        """Every run of this sweep's ``run`` calls as one table (one row per run), with a ``sweep`` column."""
        import pandas as pd
        return pd.concat(list(self.tables.values()), ignore_index=True) if self.tables else pd.DataFrame()

    def save_tables(self, folder: str | os.PathLike, name: str = "runs") -> Path:
        """Writes ``tidy()`` to ``folder/<name>.parquet`` and returns the path."""
        from .tidy import write_parquet
        return write_parquet(self.tidy(), Path(folder) / f"{name}.parquet")
