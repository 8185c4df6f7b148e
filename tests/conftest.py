import pytest

import locotest

ENGINES = locotest.engines()
CHARACTERS = ["bipv3", "instant"]


@pytest.fixture(params=ENGINES)
def engine(request):
    return request.param


@pytest.fixture(params=CHARACTERS)
def character(request):
    return request.param


@pytest.fixture(autouse=True)
def _headless_plots(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
