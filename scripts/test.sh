#!/usr/bin/env bash
# The suite's test command: bootstraps (scripts/setup.sh), then runs pytest over tests/.
# Extra arguments go to pytest (e.g. scripts/test.sh -k metrics).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
cd "$DPS_REPO"
export DPS_REQUIRE_ROS=1   # node tests must not skip for lack of the build
set +e
python -m pytest tests -p no:cacheprovider -ra "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure here" >&2
  exit 1
fi
exit "$rc"
