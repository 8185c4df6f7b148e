#!/usr/bin/env bash
# Builds the extension with sanitizers into build/sanitize-<mode>/site (the normal install in .venv is left as it
# is) and runs tests under it, with the sanitizer's runtime preloaded into the Python interpreter.
#
#   tools/sanitize.sh address [pytest args]   AddressSanitizer + UndefinedBehaviorSanitizer (`make sanitize`)
#   tools/sanitize.sh thread  [pytest args]   ThreadSanitizer (`make sanitize-thread`)
#
# Needs `make install` first (the engines' wheels are used from .venv). Reports go to build/sanitize-<mode>/reports/
# (one file per process that found something); the script counts them, prints the first, and exits 1 if there is
# any, if the tests fail, or if the interpreter dies without a report (it then names the test it died in).
# docs/fuzzing.md#sanitizers says what runs and why.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-address}
shift || true

case "$mode" in
  address)
    flags="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
    runtimes="libasan.so libubsan.so"
    default_tests=(tests/api/test_errors.py tests/api/test_input_safety.py tests/controller/test_controller_files.py
                   tests/api/test_fuzz.py tests/study/test_fuzz_long.py tests/api/test_threads.py tests/conformance/)
    ;;
  thread)
    flags="-fsanitize=thread -fno-omit-frame-pointer"
    runtimes="libtsan.so"
    default_tests=(tests/api/test_threads.py
                   "tests/api/test_safety_runtime.py::test_reading_a_recording_never_fails_the_stepping_thread"
                   "tests/api/test_safety_runtime.py::test_reading_a_recording_never_fails_the_stepping_thread_many_times")
    ;;
  *) echo "usage: tools/sanitize.sh address|thread [pytest arguments]" >&2; exit 2 ;;
esac

[ -x .venv/bin/python ] || bash tools/bootstrap.sh
root=build/sanitize-$mode
site=$root/site
reports=$root/reports
rm -rf "$reports"
mkdir -p "$reports"

echo "locotest: building the extension with -fsanitize=${flags#-fsanitize=} into $site"
# RelWithDebInfo: optimised, with line numbers in the reports; the build folder ($root/cmake) is kept, so a
# rebuild compiles only what changed
build_start=$(date +%s)
.venv/bin/python -m pip install -q --no-build-isolation --no-deps --upgrade --target "$site" \
  -C build-dir="$root/cmake" -C cmake.build-type=RelWithDebInfo -C cmake.define.LOCOTEST_BUILD_TESTING=ON \
  -C cmake.define.CMAKE_C_FLAGS="$flags" -C cmake.define.CMAKE_CXX_FLAGS="$flags" \
  -C cmake.define.CMAKE_SHARED_LINKER_FLAGS="$flags" -C cmake.define.CMAKE_MODULE_LINKER_FLAGS="$flags" .
build_took=$(( $(date +%s) - build_start ))

