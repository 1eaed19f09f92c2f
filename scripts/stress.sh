#!/usr/bin/env bash
# The tests that race against processes (killed workers, stop signals, the worker pool), run
# again and again while other processes keep every core busy: a race that a quiet machine hides
# shows here. Not a test itself: it takes minutes.
#
#   scripts/stress.sh [RUNS] [pytest arguments...]     (default: 20 runs of the selection below)
#
# Exits 0 only if every run passed; the log of each failed run is kept in stress-logs/.
set -uo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20}
shift || true
selection=("$@")
if ((${#selection[@]} == 0)); then
  selection=(tests/test_pool.py tests/test_stopping.py
             "tests/test_render_job.py::test_a_killed_worker_ends_the_run_with_a_clear_error_not_a_hang"
             "tests/test_render_job.py::test_killed_render_resumes_to_identical_frames"
             "tests/test_render_job.py::test_ctrl_c_stops_cleanly_and_says_how_to_resume"
             "tests/test_render_job.py::test_a_closed_output_pipe_stops_the_run_and_it_resumes")
fi
python=.venv/bin/python

hogs=()
for _ in $(seq "$(nproc)"); do
  "$python" -c 'while True: pass' &
  hogs+=($!)
done
trap 'kill "${hogs[@]}" 2>/dev/null' EXIT
trap 'exit 130' INT   # through the EXIT trap: the busy loops go too
trap 'exit 143' TERM
echo "stress: ${#hogs[@]} busy loops on $(nproc) cores; $runs runs of: ${selection[*]}"

mkdir -p stress-logs
failed=0
for i in $(seq "$runs"); do
  log=stress-logs/run-$i.log
  start=$SECONDS
  if "$python" -m pytest -q -p no:cacheprovider "${selection[@]}" >"$log" 2>&1; then
    echo "run $i/$runs: passed ($(tail -n 1 "$log" | tr -d '='), $((SECONDS - start)) s)"
    rm -f "$log"
  else
    failed=$((failed + 1))
    echo "run $i/$runs: FAILED ($((SECONDS - start)) s), log: $log"
    grep -E '^(FAILED|ERROR)' "$log" | sed 's/^/    /'
  fi
done
echo "stress: $((runs - failed)) of $runs runs passed"
((failed == 0))
