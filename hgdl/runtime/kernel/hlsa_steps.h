/* The thesis scheme's per-step arithmetic, one C definition of each equation, shared by the
 * table-driven lockstep kernel (hlsa_kernel.c) and the on-line learner's compiled step
 * (learner_kernel.c): numpy's pairwise summation, the choice by inverse CDF, the observation
 * (7.2)/(6.10) with Fu's running mean (6.2.1), and the reinforcement (5.20)/(5.22) ((5.24)/(5.26)
 * at the top).  The same operations in the same order as the numpy path (schemes/thesis.py,
 * theory/estimators.py), so every user of these functions gives numpy's bits; build with
 * -ffp-contract=off.  hgdl inlines this header into each source it compiles
 * (hgdl.native.source), so the cache key of each library covers it.
 */
#ifndef HGDL_HLSA_STEPS_H
#define HGDL_HLSA_STEPS_H

#include <stdint.h>
#include <math.h>

#define TIE_TOLERANCE 1e-12

/* numpy's pairwise summation of a contiguous double array (numpy/_core/src/umath/loops_utils.h),
 * what np.sum(..., axis=-1) computes for each row. */
static double pairwise_sum(const double *a, int64_t n)
{
    if (n < 8) {
        double res = 0.;
        for (int64_t i = 0; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    if (n <= 128) {
        double r[8];
        int64_t i;
        for (int k = 0; k < 8; k++) {
            r[k] = a[k];
        }
        for (i = 8; i < n - (n % 8); i += 8) {
            for (int k = 0; k < 8; k++) {
                r[k] += a[i + k];
            }
        }
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

/* choose_by_cdf: the number of slots whose cumulative probability is <= u, at most actions-1. */
static int64_t choose_by_cdf(const double *p, int64_t width, double u, int64_t actions)
{
    double cdf = 0.;
    int64_t k = 0;
    for (int64_t j = 0; j < width; j++) {
        cdf = j == 0 ? p[0] : cdf + p[j];
        k += cdf <= u;
    }
    return k < actions - 1 ? k : actions - 1;
}

/* estimators.reliability_update (7.2), with Fu's running mean (6.2.1) when the stage keeps it. */
static void observe(double *reliability, double *mean, double *observations, int64_t at,
                    double y, int keeps_means, int accelerates, double prior, double w,
                    double lam)
{
    double n = observations[at];
    double obs = y;
    if (keeps_means) {
        double m = mean[at];
        m = m + (y - m) / (n + 1.0);
        mean[at] = m;
        if (accelerates) {
            obs = m;
        }
    }
    reliability[at] = (lam * (n + w) * reliability[at] + (n * (1.0 - lam) + 1.0) * obs
                       + (1.0 - lam) * w * prior) / (n + 1.0 + w);
    observations[at] = n + 1.0;
}

/* estimators.winners (5.22)/(5.26) then estimators.probability_update (5.20)/(5.24). */
static void reinforce(double *p, const double *j, const uint8_t *mask, const double *initial,
                      int64_t width, double k, double lam)
{
    double least = INFINITY;
    for (int64_t i = 0; i < width; i++) {
        double big = mask[i] ? j[i] : INFINITY;
        if (big < least) {
            least = big;
        }
    }
    int64_t winners = 0;
    for (int64_t i = 0; i < width; i++) {
        winners += (mask[i] ? j[i] : INFINITY) <= least + TIE_TOLERANCE;
    }
    double scale = 1.0 / (k + 2.0);
    double keep = lam * (k + 1.0) * scale;
    double gain = (k * (1.0 - lam) + 1.0) * scale;
    double back = (1.0 - lam) * scale;
    for (int64_t i = 0; i < width; i++) {
        int wins = (mask[i] ? j[i] : INFINITY) <= least + TIE_TOLERANCE;
        double delta = wins ? 1.0 / (double)winners : 0.0;
        p[i] = keep * p[i] + gain * delta + back * initial[i];
    }
}

#endif