# The engines' wheel-borne libraries (libmujoco, PhysX's libsapien.so and theirs) are found, as in the normal
# install, through the run path each engine folder declares (INSTALL_RPATH in cpp/locotest/engines/*/CMakeLists.txt,
# "$ORIGIN/../<package>/..."): it names packages installed beside locotest in .venv's site-packages, so each
# package a run path of the built extensions names is linked beside it in $site. Nothing here names an engine.
venv_site=$(.venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['platlib'])")
venv_purelib=$(.venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
packages=$(for so in "$site"/locotest/*.so; do
             readelf -d "$so" | sed -n 's/.*(R[UN]*PATH).*\[\(.*\)\]$/\1/p' | tr ':' '\n'
           done | sed -n 's|^\$ORIGIN/\.\./\([^/]*\).*|\1|p' | sort -u)
for pkg in $packages; do
  if [ -e "$venv_site/$pkg" ]; then ln -sfn "$venv_site/$pkg" "$site/$pkg"
  elif [ -e "$venv_purelib/$pkg" ]; then ln -sfn "$venv_purelib/$pkg" "$site/$pkg"
  else echo "locotest: the extension's run path names $pkg, which is not installed in .venv (make install)" >&2; exit 1
  fi
done
echo "locotest: linked beside the sanitized extension, from .venv, as its run path asks: ${packages//$'\n'/ }"
# each library the extensions name themselves must now be found (what those load in turn, the engines' preload
# lists see to: cpp/locotest/engines/*/preload)
missing=$(for so in "$site"/locotest/*.so; do
            for lib in $(readelf -d "$so" | sed -n 's/.*(NEEDED).*\[\(.*\)\]$/\1/p'); do
              ldd "$so" | grep -q "^\s*$lib => not found" && echo "  $so: $lib"
            done
          done || true)
if [ -n "$missing" ]; then
  echo "locotest: libraries the sanitized extension needs are not found:" >&2; echo "$missing" >&2; exit 1
fi

preload=""
for lib in $runtimes; do
  path=$(${CXX:-g++} -print-file-name="$lib")
  [ -f "$path" ] || { echo "locotest: $lib not found (install the compiler's sanitizer runtime)" >&2; exit 1; }
  preload="$preload:$path"
done
preload=${preload#:}
# libubsan's reports to a file as well: tools/sanitizer_python/sitecustomize.py (GCC's libubsan beside libasan
# leaves UBSAN_OPTIONS' log_path unopened)
if [ "$mode" = address ]; then
  export LOCOTEST_UBSAN_RUNTIME=$(${CXX:-g++} -print-file-name=libubsan.so)
  export LOCOTEST_UBSAN_LOG_PATH=$PWD/$reports/ubsan
fi

# Python itself is not built with the sanitizer: its own allocations are not leaks to report
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:log_path=$PWD/$reports/asan:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$PWD/$reports/ubsan:${UBSAN_OPTIONS:-}"
# TSan's suppressions: tools/tsan.supp's and each engine folder's own (cpp/locotest/engines/*/tsan.supp)
cat tools/tsan.supp cpp/locotest/engines/*/tsan.supp > "$root/tsan.supp" 2>/dev/null || true
export TSAN_OPTIONS="halt_on_error=0:second_deadlock_stack=1:log_path=$PWD/$reports/tsan:suppressions=$PWD/$root/tsan.supp:${TSAN_OPTIONS:-}"
# tools/sanitizer_python/pytest_last_test.py (-p pytest_last_test) keeps the running test in $last, so that an interpreter that
# dies without a report is named with its test; unbuffered, so pytest's own lines up to then are not lost
last=$root/last-test
rm -f "$last"
export LOCOTEST_LAST_TEST=$PWD/$last
export PYTHONPATH="$PWD/$site:$PWD/tools/sanitizer_python${PYTHONPATH:+:$PYTHONPATH}"
export PYTHONUNBUFFERED=1
export LOCOTEST_SANITIZER=$mode

# the default lists name the one study test they run (the 1,000 fuzz cases); arguments of your own run what
# `make test` runs of them unless they give their own -m
tests=("$@")
markers="not study"
[ ${#tests[@]} -gt 0 ] || { tests=("${default_tests[@]}"); markers=""; }
echo "locotest: pytest ${tests[*]} under $mode sanitizer"
status=0
start=$(date +%s)
# setarch -R: ThreadSanitizer cannot map its shadow memory under the kernel's full address randomisation
LD_PRELOAD="$preload" setarch "$(uname -m)" -R .venv/bin/python -m pytest -q -rs -p no:cacheprovider -p pytest_last_test \
  -m "$markers" "${tests[@]}" || status=$?
took=$(( $(date +%s) - start ))

n=$(find "$reports" -type f | wc -l)
echo "locotest: $mode sanitizer: $n report file(s) in $reports; pytest exit status $status; $((took / 60)) min $((took % 60)) s"
if [ "$n" -gt 0 ]; then
  grep -h -m 3 -E "ERROR: AddressSanitizer|runtime error|WARNING: ThreadSanitizer|SUMMARY" "$reports"/* | head -20
  exit 1
fi
# an interpreter that ended without pytest's own end of session (or with another status than pytest gave) died
where=$(cat "$last" 2>/dev/null || true)
if [ "$where" != "finished $status" ] && { [ "$status" -ne 0 ] || [ -n "$where" ]; }; then
  case "$where" in
    "running "*) what="in the test ${where#running }" ;;
    "between tests, after "*) what="between tests, after ${where#between tests, after }" ;;
    "finished "*) what="after pytest's session ended with status ${where#finished } (at exit)" ;;
    collecting) what="while pytest collected the tests" ;;
    *) what="before pytest's session started" ;;
  esac
  echo "locotest: FAILED: the Python interpreter died $what, exit status $status, with no sanitizer report" >&2
  [ "$status" -ne 0 ] || status=1
fi
# a clean run of the default lists writes its times into docs/results.md (section sanitize-<mode>), stamped with
# the build and the machine, with the normal install's Python (not under the sanitizer)
if [ "$status" -eq 0 ] && [ ${#@} -eq 0 ]; then
  env -u PYTHONPATH -u LD_PRELOAD .venv/bin/python - "$mode" "$build_took" "$took" "${tests[*]}" <<'PY' || true
import sys
from locotest import build_info
from locotest.results import machine, stamp, write_section
mode, build, run, tests = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
name = {"address": "AddressSanitizer + UndefinedBehaviorSanitizer", "thread": "ThreadSanitizer"}[mode]
body = [f"## Sanitizer run: {name}", "", stamp(build_info(), machine()), "",
        f"Written by `make {'sanitize' if mode == 'address' else 'sanitize-thread'}` (tools/sanitize.sh {mode}) at the "
        "end of a clean run: 0 report files, pytest exit 0.", "",
        "| step | wall time |", "|---|---|",
        f"| building the sanitized extension (a rebuild compiles only what changed) | {build / 60:.1f} min |",
        f"| the tests under the sanitizer | {run / 60:.1f} min |", "", f"Tests: `{tests}`."]
write_section(f"sanitize-{mode}", "\n".join(body))
PY
fi
exit $status
