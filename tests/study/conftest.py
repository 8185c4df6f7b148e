"""The study tier's walks go through the experiment runner's cache (tests/study/.cache, or $LOCOTEST_STUDY_CACHE):
a walk that two tests, or the quick report, ask for is computed once per build."""
import os
from pathlib import Path

import pytest

from locotest import experiments as ex

STUDY_CACHE = Path(os.environ.get("LOCOTEST_STUDY_CACHE", Path(__file__).resolve().parent / ".cache"))


@pytest.fixture(scope="session")
def study_cache() -> Path:
    return STUDY_CACHE


@pytest.fixture(scope="session")
def walk():
    """walk(engine, character, style, seconds, push=None) -> the run_walk result, from the cache when it holds it."""
    sweep = ex.Sweep(cache_dir=STUDY_CACHE, processes=1, progress=False)

    def get(engine, character, style, seconds, **kw):
        return sweep.run(ex.run_walk, [ex.walk_config(engine, character, style, seconds=seconds, **kw)])[0]
    return get
