/* Fuzz harness for the generated controller (run under -fsanitize=address,undefined):
 * N calls of fjr_step / fjr_law / fjr_reset with random, extreme and non-finite inputs,
 * states and parameters.  Fails (exit 1) if tau or e_p' is ever non-finite, a return code is
 * unknown, or a call that succeeded leaves a non-finite state. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "fjr_controller.h"

static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;

static unsigned long long next_u64(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static double uniform(void) { return (double)(next_u64() >> 11) / 9007199254740992.0; }

/* A value: usually plausible, sometimes huge, tiny, denormal, inf or NaN. */
static fjr_real value(double scale)
{
    const double special[] = {0.0, -0.0, 1e300, -1e300, 1e-300, 4.9e-324, 1e38, -1e38, 3.4e38, 1e-45};
    unsigned long long r = next_u64() % 100;
    if (r < 80) return (fjr_real)(scale * (2.0 * uniform() - 1.0));
    if (r < 90) return (fjr_real)special[next_u64() % 10];
    if (r < 94) return (fjr_real)INFINITY;
    if (r < 96) return (fjr_real)-INFINITY;
    if (r < 98) return (fjr_real)NAN;
    return (fjr_real)(1e6 * (2.0 * uniform() - 1.0));
}

static fjr_real gain(fjr_real nominal)
{
    return nominal * (fjr_real)(0.2 + 2.0 * uniform());
}

/* Pointer to the k-th scalar of the parameter struct (k < n_scalars), for one-field mutations. */
static fjr_real *param_slot(fjr_params *p, unsigned long long k)
{
    fjr_real *vec[] = {p->Kp, p->Kd, p->S, p->Gamma, p->Km,
#ifdef FJR_LAW_PBC_LSE
                       p->rho,
#endif
                       p->qd, p->torque_limit};
    const unsigned long long nvec = sizeof vec / sizeof vec[0];
    if (k < nvec * FJR_NJ) return &vec[k / FJR_NJ][k % FJR_NJ];
    k -= nvec * FJR_NJ;
#ifdef FJR_LAW_PBC_LSE
    if (k == 0) return &p->KH;
    --k;
#endif
    return k == 0 ? &p->dt : &p->newton_tol;
}

static int finite_vec(const fjr_real *x)
{
    int i;
    for (i = 0; i < FJR_NJ; ++i) if (!isfinite(x[i])) return 0;
    return 1;
}

int main(int argc, char **argv)
{
    long calls = argc > 1 ? atol(argv[1]) : 1000000L, k, bad_tau = 0, bad_state = 0, bad_rc = 0;
    long codes[6] = {0, 0, 0, 0, 0, 0};
    fjr_params def, p;
    fjr_state s;
    fjr_real q[FJR_NJ], th[FJR_NJ], dq[FJR_NJ], dth[FJR_NJ], ep[FJR_NJ], qb[FJR_NJ], tau[FJR_NJ], epd[FJR_NJ];
    int i, rc;
    fjr_default_params(&def);
    p = def;
    for (i = 0; i < FJR_NJ; ++i) q[i] = th[i] = 0;
    fjr_reset(&s, &p, q, th);
    for (k = 0; k < calls; ++k) {
        unsigned long long mode = next_u64() % 100;
        if (mode < 20) {              /* new parameters: valid, or valid but one field broken */
            p = def;
            for (i = 0; i < FJR_NJ; ++i) {
                p.Kp[i] = gain(def.Kp[i]); p.Kd[i] = gain(def.Kd[i]); p.S[i] = gain(def.S[i]);
                p.Gamma[i] = gain(def.Gamma[i]); p.Km[i] = gain(def.Km[i]);
#ifdef FJR_LAW_PBC_LSE
                p.rho[i] = gain(def.rho[i]);
#endif
                p.qd[i] = (fjr_real)(2.0 * uniform() - 1.0);
                p.torque_limit[i] = next_u64() % 10 ? gain(def.torque_limit[i]) : (fjr_real)INFINITY;
            }
#ifdef FJR_LAW_PBC_LSE
            p.KH = gain(def.KH);
#endif
            p.dt = (fjr_real)(1e-4 + 1e-2 * uniform());
            p.newton_tol = (fjr_real)(1e-9 + 1e-2 * uniform());
            p.newton_max_iter = 1 + (int)(next_u64() % FJR_NEWTON_CAP);
            if (next_u64() % 4 == 0) {
                if (next_u64() % 4 == 0) p.newton_max_iter = (int)(next_u64() % 3) - 1 + (next_u64() % 2) * (FJR_NEWTON_CAP + 1);
                else *param_slot(&p, next_u64() % (8 * FJR_NJ + 3)) = value(1e3);
            }
        }
        for (i = 0; i < FJR_NJ; ++i) {  /* plausible, wide, or (rarely) special values */
            double scale = next_u64() % 4 ? 1.0 : 1e3;
            q[i] = (fjr_real)(4.0 * scale * (2.0 * uniform() - 1.0));
            th[i] = q[i] + (fjr_real)(0.5 * (2.0 * uniform() - 1.0));
            dq[i] = (fjr_real)(20.0 * scale * (2.0 * uniform() - 1.0));
            dth[i] = (fjr_real)(20.0 * scale * (2.0 * uniform() - 1.0));
            ep[i] = (fjr_real)(2.0 * uniform() - 1.0);
            qb[i] = th[i] + (fjr_real)(0.3 * (2.0 * uniform() - 1.0));
        }
        if (next_u64() % 5 == 0) {
            fjr_real *in[] = {q, th, dq, dth, ep, qb};
            in[next_u64() % 6][next_u64() % FJR_NJ] = value(next_u64() % 2 ? 1e3 : 1e30);
        }
        if (mode < 60) {
            if (next_u64() % 50 == 0) s.ep[0] = value(1e3);
            rc = fjr_step(&s, &p, q, th, dq, dth, tau);
            if ((rc == FJR_OK || rc == FJR_E_NEWTON) && !(finite_vec(s.ep) && finite_vec(s.qbar))) ++bad_state;
            if (rc == FJR_OK || rc == FJR_E_NEWTON) {
                for (i = 0; i < FJR_NJ; ++i) if (fabs((double)tau[i]) > (double)p.torque_limit[i]) ++bad_tau;
            }
        } else if (mode < 95) {
            rc = fjr_law(&p, q, th, dq, dth, ep, qb, tau, epd);
            if (!finite_vec(epd) || !finite_vec(qb)) {
                if (rc == FJR_OK || rc == FJR_E_NEWTON || rc == FJR_E_NUMERIC) ++bad_state;
            }
        } else {
            rc = fjr_reset(&s, &p, q, th);
            for (i = 0; i < FJR_NJ; ++i) tau[i] = 0;
        }
        if (rc < 0 || rc > 5) ++bad_rc; else ++codes[rc];
        if (!finite_vec(tau)) ++bad_tau;
    }
    printf("calls=%ld nonfinite_tau=%ld bad_state=%ld bad_rc=%ld codes=%ld,%ld,%ld,%ld,%ld,%ld\n", calls, bad_tau,
           bad_state, bad_rc, codes[0], codes[1], codes[2], codes[3], codes[4], codes[5]);
    return (bad_tau || bad_state || bad_rc) ? 1 : 0;
}
