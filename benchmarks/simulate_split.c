/* Where a sample of the compiled closed loop goes (benchmarks/bench_simulate_split.py):
 * the whole loop (sim_driver.c's ro_sim_run), then the plant's outputs alone and its step
 * alone over the same samples, in CPU seconds. Linked with the plant's C and the loop's
 * (driver and controller) as the simulator compiles them, but into one program.
 *
 * usage: simulate_split DIR NX ND NM NY REPEATS
 * DIR holds par.bin, f.bin (n, ND), mped.bin (n, NM), x0.bin (NX) as float64; writes
 * DIR/y.bin (n, NY) and the final state after it; prints "loop_s outputs_s step_s controller_s air_s". */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ribbonopt_ctrl.h"

typedef long long int casadi_int;
typedef int (*plant_eval)(const double **arg, double **res, casadi_int *iw, double *w, int mem);
typedef int (*plant_work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
int plant_outputs(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int plant_outputs_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
int plant_step_qdd(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int plant_step_qdd_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
/* the step's air part alone (its outputs' last 2 M entries), the step's inputs */
int split_air(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int split_air_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
size_t ro_sim_state_size(void);
int ro_sim_init(ro_state *st);
int ro_sim_run(ro_state *st, plant_eval, plant_work, plant_eval, plant_work, const double *par, int64_t n,
               int64_t nx, int64_t nd, int64_t nm, int64_t ny, int64_t n_mped, double *x, const double *f,
               const double *mped, const double *noise, int64_t tick0, double *y_out, double *spool_out,
               double *ref_out, uint32_t *status_out);

static double *slurp(const char *dir, const char *name, size_t *count)
{
    char p[4096];
    FILE *f;
    long nb;
    double *b;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    f = fopen(p, "rb");
    if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (nb = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "cannot read %s\n", p);
        exit(2);
    }
    b = malloc((size_t)nb + 8);
    if (b == NULL || fread(b, 1, (size_t)nb, f) != (size_t)nb) {
        fprintf(stderr, "cannot read %s\n", p);
        exit(2);
    }
    fclose(f);
    *count = (size_t)nb / sizeof(double);
    return b;
}

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    size_t c;
    int64_t nx, nd, nm, ny, n, k, r, reps;
    double *par, *f, *mp, *x0, *x, *Y, *U, *R, *nz, *y, *qdd, *ldl, *xn, *w, u[RO_N_MUSCLES];
    double loop = 1e300, outs = 1e300, step = 1e300, ctrl = 1e300, air = 1e300, t0;
    ro_inputs in;
    ro_outputs out;
    int64_t j;
    uint32_t sum = 0;
    casadi_int *iw, a1, r1, i1, w1, a2, r2, i2, w2, a3, r3, i3, w3;
    const double *arg[8];
    double *res[4];
    uint32_t *ST;
    ro_state *st;
    char p[4096];
    FILE *o;
    if (argc != 7) {
        fprintf(stderr, "usage: %s DIR NX ND NM NY REPEATS\n", argv[0]);
        return 2;
    }
    nx = atoll(argv[2]); nd = atoll(argv[3]); nm = atoll(argv[4]); ny = atoll(argv[5]); reps = atoll(argv[6]);
    par = slurp(argv[1], "par.bin", &c);
    f = slurp(argv[1], "f.bin", &c);
    n = (int64_t)c / nd;
    mp = slurp(argv[1], "mped.bin", &c);
    x0 = slurp(argv[1], "x0.bin", &c);
    plant_step_qdd_work(&a1, &r1, &i1, &w1);
    plant_outputs_work(&a2, &r2, &i2, &w2);
    split_air_work(&a3, &r3, &i3, &w3);
    w1 = w1 > w2 ? w1 : w2;
    i1 = i1 > i2 ? i1 : i2;
    w = malloc(sizeof(double) * (size_t)(w1 > w3 ? w1 : w3) + 8);
    iw = malloc(sizeof(casadi_int) * (size_t)(i1 > i3 ? i1 : i3) + 8);
    x = malloc(sizeof(double) * (size_t)nx); xn = malloc(sizeof(double) * (size_t)nx);
    qdd = malloc(sizeof(double) * (size_t)nx); ldl = malloc(sizeof(double) * (size_t)(nx * nx));
    y = malloc(sizeof(double) * (size_t)ny); Y = malloc(sizeof(double) * (size_t)(n * ny));
    U = malloc(sizeof(double) * (size_t)(n * RO_N_MUSCLES)); R = malloc(sizeof(double) * (size_t)(n * RO_N_MUSCLES));
    nz = calloc((size_t)(n * RO_N_SENSORS), sizeof(double)); ST = malloc(sizeof(uint32_t) * (size_t)n);
    st = malloc(ro_sim_state_size());
    if (!w || !iw || !x || !xn || !qdd || !ldl || !y || !Y || !U || !R || !nz || !ST || !st) {
        fprintf(stderr, "no memory\n");
        return 2;
    }
    for (r = 0; r < reps; ++r) {
        memcpy(x, x0, sizeof(double) * (size_t)nx);
        ro_sim_init(st);
        t0 = cpu_s();
        if (ro_sim_run(st, plant_outputs, plant_outputs_work, plant_step_qdd, plant_step_qdd_work, par, n, nx, nd, nm,
                       ny, n, x, f, mp, nz, 0, Y, U, R, ST) != n) {
            fprintf(stderr, "the loop stopped early\n");
            return 1;
        }
        t0 = cpu_s() - t0;
        loop = t0 < loop ? t0 : loop;
    }
    snprintf(p, sizeof p, "%s/y.bin", argv[1]);
    o = fopen(p, "wb");
    if (o == NULL) {
        return 2;
    }
    fwrite(Y, sizeof(double), (size_t)(n * ny), o);
    fwrite(x, sizeof(double), (size_t)nx, o);
    fclose(o);
    /* the plant's two functions apart, at the initial state with the spool shut: their
     * code is straight-line, so the cost of a call does not depend on the values */
    memset(u, 0, sizeof u);
    for (r = 0; r < reps; ++r) {
        memcpy(x, x0, sizeof(double) * (size_t)nx);
        t0 = cpu_s();
        for (k = 0; k < n; ++k) {
            arg[0] = x; arg[1] = u; arg[2] = f + k * nd; arg[3] = mp + k * nm; arg[4] = par;
            res[0] = y; res[1] = qdd; res[2] = ldl;
            plant_outputs(arg, res, iw, w, 0);
        }
        t0 = cpu_s() - t0;
        outs = t0 < outs ? t0 : outs;
        t0 = cpu_s();
        for (k = 0; k < n; ++k) {
            arg[0] = x; arg[1] = u; arg[2] = f + k * nd; arg[3] = mp + k * nm; arg[4] = par; arg[5] = qdd; arg[6] = ldl;
            res[0] = xn;
            plant_step_qdd(arg, res, iw, w, 0);
        }
        t0 = cpu_s() - t0;
        step = t0 < step ? t0 : step;
        t0 = cpu_s();
        for (k = 0; k < n; ++k) {
            arg[0] = x; arg[1] = u; arg[2] = f + k * nd; arg[3] = mp + k * nm; arg[4] = par; arg[5] = qdd; arg[6] = ldl;
            res[0] = xn;
            split_air(arg, res, iw, w, 0);
        }
        t0 = cpu_s() - t0;
        air = t0 < air ? t0 : air;
    }
    for (r = 0; r < reps; ++r) {
        ro_sim_init(st);
        t0 = cpu_s();
        for (k = 0; k < n; ++k) { /* as sim_driver.c feeds it (no noise) */
            in.tick = (uint32_t)k;
            for (j = 0; j < RO_N_SENSORS; ++j) {
                in.acceleration[j] = (ro_real)Y[k * ny + j];
            }
            for (j = 0; j < RO_N_MUSCLES; ++j) {
                in.force_N[j] = (ro_real)Y[k * ny + RO_N_SENSORS + j];
                in.pressure_abs_Pa[j] = (ro_real)Y[k * ny + RO_N_SENSORS + RO_N_MUSCLES + j];
                in.contraction_pct[j] = (ro_real)Y[k * ny + RO_N_SENSORS + 2 * RO_N_MUSCLES + j];
            }
            sum += ro_step(st, &in, &out);
        }
        t0 = cpu_s() - t0;
        ctrl = t0 < ctrl ? t0 : ctrl;
    }
    printf("%.6f %.6f %.6f %.6f %.6f %u\n", loop, outs, step, ctrl, air, (unsigned)(sum & 1u));
    return 0;
}
