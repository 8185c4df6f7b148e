#!/usr/bin/env bash
# Builds the extension with sanitizers into build/sanitize-<mode>/site (the normal install in .venv is left as it
# is) and runs tests under it, with the sanitizer's runtime preloaded into the Python interpreter.
#
#   tools/sanitize.sh address [pytest args]   AddressSanitizer + UndefinedBehaviorSanitizer (`make sanitize`)
#   tools/sanitize.sh thread  [pytest args]   ThreadSanitizer (`make sanitize-thread`)
#
# Reports go to build/sanitize-<mode>/reports/ (one file per process that found something); the script counts
# them, prints the first, and exits 1 if there is any (or if the tests fail).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-address}
shift || true

case "$mode" in
  address)
    flags="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
    runtimes="libasan.so libubsan.so"
    default_tests=(tests/api/test_errors.py tests/api/test_input_safety.py tests/controller/test_controller_files.py
                   tests/api/test_fuzz.py tests/api/test_threads.py tests/conformance/)
    ;;
  thread)
    flags="-fsanitize=thread -fno-omit-frame-pointer"
    runtimes="libtsan.so"
    default_tests=(tests/api/test_threads.py)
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
# RelWithDebInfo: optimised, with line numbers in the reports; the compiler cache serves a rebuild
.venv/bin/python -m pip install -q --no-build-isolation --no-deps --upgrade --target "$site" \
  -C build-dir="$root/cmake" -C cmake.build-type=RelWithDebInfo -C cmake.define.LOCOTEST_BUILD_TESTING=ON \
  -C cmake.define.CMAKE_C_FLAGS="$flags" -C cmake.define.CMAKE_CXX_FLAGS="$flags" \
  -C cmake.define.CMAKE_SHARED_LINKER_FLAGS="$flags" -C cmake.define.CMAKE_MODULE_LINKER_FLAGS="$flags" .

# the extension finds libmujoco at $ORIGIN/../mujoco, where the mujoco wheel sits beside it in .venv
mujoco_dir=$(.venv/bin/python -c "import mujoco, os; print(os.path.dirname(mujoco.__file__))")
ln -sfn "$mujoco_dir" "$site/mujoco"

preload=""
for lib in $runtimes; do
  path=$(${CXX:-g++} -print-file-name="$lib")
  [ -f "$path" ] || { echo "locotest: $lib not found (install the compiler's sanitizer runtime)" >&2; exit 1; }
  preload="$preload:$path"
done
preload=${preload#:}

# Python itself is not built with the sanitizer: its own allocations are not leaks to report
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:log_path=$PWD/$reports/asan:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$PWD/$reports/ubsan:${UBSAN_OPTIONS:-}"
export TSAN_OPTIONS="halt_on_error=0:second_deadlock_stack=1:log_path=$PWD/$reports/tsan:suppressions=$PWD/tools/tsan.supp:${TSAN_OPTIONS:-}"
export PYTHONPATH="$PWD/$site${PYTHONPATH:+:$PYTHONPATH}"
export LOCOTEST_SANITIZER=$mode

tests=("$@")
[ ${#tests[@]} -gt 0 ] || tests=("${default_tests[@]}")
echo "locotest: pytest ${tests[*]} under $mode sanitizer"
status=0
# setarch -R: ThreadSanitizer cannot map its shadow memory under the kernel's full address randomisation
LD_PRELOAD="$preload" setarch "$(uname -m)" -R .venv/bin/python -m pytest -q -p no:cacheprovider -m "not study" \
  "${tests[@]}" || status=$?

n=$(find "$reports" -type f | wc -l)
echo "locotest: $mode sanitizer: $n report file(s) in $reports; pytest exit status $status"
if [ "$n" -gt 0 ]; then
  grep -h -m 3 -E "ERROR: AddressSanitizer|runtime error|WARNING: ThreadSanitizer|SUMMARY" "$reports"/* | head -20
  exit 1
fi
exit $status
