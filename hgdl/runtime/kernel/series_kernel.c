/* The recorded series of a block of task runs of every run, summed exactly over the runs, for the
 * machines the lockstep kernel simulates (compiled after hlsa_kernel.c, whose pairwise_sum it
 * uses).
 *
 * Every series is the one of hgdl/runtime/series.py and hgdl/runtime/entropies.py, operation for
 * operation, so that the values are bit-identical to the numpy path's:
 *   (5.1)/(5.2) event estimates, (5.3)/(5.5) production estimates, J = 1 - R + C of (5.19) and
 *   (5.23), the event entropy of Def. 5.3.11, the task's J, cost and entropy (5.13), the entropies
 *   in the believed state and the command terms of (5.15) summed over the derivations
 *   (theory/entropy.py derivation_terms), the occupancies, and the true J of regret.py.
 * Base-2 logarithms are numpy's (passed in: LOG_* arrays), so that p log2 p (entropy.plogp: 0
 * where p is not > 0) is numpy's bit for bit.  Sums over a last axis are numpy's pairwise
 * summation (np.sum, sums.sum_last), products are sequential (np.prod, sums.prod_last), the
 * step of the derivation's mass (flow @ moves, a 0/1 matrix) adds the productions in order.
 * (np.sum starts from +0.0: np_sum.)
 *
 * Each series of each (task run b, run r) is either summed over the runs into SUM pointers, as
 * accumulation.quantize_sum does (rint(v * 2^40) as int64, counts truncated to int64), or
 * written out into VALUE pointers (b, r, ...), or both; a null pointer skips it.
 */
#include <stdlib.h>

enum block_dimension {
    D_ROWS, D_RUNS, D_AB, D_KB, D_AT, D_KT, D_LP, D_L, D_E, D_S, D_NC, D_NN, D_P, D_STEPS,
    D_KEYS, D_REGRET, D_ALL_DIRECT, D_SEQUENTIAL, N_BLOCK_DIMENSIONS
};

enum block_pointer {
    /* the program */
    K_EVENT_AUTOMATON, K_COST, K_TOP_EVENT_AUTOMATA, K_EMPTY, K_DIRECT, K_PRODUCTION_EVENTS,
    K_PREMISE, K_SLOT, K_FOLLOWING, K_SUBSET_AUTOMATON, K_START, K_STATE_KEY, K_TABLE,
    /* the block's raw arrays, (rows, runs, ...) */
    K_BP, K_BR, K_BN, K_BU, K_TP, K_TR, K_TU, K_TASKS, K_BELIEVED, K_SPENT, K_APPLIED, K_TRUE,
    K_COMMAND, K_LOG_BP, K_LOG_BR, K_LOG_BQ, K_LOG_TP,
    /* out: R(c|x) of the command each run issued, (rows, runs) */
    K_ISSUED_RELIABILITY,
    N_BLOCK_POINTERS
};

/* the series, in the order of Series.statistics (issued_command_entropy is numpy's, from
 * K_ISSUED_RELIABILITY) */
enum statistic {
    ALGORITHM_PROBABILITY, ALGORITHM_RELIABILITY, ALGORITHM_COST_FUNCTION, EVENT_RELIABILITY,
    EVENT_COST, EVENT_ENTROPY, PRODUCTION_PROBABILITY, PRODUCTION_RELIABILITY, PRODUCTION_COST,
    PRODUCTION_COST_FUNCTION, ALGORITHM_OBSERVATIONS, EVENT_UPDATES, SUBSET_UPDATES, TASK_COST,
    TASK_COST_FUNCTION, TASK_ENTROPY, EVENT_ENTROPY_BELIEVED, COMMAND_TASK_EQUIVOCATION,
    COMMAND_MEAN_TASK_ENTROPY, COMMAND_RELIABILITY, STATE_COMMAND_OCCUPANCY,
    TASK_TRUE_COST_FUNCTION, TRUE_STATE_OCCUPANCY,
    N_STATISTICS
};

#define SCALE 1099511627776.0 /* 1 / QUANTUM = 2^40 */

/* np.sum over a contiguous last axis: the reduction starts from its identity, +0.0, so an
 * all-negative-zero row sums to +0.0 */
