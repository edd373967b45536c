/* smo_isqrt_top against floor(sqrt(u 2^32)) for every u in [2^30, 2^32), in 128-bit
 * arithmetic (gcc and clang on 64-bit hosts): firmware_sim/isqrt_check.py builds and runs it.
 * `exhaustive FIRST END` checks the part [FIRST, END) alone (a share of the work each). */
#include <stdio.h>
#include <stdlib.h>
#include "smo_fixed.h"

int main(int argc, char **argv)
{
    const uint64_t low = (uint64_t)1 << 30, high = (uint64_t)1 << 32;
    uint64_t first = low, end = high;
    unsigned long long wrong = 0u;
    uint64_t u;
    if (argc == 3) {
        first = strtoull(argv[1], NULL, 10);
        end = strtoull(argv[2], NULL, 10);
    }
    if (argc != 1 && argc != 3) {
        fprintf(stderr, "usage: exhaustive [FIRST END]\n");
        return 2;
    }
    if (first < low || end > high || first >= end) {
        fprintf(stderr, "the part must lie in [2^30, 2^32) and hold an argument\n");
        return 2;
    }
    for (u = first; u < end; ++u) {
        const uint64_t root = smo_isqrt_top((uint32_t)u);
        const unsigned __int128 n = (unsigned __int128)u << 32;
        if (!((unsigned __int128)root * root <= n && n < (unsigned __int128)(root + 1u) * (root + 1u))) {
            if (wrong++ < 5u) {
                printf("u = %llu: %llu is not floor(sqrt(u 2^32))\n", (unsigned long long)u,
                       (unsigned long long)root);
            }
        }
    }
    if (argc == 1) {
        printf("%llu of 3 * 2^30 arguments wrong\n", wrong);
    } else {
        printf("%llu of the %llu arguments [%llu, %llu) wrong\n", wrong,
               (unsigned long long)(end - first), (unsigned long long)first,
               (unsigned long long)end);
    }
    return wrong != 0u;
}
