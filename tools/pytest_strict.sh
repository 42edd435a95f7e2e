#!/usr/bin/env bash
# pytest, except that "no tests collected" (exit 5) is a failure, not a silent success.
set -o pipefail
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: treating as failure" >&2
  exit 1
fi
exit "$rc"