static inline double np_sum(const double *a, int64_t n)
{
    if (n < 8) { /* pairwise_sum's first case, inline */
        double res = 0.;
        for (int64_t i = 0; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    return 0.0 + pairwise_sum(a, n);
}

/* rint(x) (np.rint: to nearest, ties to even) as an int64: below 2^51 in magnitude, adding and
 * subtracting 1.5 * 2^52 rounds exactly so (the current rounding mode is to nearest, as numpy
 * assumes), without a call into libm */
static inline int64_t quantized(double x)
{
    const double shift = 6755399441055744.0; /* 1.5 * 2^52 */
    if (fabs(x) < 2251799813685248.0) {      /* 2^51 */
        return (int64_t)((x + shift) - shift); /* not reassociated: no -ffast-math */
    }
    return (int64_t)rint(x);
}

/* np.sum over an axis that is not the innermost of its array's layout: in order */
static inline double sequential_sum(const double *a, int64_t n)
{
    double res = 0.0;
    for (int64_t i = 0; i < n; i++) {
        res += a[i];
    }
    return res;
}

/* entropy.plogp of p given numpy's log2(p) */
static inline double plogp(double p, double log2p)
{
    return p > 0.0 ? log2p * p : 0.0;
}

/* The values v (width) of one series of run r at row b: summed (quantized or counted) and/or
 * written out. */
static void emit(int64_t *const *sums, double *const *values, int which, int counted,
                 int64_t b, int64_t r, int64_t runs, const double *v, int64_t width)
{
    int64_t *sum = sums[which];
    double *value = values[which];
    if (sum != 0) {
        sum += b * width;
        if (counted) {
            for (int64_t j = 0; j < width; j++) {
                sum[j] += (int64_t)v[j];
            }
        } else {
            for (int64_t j = 0; j < width; j++) {
                sum[j] += quantized(v[j] * SCALE);
            }
        }
    }
    if (value != 0) {
        value += (b * runs + r) * width;
        for (int64_t j = 0; j < width; j++) {
            value[j] = v[j];
        }
    }
}

int hlsa_block_series(const int64_t *dim, void *const *ptr, int64_t *const *sums,
                      double *const *values)
{
    const int64_t B = dim[D_ROWS], R = dim[D_RUNS], AB = dim[D_AB], KB = dim[D_KB];
    const int64_t AT = dim[D_AT], KT = dim[D_KT], LP = dim[D_LP], L = dim[D_L], E = dim[D_E];
    const int64_t S = dim[D_S], NC = dim[D_NC], NN = dim[D_NN], P = dim[D_P];
    const int64_t steps = dim[D_STEPS], keys = dim[D_KEYS];
    const int regret = (int)dim[D_REGRET], all_direct = (int)dim[D_ALL_DIRECT];
    /* the sums numpy makes in order (its arrays' layout: statistics._sequential): derivation_terms'
     * three over the productions, each production's events' entropies, its events' costs */
    typedef double (*summation)(const double *, int64_t);
    const int64_t sequential = dim[D_SEQUENTIAL];
    const summation over_choice = sequential & 1 ? sequential_sum : np_sum;
    const summation over_flow = sequential & 2 ? sequential_sum : np_sum;
    const summation over_good = sequential & 4 ? sequential_sum : np_sum;
    const summation over_production_entropy = sequential & 8 ? sequential_sum : np_sum;
    const summation over_production_cost = sequential & 16 ? sequential_sum : np_sum;

    const int64_t *event_automaton = ptr[K_EVENT_AUTOMATON];
    const double *cost = ptr[K_COST];
    const int64_t *top_event_automata = ptr[K_TOP_EVENT_AUTOMATA];
    const double *empty = ptr[K_EMPTY];
    const uint8_t *direct = ptr[K_DIRECT];
    const int64_t *production_events = ptr[K_PRODUCTION_EVENTS];
    const int64_t *premise = ptr[K_PREMISE], *slot = ptr[K_SLOT], *following = ptr[K_FOLLOWING];
    const int64_t *subset_automaton = ptr[K_SUBSET_AUTOMATON], *start = ptr[K_START];
    const int64_t *state_key = ptr[K_STATE_KEY];
    const double *table = ptr[K_TABLE];

    const double *bp_all = ptr[K_BP], *br_all = ptr[K_BR], *bn_all = ptr[K_BN];
    const double *bu_all = ptr[K_BU], *tp_all = ptr[K_TP], *tr_all = ptr[K_TR];
    const double *tu_all = ptr[K_TU], *spent = ptr[K_SPENT];
    const int64_t *tasks_all = ptr[K_TASKS], *believed_all = ptr[K_BELIEVED];
    const int64_t *applied_all = ptr[K_APPLIED], *true_all = ptr[K_TRUE];
    const int64_t *command_all = ptr[K_COMMAND];
    const double *lbp_all = ptr[K_LOG_BP], *lbr_all = ptr[K_LOG_BR], *lbq_all = ptr[K_LOG_BQ];
    const double *ltp_all = ptr[K_LOG_TP];
    double *issued_reliability = ptr[K_ISSUED_RELIABILITY];

    const int64_t wb = AB * KB, wt = AT * KT;
    int64_t widest = wb > wt ? wb : wt;
    int64_t other[] = {E, NC * P, keys * NC, S, L, LP, P, KB};
    for (int i = 0; i < 8; i++) {
        widest = other[i] > widest ? other[i] : widest;
    }
    /* scratch: v, row, r_e, c_e, h_e, h_bel, r_bel, h_r, r_r, p_r, choice, eq, mean, rel,
     * mass, succeed, flow, good */
    int64_t need = 2 * widest + 3 * AB + 2 * E + 4 * P + 3 * NC + 2 * NC * NN + 2 * NC * P;
    double *scratch = malloc(sizeof(double) * (size_t)(need > 0 ? need : 1));
    if (scratch == 0) {
        return 1;
    }
    double *v = scratch, *row = v + widest, *r_e = row + widest, *c_e = r_e + AB;
    double *h_e = c_e + AB, *h_bel = h_e + AB, *r_bel = h_bel + E, *h_r = r_bel + E;
    double *r_r = h_r + P, *p_r = r_r + P, *choice = p_r + P, *eq = choice + P, *mean = eq + NC;
    double *rel = mean + NC, *mass = rel + NC, *succeed = mass + NC * NN;
    double *flow = succeed + NC * NN, *good = flow + NC * P;

    for (int64_t b = 0; b < B; b++) {
        for (int64_t r = 0; r < R; r++) {
            const int64_t at = b * R + r;
            const double *bp = bp_all + at * wb, *br = br_all + at * wb;
            const double *lbp = lbp_all + at * wb, *lbr = lbr_all + at * wb;
            const double *lbq = lbq_all + at * wb;
            const double *tp = tp_all + at * wt, *tr = tr_all + at * wt;
            const double *ltp = ltp_all + at * wt;
            const int64_t *task = tasks_all + at * L;
            const int64_t x = believed_all[at], truth = true_all[at], issued = command_all[at];

            /* the bottom stage: p, R, J (5.19); (5.1)/(5.2); H(e|x) of Def. 5.3.11 */
            emit(sums, values, ALGORITHM_PROBABILITY, 0, b, r, R, bp, wb);
            emit(sums, values, ALGORITHM_RELIABILITY, 0, b, r, R, br, wb);
            for (int64_t i = 0; i < wb; i++) {
                v[i] = 1.0 - br[i] + cost[i];
            }
            emit(sums, values, ALGORITHM_COST_FUNCTION, 0, b, r, R, v, wb);
            for (int64_t a = 0; a < AB; a++) {
                const int64_t o = a * KB;
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = bp[o + i] * br[o + i];
                }
                r_e[a] = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = bp[o + i] * cost[o + i];
                }
                c_e[a] = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = plogp(bp[o + i], lbp[o + i]);
                }
                double choosing = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    double q = 1.0 - br[o + i];
                    double hb = -(plogp(br[o + i], lbr[o + i]) + plogp(q, lbq[o + i]));
                    row[i] = bp[o + i] * hb;
                }
                h_e[a] = -choosing + np_sum(row, KB);
            }
            emit(sums, values, EVENT_RELIABILITY, 0, b, r, R, r_e, AB);
            emit(sums, values, EVENT_COST, 0, b, r, R, c_e, AB);
            emit(sums, values, EVENT_ENTROPY, 0, b, r, R, h_e, AB);

            /* the top stage: p; (5.3)/(5.5); J (5.23) */
            emit(sums, values, PRODUCTION_PROBABILITY, 0, b, r, R, tp, wt);
            double *r_p = v, *c_p = row;
            for (int64_t a = 0; a < AT; a++) {
                for (int64_t k = 0; k < KT; k++) {
                    const int64_t *events = top_event_automata + (a * KT + k) * LP;
                    double product = 1.0, terms[LP > 0 ? LP : 1];
                    int nonempty = 0;
                    for (int64_t c = 0; c < LP; c++) {
                        int64_t e = events[c];
                        double factor = e >= 0 ? r_e[e] : 1.0;
                        product = c == 0 ? factor : product * factor;
                        terms[c] = e >= 0 ? c_e[e] : 0.0;
                        nonempty |= e >= 0;
                    }
                    double reliability = nonempty ? product : empty[a];
                    if (all_direct || direct[a]) {
                        reliability = tr[a * KT + k];
                    }
                    r_p[a * KT + k] = reliability;
                    c_p[a * KT + k] = over_production_cost(terms, LP);
                }
            }
            emit(sums, values, PRODUCTION_RELIABILITY, 0, b, r, R, r_p, wt);
            emit(sums, values, PRODUCTION_COST, 0, b, r, R, c_p, wt);
            for (int64_t i = 0; i < wt; i++) {
                r_p[i] = 1.0 - r_p[i] + c_p[i];
            }
            emit(sums, values, PRODUCTION_COST_FUNCTION, 0, b, r, R, r_p, wt);

            /* the counts */
            emit(sums, values, ALGORITHM_OBSERVATIONS, 1, b, r, R, bn_all + at * wb, wb);
            emit(sums, values, EVENT_UPDATES, 1, b, r, R, bu_all + at * AB, AB);
            emit(sums, values, SUBSET_UPDATES, 1, b, r, R, tu_all + at * AT, AT);

            /* the task just run: cost spent, J and entropy (series.task_measures) */
            emit(sums, values, TASK_COST, 0, b, r, R, spent + at, 1);
            {
                double product = 1.0;
                for (int64_t l = 0; l < L; l++) {
                    int64_t e = task[l];
                    double factor = e >= 0 ? r_e[event_automaton[e * S + x]] : 1.0;
                    product = l == 0 ? factor : product * factor;
                    row[l] = e >= 0 ? c_e[event_automaton[e * S + x]] : 0.0;
                }
                v[0] = 1.0 - product + np_sum(row, L);
                emit(sums, values, TASK_COST_FUNCTION, 0, b, r, R, v, 1);
                for (int64_t l = 0; l < L; l++) {
                    int64_t e = task[l];
                    row[l] = e >= 0 ? h_e[event_automaton[e * S + x]] : 0.0;
                }
                v[0] = np_sum(row, L);
                emit(sums, values, TASK_ENTROPY, 0, b, r, R, v, 1);
            }

            /* entropies in the believed state (entropies.entropy_measures) */
            for (int64_t e = 0; e < E; e++) {
                int64_t a = event_automaton[e * S + x];
                h_bel[e] = h_e[a];
                r_bel[e] = r_e[a];
            }
            emit(sums, values, EVENT_ENTROPY_BELIEVED, 0, b, r, R, h_bel, E);
            for (int64_t q = 0; q < P; q++) {
                const int64_t *events = production_events + q * LP;
                double product = 1.0;
                for (int64_t c = 0; c < LP; c++) {
                    int64_t e = events[c];
                    double factor = e >= 0 ? r_bel[e] : 1.0;
                    product = c == 0 ? factor : product * factor;
                    row[c] = e >= 0 ? h_bel[e] : 0.0;
                }
                h_r[q] = over_production_entropy(row, LP);
                r_r[q] = product;
                int64_t a = subset_automaton[premise[q] * S + x];
                int64_t where = a * KT + slot[q];
                p_r[q] = a >= 0 ? tp[where] : 0.0;
                choice[q] = -(a >= 0 ? plogp(tp[where], ltp[where]) : 0.0);
            }
            /* derivation_terms: every command's grammar from its start symbol */
            for (int64_t c = 0; c < NC; c++) {
                eq[c] = 0.0;
                mean[c] = 0.0;
                rel[c] = 0.0;
                for (int64_t nt = 0; nt < NN; nt++) {
                    mass[c * NN + nt] = nt == start[c] ? 1.0 : 0.0;
                    succeed[c * NN + nt] = mass[c * NN + nt];
                }
            }
            for (int64_t step = 0; step < steps; step++) {
                int any = 0;
                for (int64_t c = 0; c < NC; c++) {
                    const double *m = mass + c * NN, *s = succeed + c * NN;
                    double *f = flow + c * P, *g = good + c * P;
                    for (int64_t q = 0; q < P; q++) {
                        f[q] = m[premise[q]] * p_r[q];
                        g[q] = s[premise[q]] * p_r[q] * r_r[q];
                    }
                    for (int64_t q = 0; q < P; q++) {
                        row[q] = m[premise[q]] * choice[q];
                    }
                    eq[c] = eq[c] + over_choice(row, P);
                    for (int64_t q = 0; q < P; q++) {
                        row[q] = f[q] * h_r[q];
                    }
                    mean[c] = mean[c] + over_flow(row, P);
                    for (int64_t q = 0; q < P; q++) {
                        row[q] = following[q] < 0 ? g[q] : 0.0;
                    }
                    rel[c] = rel[c] + over_good(row, P);
                }
                for (int64_t c = 0; c < NC; c++) {
                    double *m = mass + c * NN, *s = succeed + c * NN;
                    const double *f = flow + c * P, *g = good + c * P;
                    for (int64_t nt = 0; nt < NN; nt++) {
                        m[nt] = 0.0;
                        s[nt] = 0.0;
                    }
                    for (int64_t q = 0; q < P; q++) {
                        if (following[q] >= 0) {
                            m[following[q]] += f[q];
                            s[following[q]] += g[q];
                        }
                    }
                    for (int64_t nt = 0; nt < NN; nt++) {
                        any |= m[nt] != 0.0 || s[nt] != 0.0;
                    }
                }
                if (!any) {
                    break; /* every further step adds exact zeros */
                }
            }
            emit(sums, values, COMMAND_TASK_EQUIVOCATION, 0, b, r, R, eq, NC);
            emit(sums, values, COMMAND_MEAN_TASK_ENTROPY, 0, b, r, R, mean, NC);
            emit(sums, values, COMMAND_RELIABILITY, 0, b, r, R, rel, NC);
            issued_reliability[at] = rel[issued];
            if (keys > 0) {
                int64_t key = state_key[truth];
                for (int64_t i = 0; i < keys * NC; i++) {
                    v[i] = i == key * NC + issued ? 1.0 : 0.0;
                }
                emit(sums, values, STATE_COMMAND_OCCUPANCY, 1, b, r, R, v, keys * NC);
            }

            /* regret.true_cost_function and the true states' occupancy */
            if (regret) {
                const int64_t *applied = applied_all + at * L;
                double product = 1.0;
                for (int64_t l = 0; l < L; l++) {
                    int ran = task[l] >= 0 && applied[l] >= 0;
                    int64_t e = ran ? task[l] : 0, alg = ran ? applied[l] : 0;
                    double factor = ran ? table[(e * KB + alg) * S + truth] : 1.0;
                    product = l == 0 ? factor : product * factor;
                    row[l] = ran ? cost[event_automaton[e * S + truth] * KB + alg] : 0.0;
                }
                v[0] = 1.0 - product + np_sum(row, L);
                emit(sums, values, TASK_TRUE_COST_FUNCTION, 0, b, r, R, v, 1);
                for (int64_t s = 0; s < S; s++) {
                    v[s] = s == truth ? 1.0 : 0.0;
                }
                emit(sums, values, TRUE_STATE_OCCUPANCY, 1, b, r, R, v, S);
            }
        }
    }
    free(scratch);
    return 0;
}
