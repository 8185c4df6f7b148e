"""Run by every Python process of a tools/sanitize.sh run (the script puts this folder on PYTHONPATH; nothing else
does), the fuzzer's workers and the tests' child interpreters included.

GCC's UndefinedBehaviorSanitizer runtime (libubsan), loaded beside AddressSanitizer's, never opens the log_path
of UBSAN_OPTIONS: its own call to __sanitizer_set_report_path binds to libasan's copy of that function, so its
reports went to stderr, where pytest's capture lost them when the sanitizer ended the process (exit status 1,
no report file). Its own copy (the one dlsym finds in libubsan itself) is given the script's path here."""
import ctypes
import os

_runtime = os.environ.get("LOCOTEST_UBSAN_RUNTIME")
_path = os.environ.get("LOCOTEST_UBSAN_LOG_PATH")
if _runtime and _path:
    ctypes.CDLL(_runtime).__sanitizer_set_report_path(_path.encode())
