#!/usr/bin/env bash
# The suite's test command: bootstraps (scripts/setup.sh), then runs pytest over tests/.
# Extra arguments go to pytest (e.g. scripts/test.sh -k metrics, or scripts/test.sh
# tests/test_faults.py for one file instead of all of tests/). The names of the tests
# that failed are printed last (from log/test-results.xml), so a CI log ends with them.
# Usage: scripts/test.sh [PYTEST ARGS...]   (--help: this text; pytest's own: -- --help)
set -euo pipefail
case "${1:-}" in
  -h | --help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;;
  --) shift;;
esac
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
cd "$DPS_REPO"
export DPS_REQUIRE_ROS=1   # node tests must not skip for lack of the build
mkdir -p log
# DPS_TEST_RESULTS: another path for the JUnit file (a nested run in the tests uses one)
results="${DPS_TEST_RESULTS:-$DPS_REPO/log/test-results.xml}"
rm -f "$results"
# test files or directories given on the command line replace the default `tests`
targets=(tests)
for a in "$@"; do case "$a" in tests/*|./tests/*) targets=(); break;; esac; done
set +e
python -m pytest "${targets[@]}" -p no:cacheprovider -ra --junitxml="$results" "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure here" >&2
  exit 1
fi
if [ "$rc" != 0 ] && [ -f "$results" ]; then
  python - "$results" <<'PY'
import sys
import xml.etree.ElementTree as ET
failed = []
for case in ET.parse(sys.argv[1]).getroot().iter("testcase"):
    for kind in ("failure", "error"):
        for item in case.findall(kind):
            name = f"{case.get('classname', '').replace('.', '/')}.py::{case.get('name')}"
            first = (item.get("message") or "").strip().splitlines()[:1]
            failed.append(f"test.sh: {kind.upper()} {name}: {first[0][:160] if first else ''}")
print(f"test.sh: {len(failed)} test(s) failed or errored:", file=sys.stderr)
for line in failed:
    print(line, file=sys.stderr)
PY
fi
exit "$rc"
