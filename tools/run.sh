#!/usr/bin/env bash
# Run a command inside the stipp environment (venv + workspace + loopback DDS): tools/run.sh CMD [ARGS...]
set -eo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/stipp_env.sh"
exec "$@"
