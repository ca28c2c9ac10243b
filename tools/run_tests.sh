#!/usr/bin/env bash
# `make test`: the suite in two passes, so that it fits CI's 30 minutes on a 2-core machine.
#   1. every test that starts no ROS node, spread over the cores (pytest-xdist);
#   2. the node-graph tests (marker `graph`: they take ros_env), one at a time, since each one's
#      outcome depends on its processes getting the CPU they ask for.
# Arguments go to both passes (a -k that picks tests of one pass only leaves the other empty,
# which is not a failure). FURUTA_TEST_WORKERS sets the first pass's processes (default: nproc).
set -uo pipefail
workers="${FURUTA_TEST_WORKERS:-$(nproc)}"

run_pass() {  # exit status 5 is pytest's "no tests selected"
    python -m pytest "$@"
    local code=$?
    [[ $code -eq 5 ]] && code=0
    return $code
}

# --durations: the slowest tests of each pass in the log, where CI's 30 minutes go
run_pass -n "$workers" -m 'not realtime and not graph' --durations=15 "$@"; first=$?
run_pass -m 'not realtime and graph' --durations=40 "$@"; second=$?
echo "[test] first pass (${workers} workers): exit ${first}; graph pass: exit ${second}"
(( first == 0 && second == 0 ))
