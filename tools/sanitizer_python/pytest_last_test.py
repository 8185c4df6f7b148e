"""A pytest plugin for tools/sanitize.sh (`-p pytest_last_test`): keeps in the file $LOCOTEST_LAST_TEST the test
that is running, and "finished <exit status>" once the session ends. An interpreter that dies on its own (a
sanitizer or a library calling _exit without a report, a signal) leaves the test it died in, which the script
names. Each line is written with one unbuffered write, so a process killed at any point leaves a whole line."""
import os

_PATH = os.environ.get("LOCOTEST_LAST_TEST")


def _write(text: str) -> None:
    if not _PATH:
        return
    fd = os.open(_PATH, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        os.write(fd, (text + "\n").encode("utf-8", "replace"))
    finally:
        os.close(fd)


def pytest_sessionstart(session):
    _write("collecting")


def pytest_runtest_logstart(nodeid, location):
    _write(f"running {nodeid}")


def pytest_runtest_logfinish(nodeid, location):
    _write(f"between tests, after {nodeid}")


def pytest_sessionfinish(session, exitstatus):
    _write(f"finished {int(exitstatus)}")
