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

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define TIE_TOLERANCE 1e-12
/* a step inlined at each use (the same operations: inlining changes no rounding) */
#define HLSA_STEP static inline __attribute__((always_inline))

static double pairwise_sum_blocks(const double *a, int64_t n);

/* numpy's pairwise summation of a contiguous double array (numpy/_core/src/umath/loops_utils.h),
 * what np.sum(..., axis=-1) computes for each row: below 8 elements a sequential sum from 0.
 * (inlined where it is called), else by blocks of 8. */
static inline double pairwise_sum(const double *a, int64_t n)
{
    if (n < 8) {
        double res = 0.;
        for (int64_t i = 0; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    return pairwise_sum_blocks(a, n);
}

/* pairwise_sum of n >= 8 elements. */
static double pairwise_sum_blocks(const double *a, int64_t n)
{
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
HLSA_STEP void observe(double *reliability, double *mean, double *observations, int64_t at,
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
HLSA_STEP void reinforce(double *p, const double *j, const uint8_t *mask, const double *initial,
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
    const double tied = least + TIE_TOLERANCE;
    for (int64_t i = 0; i < width; i++) {
        winners += (mask[i] ? j[i] : INFINITY) <= tied;
    }
    double scale = 1.0 / (k + 2.0);
    double keep = lam * (k + 1.0) * scale;
    double gain = (k * (1.0 - lam) + 1.0) * scale;
    double back = (1.0 - lam) * scale;
    double share = 1.0 / (double)winners;
    for (int64_t i = 0; i < width; i++) {
        double delta = (mask[i] ? j[i] : INFINITY) <= tied ? share : 0.0;
        p[i] = keep * p[i] + gain * delta + back * initial[i];
    }
}

/* Step 5(c) after the observation: an event automaton's J row 1 - R + C (5.19) and the
 * reinforcement (5.20)/(5.22) at its k-th update; an automaton of one action only counts the
 * update.  p, reliability, cost, mask and initial point at the automaton's row. */
static void reinforce_event(double *p, const double *reliability, const double *cost,
                            const uint8_t *mask, const double *initial, double *updates,
                            int64_t actions, int64_t width, double lam, double *row)
{
    if (actions == 1) {
        *updates = *updates + 1;
        return;
    }
    for (int64_t i = 0; i < width; i++) {
        row[i] = 1.0 - reliability[i] + cost[i];
    }
    double k = *updates;
    reinforce(p, row, mask, initial, width, k, lam);
    *updates = k + 1;
}

/* Step 7's J of every production of one top automaton: each event automaton's (5.1)/(5.2)
 * (R and C under its probabilities), the production's reliability (5.3) as their product,
 * its cost (5.5) as their pairwise sum, J = 1 - R + C (5.23).  events holds the automaton's
 * KT x LP event automata (-1 past a production's end); b_p and b_reliability point at the
 * run's bottom rows, b_cost at the bottom costs; a production without events has the
 * reliability empty, and a directly reinforced automaton's own estimates (direct, else NULL)
 * replace (5.3).  row (KB), r_ev and c_ev (LP) are scratch. */
static void production_costs(double *j, const int64_t *events, int64_t KT, int64_t LP,
                             const double *b_p, const double *b_reliability,
                             const double *b_cost, int64_t KB, double empty,
                             const double *direct, double *row, double *r_ev, double *c_ev)
{
    for (int64_t s = 0; s < KT; s++) {
        const int64_t *own = events + s * LP;
        int has_events = 0;
        for (int64_t c = 0; c < LP; c++) {
            int64_t b = own[c];
            if (b >= 0) {
                const double *pb = b_p + b * KB, *rb = b_reliability + b * KB;
                const double *cb = b_cost + b * KB;
                if (KB < 8) { /* pairwise_sum's sequential sums of the rounded products */
                    double r_sum = 0., c_sum = 0.;
                    for (int64_t i = 0; i < KB; i++) {
                        r_sum += pb[i] * rb[i];
                        c_sum += pb[i] * cb[i];
                    }
                    r_ev[c] = r_sum;
                    c_ev[c] = c_sum;
                } else {
                    for (int64_t i = 0; i < KB; i++) {
                        row[i] = pb[i] * rb[i];
                    }
                    r_ev[c] = pairwise_sum(row, KB);
                    for (int64_t i = 0; i < KB; i++) {
                        row[i] = pb[i] * cb[i];
                    }
                    c_ev[c] = pairwise_sum(row, KB);
                }
                has_events = 1;
            } else {
                r_ev[c] = 1.0;
                c_ev[c] = 0.0;
            }
        }
        double rel = r_ev[0];
        for (int64_t c = 1; c < LP; c++) {
            rel *= r_ev[c];
        }
        if (!has_events) {
            rel = empty;
        }
        if (direct != NULL) {
            rel = direct[s];
        }
        j[s] = 1.0 - rel + pairwise_sum(c_ev, LP);
    }
}

#endif
