/* Example firmware loop for the generated controller (codegen/nankai_2dof).
 *
 * Build on a host:  cc -std=c99 -O2 -I ../nankai_2dof firmware_loop.c ../nankai_2dof/fjr_controller.c -lm
 * On the target, replace the three board functions (read_sensors, apply_torque,
 * wait_for_tick) by the HAL's and drop the host plant below.  This host version closes the
 * loop around a crude model of the 2-DOF arm so that it runs and ends. */
#include <math.h>
#include <stdio.h>
#include "fjr_controller.h"

#define TICKS 3000              /* 3 s at 1 kHz; on the target: for (;;) */

/* ---- host stand-ins for the board ------------------------------------------------------ */
static fjr_real plant_q[FJR_NJ], plant_theta[FJR_NJ], plant_dq[FJR_NJ], plant_dtheta[FJR_NJ];

static void read_sensors(fjr_real q[FJR_NJ], fjr_real theta[FJR_NJ], fjr_real dq[FJR_NJ],
                         fjr_real dtheta[FJR_NJ])
{
    int i;
    for (i = 0; i < FJR_NJ; ++i) {
        q[i] = plant_q[i]; theta[i] = plant_theta[i]; dq[i] = plant_dq[i]; dtheta[i] = plant_dtheta[i];
    }
}

/* A crude stand-in for the arm (only so that the example runs and ends): the model's
 * gravity and springs, the link inertia matrix replaced by its diagonal at q2 = 0,
 * semi-implicit Euler with 10 substeps per tick.  The real arm is the plant on the target. */
static void apply_torque(const fjr_real tau[FJR_NJ], fjr_real dt)
{
    const double m[2] = {0.219, 0.0108}, k[2] = {21.02, 17.75}, jm[2] = {0.1, 0.03};
    const double bl[2] = {0.01, 0.005}, bm[2] = {0.1, 0.05};
    int i, sub;
    for (sub = 0; sub < 10; ++sub) {
        const double h = (double)dt / 10, s12 = sin((double)(plant_q[0] + plant_q[1]));
        const double g[2] = {6.17 * sin((double)plant_q[0]) + 0.53 * s12, 0.53 * s12};
        for (i = 0; i < FJR_NJ; ++i) {
            const double spring = k[i] * (double)(plant_theta[i] - plant_q[i]);
            plant_dq[i] += (fjr_real)(h * (spring - g[i] - bl[i] * (double)plant_dq[i]) / m[i]);
            plant_dtheta[i] += (fjr_real)(h * ((double)tau[i] - spring - bm[i] * (double)plant_dtheta[i]) / jm[i]);
            plant_q[i] += (fjr_real)(h * (double)plant_dq[i]);
            plant_theta[i] += (fjr_real)(h * (double)plant_dtheta[i]);
        }
    }
}

static void wait_for_tick(void) { /* on the target: sleep until the 1 kHz timer fires */ }

/* ---- the loop ---------------------------------------------------------------------------- */
int main(void)
{
    fjr_params params;
    fjr_state state;
    fjr_real q[FJR_NJ], theta[FJR_NJ], dq[FJR_NJ], dtheta[FJR_NJ], tau[FJR_NJ];
    int tick, errors = 0, rc;

    fjr_default_params(&params);        /* gains from the gains file; change fields here */
    read_sensors(q, theta, dq, dtheta);
    rc = fjr_reset(&state, &params, q, theta);
    if (rc != FJR_OK && rc != FJR_E_NEWTON) return 1;

    for (tick = 0; tick < TICKS; ++tick) {
        wait_for_tick();
        read_sensors(q, theta, dq, dtheta);
        rc = fjr_step(&state, &params, q, theta, dq, dtheta, tau);
        if (rc != FJR_OK) ++errors;     /* tau is still finite and saturated: apply it */
        apply_torque(tau, params.dt);
    }
    printf("final q = %.4f %.4f (qd = %.4f %.4f), ticks with a non-zero code: %d\n",
           (double)plant_q[0], (double)plant_q[1], (double)params.qd[0], (double)params.qd[1], errors);
    return 0;
}
