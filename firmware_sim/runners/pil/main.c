/* Processor in the loop: the estimator on the core, its inputs and results streamed through
 * semihosting files (no table in flash, so a recording of any length fits any core).
 * pil_in.bin: a uint32_t count, then records; pil_out.bin: records back, in the core's
 * struct layout. ONE_STEP 1: each input record is a state and an input, and one step from that
 * state writes the output and the next state. ONE_STEP 0: the records are inputs; init with
 * the first, write the state, then step each and write its output and the state after it.
 * ESTIMATOR, ESTIMATOR_HEADER and ONE_STEP come from the build (firmware_sim/runners/pil.py). */
#include <stddef.h>
#include <stdint.h>

#include ESTIMATOR_HEADER
#include "file_io.h"

#define PASTE(a, b) a##b
#define JOIN(a, b) PASTE(a, b)
#define API(suffix) JOIN(ESTIMATOR, suffix)
#define BLOCK 16u /* records per semihosting call */

typedef API(_state_t) state_t;
typedef API(_input_t) input_t;
typedef API(_output_t) output_t;

typedef struct {
#if ONE_STEP
    state_t state;
#endif
    input_t input;
} in_record_t;

typedef struct {
    output_t output;
    state_t state;
} out_record_t;

static in_record_t in_block[BLOCK];
static out_record_t out_block[BLOCK];

int main(void)
{
    uint32_t count = 0u;
    uint32_t done = 0u;
    int in = sh_open("pil_in.bin", SH_READ);
    int out = sh_open("pil_out.bin", SH_WRITE);
#if !ONE_STEP
    state_t state;
    int started = 0;
#endif
    if (in < 0 || out < 0 || sh_read(in, &count, sizeof count) != 0) {
        return 1;
    }
    while (done < count) {
        uint32_t n = (count - done < BLOCK) ? count - done : BLOCK;
        uint32_t k;
        if (sh_read(in, in_block, n * sizeof in_block[0]) != 0) {
            return 1;
        }
        for (k = 0u; k < n; ++k) {
#if ONE_STEP
            out_block[k].state = in_block[k].state;
#else
            if (!started) {
                API(_init)(&state, &in_block[0].input);
                if (sh_write_file(out, &state, sizeof state) != 0) {
                    return 1;
                }
                started = 1;
            }
            out_block[k].state = state;
#endif
            API(_step)(&out_block[k].state, &in_block[k].input, &out_block[k].output);
#if !ONE_STEP
            state = out_block[k].state;
#endif
        }
        if (sh_write_file(out, out_block, n * sizeof out_block[0]) != 0) {
            return 1;
        }
        done += n;
    }
    sh_close(in);
    sh_close(out);
    return 0;
}
