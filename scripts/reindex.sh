#!/usr/bin/env bash
# Rebuild a bag's metadata.yaml from its complete .mcap files: scripts/reindex.sh BAG
# (for a bag a crash or SIGKILL left without metadata.yaml; like `ros2 bag reindex`).
# Incomplete files (the split open at the crash) are left out and kept on disk.
# Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_bag/lib/dps_bag/reindex" "$@"
