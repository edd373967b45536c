/* smo_isqrt_top against floor(sqrt(u 2^32)) for every u in [2^30, 2^32), in 128-bit
 * arithmetic (gcc and clang on 64-bit hosts): firmware_sim/isqrt_check.py builds and runs it. */
#include <stdio.h>
#include "smo_fixed.h"

int main(void)
{
    unsigned long long wrong = 0u;
    uint64_t u;
    for (u = (uint64_t)1 << 30; u < ((uint64_t)1 << 32); ++u) {
        const uint64_t root = smo_isqrt_top((uint32_t)u);
        const unsigned __int128 n = (unsigned __int128)u << 32;
        if (!((unsigned __int128)root * root <= n && n < (unsigned __int128)(root + 1u) * (root + 1u))) {
            if (wrong++ < 5u) {
                printf("u = %llu: %llu is not floor(sqrt(u 2^32))\n", (unsigned long long)u,
                       (unsigned long long)root);
            }
        }
    }
    printf("%llu of 3 * 2^30 arguments wrong\n", wrong);
    return wrong != 0u;
}
