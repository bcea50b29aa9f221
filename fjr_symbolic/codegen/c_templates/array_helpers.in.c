static fjr_real fjr_nonfinite(const fjr_real x[FJR_NJ])
{
    fjr_real acc = 0;
    int i;
    for (i = 0; i < FJR_NJ; ++i) acc += x[i] - x[i];
    return acc;
}

static int fjr_finite(const fjr_real x[FJR_NJ])
{
    return fjr_nonfinite(x) == 0;
}

static void fjr_zero(fjr_real x[FJR_NJ])
{
    int i;
    for (i = 0; i < FJR_NJ; ++i) x[i] = 0;
}

static void fjr_copy(fjr_real dst[FJR_NJ], const fjr_real src[FJR_NJ])
{
    int i;
    for (i = 0; i < FJR_NJ; ++i) dst[i] = src[i];
}