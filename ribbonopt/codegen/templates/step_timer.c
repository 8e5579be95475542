/* Median time of one ro_step: 201 batches of 1000 steps on realistic inputs (host timing tool). */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ribbonopt_ctrl.h"

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void)
{
    static ro_state st;
    static double per_step[201];
    ro_params par;
    ro_inputs in;
    ro_outputs out;
    unsigned long k = 0;
    int b, i, j;
    volatile double sink = 0.0;
    ro_default_params(&par);
    ro_init(&st, &par);
    for (b = 0; b < 201; ++b) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (i = 0; i < 1000; ++i, ++k) {
            double t = 1e-3 * (double)k;
            in.tick = (uint32_t)k;
            for (j = 0; j < RO_N_SENSORS; ++j) {
                in.acceleration[j] = (ro_real)(0.5 * sin(8.357 * t) + 1e-3 * (double)(k % 7));
            }
#if RO_INERTIAL
            ro_step(&st, &in, &out);
            sink += out.command_N[0];
#else
            for (j = 0; j < RO_N_MUSCLES; ++j) {
                in.force_N[j] = (ro_real)(300.0 + 20.0 * sin(8.357 * t));
                in.pressure_abs_Pa[j] = (ro_real)(2.4e5 + 1e4 * sin(8.357 * t));
                in.contraction_pct[j] = (ro_real)(10.0 + 0.2 * sin(8.357 * t));
            }
            ro_step(&st, &in, &out);
            sink += out.spool[0];
#endif
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        per_step[b] = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / 1000.0;
    }
    qsort(per_step, 201, sizeof per_step[0], cmp);
    printf("%.3f\n", per_step[100]);
    return sink == 12345.0;
}
