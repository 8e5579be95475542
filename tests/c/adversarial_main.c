/* Adversarial driver for the generated controller (test code, compiled by the tests under
 * AddressSanitizer and UndefinedBehaviorSanitizer). Seeded xorshift; exits 1 on the first
 * non-finite or out-of-limit output, 0 after RO_TEST_STEPS steps. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "ribbonopt_ctrl.h"

#ifndef RO_TEST_STEPS
#define RO_TEST_STEPS 1000000L
#endif

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static uint64_t next_u64(void)
{
    uint64_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    rng_state = x;
    return x;
}

static double uniform(void)
{
    return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0);
}

/* a nominal value most of the time, otherwise one of the nasty ones */
static double nasty(double nominal, double spread, double previous)
{
    uint64_t r = next_u64() % 100u;
    switch (r) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return 1e300;
    case 4: return -1e300;
    case 5: return 4.9e-324;
    case 6: return -nominal;
    case 7: return 0.0;
    default: break;
    }
    if (r < 30u) {
        return previous; /* stuck */
    }
    return nominal + spread * (2.0 * uniform() - 1.0);
}

int main(void)
{
    static ro_state a;
    ro_params par;
    ro_inputs in;
    ro_outputs out;
    long k;
    int32_t j;
    uint32_t tick = 0u;
    double prev[1 + 3 * RO_N_MUSCLES + RO_N_SENSORS] = {0};
    ro_default_params(&par);
    if (ro_init(&a, &par) != 0) {
        return 2;
    }
    for (k = 0; k < RO_TEST_STEPS; ++k) {
        int calm = (k / 20000) % 2 == 0; /* alternate calm stretches (recovery) and storms */
        tick += (next_u64() % 500u == 0u && !calm) ? 7u : 1u;
        in.tick = tick;
        for (j = 0; j < RO_N_SENSORS; ++j) {
            double v = calm ? 0.3 * sin(0.008 * (double)k) + 0.01 * uniform() : nasty(0.3, 2.0, prev[j]);
            prev[j] = v;
            in.acceleration[j] = (ro_real)v;
        }
        for (j = 0; j < RO_N_MUSCLES; ++j) {
            double f = calm ? 300.0 + 5.0 * uniform() : nasty(300.0, 400.0, prev[RO_N_SENSORS + j]);
            double p = calm ? 2.4e5 + 1e3 * uniform() : nasty(2.4e5, 3e5, prev[RO_N_SENSORS + RO_N_MUSCLES + j]);
            double c = calm ? 10.0 + 0.1 * uniform() : nasty(10.0, 30.0, prev[RO_N_SENSORS + 2 * RO_N_MUSCLES + j]);
            prev[RO_N_SENSORS + j] = f;
            prev[RO_N_SENSORS + RO_N_MUSCLES + j] = p;
            prev[RO_N_SENSORS + 2 * RO_N_MUSCLES + j] = c;
            in.force_N[j] = (ro_real)f;
            in.pressure_abs_Pa[j] = (ro_real)p;
            in.contraction_pct[j] = (ro_real)c;
        }
        ro_step(&a, &in, &out);
        for (j = 0; j < RO_N_MUSCLES; ++j) {
            if (!isfinite(out.spool[j]) || out.spool[j] > 1 || out.spool[j] < -1) {
                printf("step %ld: spool[%d] = %g\n", k, (int)j, (double)out.spool[j]);
                return 1;
            }
            if (!isfinite(out.force_ref_N[j]) || out.force_ref_N[j] < par.min_force_N
                || out.force_ref_N[j] > RO_TEST_REF_MAX) {
                printf("step %ld: force_ref[%d] = %g\n", k, (int)j, (double)out.force_ref_N[j]);
                return 1;
            }
        }
    }
    printf("ok %ld steps, last status %lu\n", k, (unsigned long)out.status);
    return 0;
}
