
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fjr_controller.h"
#define NX (4 * FJR_NJ)
@DECLS@
int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "rb");
    int reps = atoi(argv[2]), T, r, k, i;
    double *traj, acc = 0;
    fjr_real x[NX], tau[FJR_NJ];
    fjr_params P;
    fjr_state S;
    if (!f) return 2;
    fseek(f, 0, SEEK_END);
    T = (int)(ftell(f) / (long)(sizeof(double) * NX));
    fseek(f, 0, SEEK_SET);
    traj = malloc(sizeof(double) * NX * (size_t)T);
    if (fread(traj, sizeof(double) * NX, (size_t)T, f) != (size_t)T) return 3;
    fclose(f);
    fjr_default_params(&P);
    for (r = 0; r < reps; ++r) {
        struct timespec t0, t1;
        for (i = 0; i < NX; ++i) x[i] = (fjr_real)traj[i];
        @INIT@;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < T; ++k) {
            for (i = 0; i < NX; ++i) x[i] = (fjr_real)traj[k * NX + i];
            @STEP@;
            acc += (double)tau[0];
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.3f\n", ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / T);
    }
    fprintf(stderr, "checksum %.17g\n", acc);
    (void)S;
    return 0;
}
