/* The firmware test program: feeds the scenario table in flash through ESTIMATOR_step and
 * reports every output as hex words over semihosting, or, with REPORT 0, only runs STEPS steps
 * (for counting instructions). ESTIMATOR and ESTIMATOR_HEADER come from the build. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "scenario.h"
#include "semihosting.h"
#include "stack.h"

#if defined(__AVR__)
static const API(_input_t) *scenario_row(size_t k)
{
    static API(_input_t) row;
    memcpy_P(&row, &scenario[k], sizeof row);
    return &row;
}
#else
#define scenario_row(k) (&scenario[k])
#endif

#if REPORT
static void write_hex(char *at, uint32_t word)
{
    static const char digits[] = "0123456789abcdef";
    int k;
    for (k = 7; k >= 0; --k) {
        at[k] = digits[word & 0xFu];
        word >>= 4;
    }
}

static void report(const API(_output_t) *out)
{
    uint32_t words[sizeof *out / 4u];
    char line[sizeof words / 4u * 9u + 2u];
    size_t k;
    memcpy(words, out, sizeof words);
    for (k = 0u; k < sizeof words / 4u; ++k) {
        write_hex(&line[k * 9u], words[k]);
        line[k * 9u + 8u] = ' ';
    }
    line[sizeof words / 4u * 9u - 1u] = '\n';
    line[sizeof words / 4u * 9u] = '\0';
    sh_write(line);
}

static void report_stack(void)
{
    char tail[16] = "STACK ";
    write_hex(&tail[6], (uint32_t)stack_high_water());
    tail[14] = '\n';
    tail[15] = '\0';
    sh_write(tail);
}
#endif

int main(void)
{
    static API(_state_t) state;
    API(_output_t) out;
    size_t i;
    size_t k = 0u; /* the table, over and over: no division in the loop */
    API(_init)(&state, scenario_row(0u));
    for (i = 0u; i < (size_t)STEPS; ++i) {
        API(_step)(&state, scenario_row(k), &out);
        k = (k + 1u == scenario_count) ? 0u : k + 1u;
#if REPORT
        report(&out);
#endif
    }
#if REPORT
    report_stack();
#endif
    return 0;
}
