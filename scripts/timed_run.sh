#!/usr/bin/env bash
# Time a command from its start, in the form `python -m benchmarks.run --training-run` reads:
#
#     scripts/timed_run.sh DIR rover-soil train ... --out DIR
#
# writes DIR.start (the start, seconds since the epoch, just before the command) and DIR.log
# (`CMD:` the command, `LOAD_AT_START:`, the command's output, `END: rc=.. WALL: .. s`).
set -u
if [ $# -lt 2 ]; then
  echo "usage: scripts/timed_run.sh DIR COMMAND..." >&2
  exit 2
fi
DIR=$1
shift
mkdir -p "$(dirname "$DIR")"
echo "CMD: $*" > "$DIR.log"
echo "LOAD_AT_START: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)" >> "$DIR.log"
date +%s.%N > "$DIR.start"
"$@" >> "$DIR.log" 2>&1
RC=$?
END=$(date +%s.%N)
WALL=$(python3 -c "print(f'{$END - $(cat "$DIR.start"):.1f}')")
echo "END: rc=$RC WALL: $WALL s LOAD_AT_END: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)" >> "$DIR.log"
exit $RC
