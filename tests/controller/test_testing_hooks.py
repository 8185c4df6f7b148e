"""The controller tier replays the golden instants through the test hooks (locotest._testing), which a plain
`pip install .` leaves out: the tier must not skip silently where they are missing."""
import importlib.util


def test_the_testing_hooks_are_built():
    assert importlib.util.find_spec("locotest._testing") is not None, (
        "locotest._testing is not built: make install (tools/bootstrap.sh) builds it with "
        "-C cmake.define.LOCOTEST_BUILD_TESTING=ON")
