/* Callgrind's client requests as two C functions, for benchmarks/instructions.py (loaded with
 * ctypes): instructions are counted from hs_count_start() to hs_count_stop() only, and each
 * stop writes the count so far as a part of its own to the output file (--dump-instr=no).
 * Outside valgrind the requests are a few no-op instructions. */
#include <valgrind/callgrind.h>

void hs_count_start(void) {
    CALLGRIND_ZERO_STATS;
    CALLGRIND_START_INSTRUMENTATION;
}

void hs_count_stop(void) {
    CALLGRIND_DUMP_STATS;
    CALLGRIND_STOP_INSTRUMENTATION;
}
