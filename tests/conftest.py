"""The suite's tiers are its folders; each test is marked with the tier it stands in (pyproject.toml lists them).

`make test` (the README's command and CI) runs every tier but study; `make test-all` runs them all."""
from pathlib import Path

import pytest

import locotest

ENGINES = locotest.engines()
CHARACTERS = ["bipv3", "instant"]
TESTS = Path(__file__).resolve().parent
# folder: what its tests protect
TIERS = {
    "conformance": "every engine adapter against the engine-neutral checks, on every registered engine",
    "controller": "the controller against the original's golden trace and behaviour, on ode",
    "regression": "stored state hashes of short walks: any change of a trajectory, bit for bit",
    "api": "everything else a user touches: API, CLI, files, export, render, viewer, sweeps, errors, safety",
    "study": "the long outcome walks, pushes, dt searches, the quick report, the long fuzz, the notebooks",
}


def tier_of(path) -> str:
    rel = Path(str(path)).resolve().relative_to(TESTS)
    if len(rel.parts) < 2 or rel.parts[0] not in TIERS:
        raise pytest.UsageError(f"tests/{rel} stands outside the tier folders ({', '.join(TIERS)})")
    return rel.parts[0]


def _study_tier() -> dict:
    """tests/conformance/tolerances.py's STUDY_TIER: per slow engine, the checks it runs in the study tier."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("_tier_tolerances", TESTS / "conformance" / "tolerances.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return {engine: names for engine, (names, _reason) in mod.STUDY_TIER.items()}


def pytest_collection_modifyitems(config, items):
    slow = _study_tier()
    for item in items:
        tier = tier_of(item.path)
        item.add_marker(getattr(pytest.mark, tier))
        # a check that steps long, on an engine slow per step, stands in the study tier for that engine
        params = item.callspec.params if hasattr(item, "callspec") else {}
        engine = params.get("engine", params.get("t_engine"))  # test_terrain.py's fixture is t_engine
        if tier in ("conformance", "api") and engine in slow and getattr(item, "originalname", item.name) in slow[engine]:
            item.add_marker(pytest.mark.study)


@pytest.fixture(params=ENGINES)
def engine(request):
    return request.param


@pytest.fixture(params=CHARACTERS)
def character(request):
    return request.param


@pytest.fixture(autouse=True)
def _headless_plots(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
