/* Host-side closed-loop driver: the CasADi-generated plant and the generated controller,
 * one sample at a time, in one compiled loop. Not target code.
 *
 * The plant is a library of its own, compiled with its constants an input (par, after
 * m_ped); the caller hands its functions in as pointers, so one plant serves every
 * controller and every bridge of a study. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ribbonopt_ctrl.h"

typedef long long int casadi_int;
typedef int (*plant_eval)(const double **arg, double **res, casadi_int *iw, double *w, int mem);
typedef int (*plant_work)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);

size_t ro_sim_state_size(void)
{
    return sizeof(ro_state);
}

int ro_sim_init(ro_state *st)
{
    ro_params par;
    ro_default_params(&par);
    return ro_init(st, &par);
}

/* outputs, step: the plant's plant_outputs and plant_step_qdd with their _work functions;
 * par: the bridge's constants, the plant's input after m_ped.
 * x: (nx) in/out. f: (n, nd). mped: (n_mped, nm) with n_mped 1 or n. noise: (n, S).
 * y_out: (n, ny); spool_out, ref_out: (n, M); status_out: (n). Returns the number of samples
 * completed (n, or fewer if the state stopped being finite), or -1 on no memory. */
int ro_sim_run(ro_state *st, plant_eval plant_outputs, plant_work plant_outputs_work, plant_eval plant_step_qdd,
               plant_work plant_step_qdd_work, const double *par, int64_t n, int64_t nx, int64_t nd, int64_t nm, int64_t ny, int64_t n_mped,
               double *x, const double *f, const double *mped, const double *noise, int64_t tick0,
               double *y_out, double *spool_out, double *ref_out, uint32_t *status_out)
{
    casadi_int a1, r1, i1, w1, a2, r2, i2, w2;
    double *w, *xn, *y, *qdd, *ldl;
    casadi_int *iw;
    const double *arg[8];
    double *res[4];
    double u[RO_N_MUSCLES];
    int64_t k;
    int64_t j;
    ro_inputs in;
    ro_outputs out;
    plant_step_qdd_work(&a1, &r1, &i1, &w1);
    plant_outputs_work(&a2, &r2, &i2, &w2);
    if (a1 > 8 || a2 > 8 || r1 > 4 || r2 > 4) {
        return -1; /* the generated functions need more argument slots than this driver has */
    }
    w = (double *)malloc(sizeof(double) * (size_t)(w1 > w2 ? w1 : w2) + 8);
    iw = (casadi_int *)malloc(sizeof(casadi_int) * (size_t)(i1 > i2 ? i1 : i2) + 8);
    xn = (double *)malloc(sizeof(double) * (size_t)nx);
    y = (double *)malloc(sizeof(double) * (size_t)ny);
    qdd = (double *)malloc(sizeof(double) * (size_t)nx);
    ldl = (double *)malloc(sizeof(double) * (size_t)(nx * nx)); /* M's factor, n (n + 1) / 2 < nx² */
    if (w == NULL || iw == NULL || xn == NULL || y == NULL || qdd == NULL || ldl == NULL) {
        free(w); free(iw); free(xn); free(y); free(qdd); free(ldl);
        return -1;
    }
    memset(u, 0, sizeof u);
    for (k = 0; k < n; ++k) {
        const double *fk = f + k * nd;
        const double *mk = mped + (n_mped > 1 ? k : 0) * nm;
        arg[0] = x; arg[1] = u; arg[2] = fk; arg[3] = mk; arg[4] = par;
        res[0] = y;
        res[1] = qdd; /* the accelerations the sensors read are the step's first RK stage */
        res[2] = ldl; /* and, if the plant has it, its factor of M(q) for the later stages */
        plant_outputs(arg, res, iw, w, 0);
        in.tick = (uint32_t)(tick0 + k);
        for (j = 0; j < RO_N_SENSORS; ++j) {
            in.acceleration[j] = (ro_real)(y[j] + noise[k * RO_N_SENSORS + j]);
        }
        for (j = 0; j < RO_N_MUSCLES; ++j) {
            in.force_N[j] = (ro_real)y[RO_N_SENSORS + j];
            in.pressure_abs_Pa[j] = (ro_real)y[RO_N_SENSORS + RO_N_MUSCLES + j];
            in.contraction_pct[j] = (ro_real)y[RO_N_SENSORS + 2 * RO_N_MUSCLES + j];
        }
        status_out[k] = ro_step(st, &in, &out);
        for (j = 0; j < RO_N_MUSCLES; ++j) {
            u[j] = (double)out.spool[j];
            spool_out[k * RO_N_MUSCLES + j] = u[j];
            ref_out[k * RO_N_MUSCLES + j] = (double)out.force_ref_N[j];
        }
        memcpy(y_out + k * ny, y, sizeof(double) * (size_t)ny);
        arg[0] = x; arg[1] = u; arg[2] = fk; arg[3] = mk; arg[4] = par; arg[5] = qdd; arg[6] = ldl;
        res[0] = xn;
        plant_step_qdd(arg, res, iw, w, 0);
        for (j = 0; j < nx; ++j) {
            if (!isfinite(xn[j])) {
                free(w); free(iw); free(xn); free(y); free(qdd); free(ldl);
                return k + 1;
            }
        }
        memcpy(x, xn, sizeof(double) * (size_t)nx);
    }
    free(w); free(iw); free(xn); free(y); free(qdd); free(ldl);
    return n;
}
