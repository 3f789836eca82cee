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
 * Base-2 logarithms are taken in Python (theory/logarithm.py: the C library's log2, which is
 * numpy's np.log2 where a probe finds them equal), so that p log2 p is entropy.plogp's bit for
 * bit (0 where p is not > 0): hlsa_block_changes lists the values whose logarithm is needed,
 * those of the automata the table kernel updated in the task run (it says which; the others' R(e|x),
 * C(e|x), H(e|x) and p log2 p are kept from the previous task run, in K_EVENT_* and
 * K_TOP_PLOGP), Python takes their log2, and hlsa_block_series computes the series.  A simulation
 * calls both once per task run on the live learning arrays (no copy of them is made); a block of
 * snapshots given whole has every automaton recomputed.  Sums over a last axis are numpy's pairwise
 * summation (np.sum, sums.sum_last), products are sequential (np.prod, sums.prod_last), the
 * step of the derivation's mass (flow @ moves, a 0/1 matrix) adds the productions in order.
 * (np.sum starts from +0.0: np_sum.)
 *
 * Each series of each (task run b, run r) is either summed over the runs into SUM pointers, as
 * accumulation.quantize_sum does (rint(v * 2^40) as int64, counts truncated to int64), or
 * written out into VALUE pointers (b, r, ...), or both; a null pointer skips it.  The entropies
 * in the believed state and the command terms (and R(c|x) of the issued command) are computed
 * only when D_TERMS is not 0 (entropies.TERMS: asked for); else their pointers are not read.
 */
#include <stdlib.h>
#include <string.h>
/* the series at -O3 (from here on: the table kernel's code above keeps the command line's -O2):
 * with -ffp-contract=off on the command line and no -ffast-math nothing is contracted or
 * reassociated, so every value is the same; a compiler without this pragma ignores it */
#pragma GCC optimize("O3")

enum block_dimension {
    D_ROWS, D_RUNS, D_AB, D_KB, D_AT, D_KT, D_LP, D_L, D_E, D_S, D_NC, D_NN, D_P, D_STEPS,
    D_KEYS, D_REGRET, D_ALL_DIRECT, D_SEQUENTIAL, D_TOUCHED, D_TERMS, D_DERIVED,
    N_BLOCK_DIMENSIONS
};

enum block_pointer {
    /* the program */
    K_EVENT_AUTOMATON, K_COST, K_TOP_EVENT_AUTOMATA, K_EMPTY, K_DIRECT, K_PRODUCTION_EVENTS,
    K_PREMISE, K_SLOT, K_FOLLOWING, K_SUBSET_AUTOMATON, K_START, K_STATE_KEY, K_TABLE,
    /* the rows' raw arrays, (rows, runs, ...): a block of snapshots, or the live learning
     * arrays and the arrays of the task run just made (one row) */
    K_BP, K_BR, K_BN, K_BU, K_TP, K_TR, K_TU, K_TASKS, K_BELIEVED, K_SPENT, K_APPLIED, K_TRUE,
    K_COMMAND,
    /* what the table kernel updated in that task run (D_TOUCHED > 0): the algorithm applied at
     * each position (-1: not executed), (runs, L), and the subset automata of the derivation,
     * (runs, D_TOUCHED) */
    K_TOUCHED_APPLIED, K_TOUCHED_AUTOMATA,
    /* what changed: each (row, run, automaton)'s offset in the compact values (-1: its row is
     * the previous task run's), (rows, runs, A_bottom) and (rows, runs, A_top), and of a changed
     * bottom automaton each algorithm's (-1: its R is the previous task run's), (rows, runs,
     * A_bottom * K_bottom); the compact values (p of a bottom automaton's algorithms, R and
     * 1 - R of those whose R changed; p of a top one's productions), then their log2
     * (theory/logarithm.py) */
    K_CHANGED_BOTTOM, K_CHANGED_TOP, K_CHANGED_ALGORITHMS, K_COMPACT,
    /* kept from task run to task run, (runs, ...): what follows from the p and R of the
     * automata: R(e|x), C(e|x), H(e|x), each top action's p log2 p and each algorithm's binary
     * entropy of R (Def. 5.3.11) */
    K_EVENT_R, K_EVENT_C, K_EVENT_H, K_TOP_PLOGP, K_BINARY_H,
    /* ... each run's quantized values of the automata's own series and their totals over the
     * runs (see LOCAL below) */
    K_LAST_Q, K_TOTALS,
    /* ... each run's production R and C ((5.3)/(5.5), kept with the top automata's own
     * series), (runs, ...) */
    K_PRODUCTION_R, K_PRODUCTION_C,
    /* out: R(c|x) of the command each run issued, (rows, runs), when D_TERMS */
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

/* what hlsa_block_series returns */
enum block_outcome {
    DONE,
    NO_MEMORY, /* for its scratch */
    NOT_DERIVED, /* R, C or J asked for without D_DERIVED: they are not computed (top_at) */
    N_BLOCK_OUTCOMES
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

/* entropy.plogp of p given log2(p) (theory/logarithm.py) */
/* The product of r over a padded row of event indices (-1: padding, factor 1; the first factor
 * taken as it is, as numpy's ordered product starts), with the row's values of `of` gathered into
 * `terms` (0 at padding) and whether any index is real. */
static inline double padded_product(const int64_t *events, int64_t n, const double *r,
                                    const double *of, double *terms, int *nonempty)
{
    double product = 1.0;
    for (int64_t c = 0; c < n; c++) {
        const int64_t e = events[c];
        const double factor = e >= 0 ? r[e] : 1.0;
        product = c == 0 ? factor : product * factor;
        terms[c] = e >= 0 ? of[e] : 0.0;
        *nonempty |= e >= 0;
    }
    return product;
}

static inline double plogp(double p, double log2p)
{
    return p > 0.0 ? log2p * p : 0.0;
}

/* derivation steps between two checks of settled (entropy._SETTLE_EVERY; any later stop is as
 * exact) */
#define SETTLE_EVERY 8

/* np.spacing: the distance from x to the next double away from zero (negative below zero; NaN
 * at infinities and NaN) */
static inline double spacing(double x)
{
    return x >= 0.0 ? nextafter(x, INFINITY) - x : nextafter(x, -INFINITY) - x;
}

/* entropy._Settled for one run's commands: whether the rest of the derivation can no longer
 * change any of derivation_terms' sums (every term is non-negative; a step adds at most the
 * largest total mass times the sum of a term over all productions, per_step; the total mass
 * grows by at most `growth` a step; when twice that bound over the `remaining` steps is below
 * half the spacing of the doubles at every sum, each further addition rounds to the sum itself,
 * so stopping gives the full loop's bits) */
static int settled(const double *mass, const double *succeed, int64_t nc, int64_t nn,
                   double growth, int64_t remaining, const double *per_step, const double *eq,
                   const double *mean, const double *rel)
{
    const double rise = pow(growth, (double)remaining);
    for (int64_t c = 0; c < nc; c++) {
        double m = 0.0, s = 0.0;
        for (int64_t nt = 0; nt < nn; nt++) {
            m += mass[c * nn + nt];
            s += succeed[c * nn + nt];
        }
        const double scale = 2.0 * (m > s ? m : s) * rise;
        const double totals[3] = {eq[c], mean[c], rel[c]};
        for (int i = 0; i < 3; i++) {
            if (!(scale * per_step[i] < 0.5 * spacing(totals[i]))) {
                return 0;
            }
        }
    }
    return 1;
}

/* a sum over the productions (np.sum or in order) */
typedef double (*summation)(const double *, int64_t);

/* the sum `over` of n terms (np_sum or sequential_sum), called directly: the same sum without
 * the call through the pointer (both inline their sums below 8 terms, in order from +0.0) */
static inline double sum_by(summation over, const double *a, int64_t n)
{
    return over == sequential_sum ? sequential_sum(a, n) : np_sum(a, n);
}

/* The sum `over` of P terms of which only the n at the productions `active` (increasing) may be
 * other than zero, given in order in `terms`: in order, the zeros left out, when the sum is in
 * order (sequential_sum, np_sum below 8 terms: from +0.0, a sum that is never -0.0, so adding a
 * zero leaves it as it is); else numpy's pairwise sum of the P terms with +0.0 at the others
 * (a zero's sign changes no sum that is not zero, and np_sum's result starts from +0.0). */
static inline double active_sum(const double *terms, const int64_t *active, int64_t n, int64_t P,
                                summation over, double *full)
{
    if (over == sequential_sum || P < 8) {
        return sum_by(over, terms, n);
    }
    for (int64_t q = 0; q < P; q++) {
        full[q] = 0.0;
    }
    for (int64_t i = 0; i < n; i++) {
        full[active[i]] = terms[i];
    }
    return over(full, P);
}

/* One step of derivation_terms for every command (entropy.derivation_terms: the terms of the
 * productions from the mass at their premises, added to the three sums, then the mass passed on
 * to the following nonterminals).  With every production's p, R, H and choice term `finite`
 * (the caller's check), over the productions whose premise holds mass or success only: the
 * others' terms are exact zeros, which change no sum (active_sum) and no mass (+0.0 plus a zero
 * is +0.0); else over every production.  f, g and terms are scratch of P values, full of P
 * (active_sum's).  Returns whether any mass or success is left. */
static int active_step(double *mass, double *succeed, const double *p_r, const double *r_r,
                       const double *h_r, const double *choice, const int64_t *premise,
                       const int64_t *following, int64_t NC, int64_t NN, int64_t P, int finite,
                       summation over_choice, summation over_flow, summation over_good,
                       double *eq, double *mean, double *rel, double *f, double *g,
                       double *terms, double *full)
{
    int64_t active[P > 0 ? P : 1];
    int any = 0;
    for (int64_t c = 0; c < NC; c++) {
        double *m = mass + c * NN, *s = succeed + c * NN;
        int64_t n = 0;
        for (int64_t q = 0; q < P; q++) {
            if (!finite || m[premise[q]] != 0.0 || s[premise[q]] != 0.0) {
                active[n++] = q;
            }
        }
        for (int64_t i = 0; i < n; i++) {
            const int64_t q = active[i];
            f[i] = m[premise[q]] * p_r[q];
            g[i] = s[premise[q]] * p_r[q] * r_r[q];
            terms[i] = m[premise[q]] * choice[q];
        }
        eq[c] = eq[c] + active_sum(terms, active, n, P, over_choice, full);
        for (int64_t i = 0; i < n; i++) {
            terms[i] = f[i] * h_r[active[i]];
        }
        mean[c] = mean[c] + active_sum(terms, active, n, P, over_flow, full);
        for (int64_t i = 0; i < n; i++) {
            terms[i] = following[active[i]] < 0 ? g[i] : 0.0;
        }
        rel[c] = rel[c] + active_sum(terms, active, n, P, over_good, full);
        for (int64_t nt = 0; nt < NN; nt++) {
            m[nt] = 0.0;
            s[nt] = 0.0;
        }
        for (int64_t i = 0; i < n; i++) {
            const int64_t next = following[active[i]];
            if (next >= 0) {
                m[next] += f[i];
                s[next] += g[i];
            }
        }
        for (int64_t nt = 0; nt < NN; nt++) {
            any |= m[nt] != 0.0 || s[nt] != 0.0;
        }
    }
    return any;
}

/* entropy._Settled's bound for one run: the terms' sums over all productions into per_step,
 * and the largest mass a nonterminal passes on (with a margin for rounding), returned; none of
 * them changes during the derivation, so they are computed when first needed */
static double settle_bound(const double *p_r, const double *r_r, const double *h_r,
                           const double *choice, const int64_t *premise,
                           const int64_t *following, int64_t NN, int64_t P, double *goes_on,
                           double *per_step)
{
    for (int64_t nt = 0; nt < NN; nt++) {
        goes_on[nt] = 0.0;
    }
    for (int64_t q = 0; q < P; q++) {
        per_step[0] += choice[q];
        per_step[1] += p_r[q] * h_r[q];
        per_step[2] += following[q] < 0 ? p_r[q] * r_r[q] : 0.0;
        goes_on[premise[q]] += following[q] < 0 ? 0.0 : p_r[q];
    }
    double growth = 0.0;
    for (int64_t nt = 0; nt < NN; nt++) {
        growth = goes_on[nt] > growth ? goes_on[nt] : growth;
    }
    growth *= 1.0 + 1e-12;
    return growth > 1.0 ? growth : 1.0;
}

/* The values v (width) of one series of run r at row b: summed (quantized or counted) and/or
 * written out. */
static inline void emit(int64_t *const *sums, double *const *values, int which, int counted,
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

/* emit of a count that is 1 at `hot` and 0 at the other width - 1 places (an occupancy): the
 * same sums and values */
static inline void emit_hot(int64_t *const *sums, double *const *values, int which, int64_t b,
                            int64_t r, int64_t runs, int64_t hot, int64_t width)
{
    if (sums[which] != 0) {
        sums[which][b * width + hot] += 1;
    }
    double *value = values[which];
    if (value != 0) {
        value += (b * runs + r) * width;
        for (int64_t j = 0; j < width; j++) {
            value[j] = j == hot ? 1.0 : 0.0;
        }
    }
}

/* The series of each bottom automaton alone (p, R, J and n of its algorithms; R(e|x), C(e|x),
 * H(e|x) and its updates) change only when its row does: their totals over the runs are kept
 * (K_TOTALS) and moved by the change of a run's quantized values (K_LAST_Q), so that an
 * unchanged automaton costs nothing (integer sums: exact in any order).  A run's values are
 * laid out automaton by automaton, so that a changed automaton's are next to one another (a few
 * cache lines of the run's row): bottom automaton a's at a * (4 K_bottom + 4), its algorithms'
 * p, R, J, n (K_bottom each) and then its R(e|x), C(e|x), H(e|x) and updates (LOCAL_*: see
 * local_at). */
enum local { LOCAL_P, LOCAL_R, LOCAL_J, LOCAL_N, LOCAL_RE, LOCAL_CE, LOCAL_HE, LOCAL_U };

static const int local_series[] = {
    ALGORITHM_PROBABILITY, ALGORITHM_RELIABILITY, ALGORITHM_COST_FUNCTION,
    ALGORITHM_OBSERVATIONS, EVENT_RELIABILITY, EVENT_COST, EVENT_ENTROPY, EVENT_UPDATES,
};

/* where series `which` (enum local) of bottom automaton a starts among a run's local values */
static inline int64_t local_at(int which, int64_t a, int64_t kb)
{
    return a * (4 * kb + 4) + (which < LOCAL_RE ? which * kb : 4 * kb + which - LOCAL_RE);
}

/* The series of each top automaton alone (p of its productions, their R (5.3) and C (5.5), J
 * (5.23), and its updates) change only when its row (p, R^, updates) or the row of a bottom
 * automaton its productions' events read does: kept and moved in the same way, after the bottom
 * automata's values, automaton by automaton: top automaton a's p, R, C, J of its productions
 * (K_top each) and its updates (TOP_*: see top_at). */
enum top_local { TOP_P, TOP_R, TOP_C, TOP_J, TOP_U };

static const int top_series[] = {
    PRODUCTION_PROBABILITY, PRODUCTION_RELIABILITY, PRODUCTION_COST, PRODUCTION_COST_FUNCTION,
    SUBSET_UPDATES,
};

/* where top series `which` (enum top_local) of top automaton a starts among a run's local
 * values, after the bottom automata's `bottom` values; without the productions' R, C, J
 * (`derived` 0, the sparse layout of the subset automata), p and the updates only: -1 for R,
 * C or J, which are not kept (the series refuses to be asked for them: NOT_DERIVED) */
static inline int64_t top_at(int which, int64_t a, int64_t kt, int64_t bottom, int derived)
{
    if (!derived) {
        if (which != TOP_P && which != TOP_U) {
            return -1;
        }
        return bottom + a * (kt + 1) + (which == TOP_U ? kt : 0);
    }
    return bottom + a * (4 * kt + 1) + which * kt;
}

/* how many runs ahead of the one computed its values are asked of the memory */
#define PREFETCH_AHEAD 2

/* ask the memory for the `bytes` at p (no effect on any value) */
static inline void prefetch_bytes(const void *p, int64_t bytes)
{
    const char *c = p;
    for (int64_t off = 0; off < bytes; off += 64) {
        __builtin_prefetch(c + off);
    }
    if (bytes > 0) {
        __builtin_prefetch(c + bytes - 1);
    }
}

/* move the totals by run `last`'s change to the values v (n of them) at offset `at` */
static inline void local_move(int64_t *totals, int64_t *last, int64_t at, const double *v,
                              int64_t n, int counted)
{
    for (int64_t j = 0; j < n; j++) {
        int64_t q = counted ? (int64_t)v[j] : quantized(v[j] * SCALE);
        totals[at + j] += q - last[at + j];
        last[at + j] = q;
    }
}

/* a value whose logarithm is taken, as placed in the compact values: the logarithm of a value
 * that is not > 0 is never read (plogp is 0 there, whatever the logarithm), so 1 stands for it,
 * which keeps the log2 off its path for zeros and raises no floating-point warning */
static inline double loggable(double v)
{
    return v > 0.0 ? v : 1.0;
}

/* the compact values of one algorithm of a bottom automaton whose R changed (R, 1 - R) at
 * `count`, its offset recorded; returns the next free offset */
static inline int64_t compact_algorithm(double *compact, int64_t count, int64_t *changed,
                                        double r)
{
    *changed = count;
    compact[count] = loggable(r);
    compact[count + 1] = loggable(1.0 - r);
    return count + 2;
}

/* the compact values of a bottom automaton of one run (p of its algorithms) at `count`, its
 * offset recorded, and with `every` R and 1 - R of every algorithm (else none yet: the
 * algorithms' offsets are -1); returns the next free offset */
static inline int64_t compact_bottom(double *compact, int64_t count, int64_t *changed,
                                     int64_t *algorithms, const double *bp, const double *br,
                                     int64_t KB, int every)
{
    *changed = count;
    for (int64_t i = 0; i < KB; i++) {
        compact[count + i] = loggable(bp[i]);
    }
    count += KB;
    for (int64_t i = 0; i < KB; i++) {
        algorithms[i] = -1;
        if (every) {
            count = compact_algorithm(compact, count, algorithms + i, br[i]);
        }
    }
    return count;
}

/* the compact values of top automaton a of one run (p of its productions) */
static inline int64_t compact_top(double *compact, int64_t count, int64_t *changed,
                                  const double *tp, int64_t KT)
{
    *changed = count;
    for (int64_t k = 0; k < KT; k++) {
        compact[count + k] = loggable(tp[k]);
    }
    return count + KT;
}

/* Mark the automata of each (row, run) whose row may have changed since the previous task run
 * and copy their values into K_COMPACT; returns how many values.  With D_TOUCHED > 0 the rows
 * are one task run the table kernel ran (D_ROWS 1), and the automata it updated are exactly the
 * event automata of the positions it executed (K_TOUCHED_APPLIED >= 0, the event's automaton in
 * the believed state) and the subset automata of the derivation (K_TOUCHED_AUTOMATA, D_TOUCHED
 * steps, -1 past the end): only those are marked, no row is compared (and, without the
 * productions' R, C, J, only the derivation's top entries are reset: the series read no other
 * top automaton's).  Otherwise (the first task
 * run, a task run of the numpy path, a block given whole) every automaton is marked: recomputed,
 * an unchanged automaton moves nothing. */
int64_t hlsa_block_changes(const int64_t *dim, void *const *ptr)
{
    const int64_t B = dim[D_ROWS], R = dim[D_RUNS], AB = dim[D_AB], KB = dim[D_KB];
    const int64_t AT = dim[D_AT], KT = dim[D_KT], L = dim[D_L], S = dim[D_S];
    const int64_t D = dim[D_TOUCHED];
    const double *bp_all = ptr[K_BP], *br_all = ptr[K_BR], *tp_all = ptr[K_TP];
    const int64_t *event_automaton = ptr[K_EVENT_AUTOMATON];
    const int64_t *tasks = ptr[K_TASKS], *believed = ptr[K_BELIEVED];
    const int64_t *applied = ptr[K_TOUCHED_APPLIED], *automata = ptr[K_TOUCHED_AUTOMATA];
    int64_t *changed_bottom = ptr[K_CHANGED_BOTTOM], *changed_top = ptr[K_CHANGED_TOP];
    int64_t *changed_algorithms = ptr[K_CHANGED_ALGORITHMS];
    double *compact = ptr[K_COMPACT];
    const int64_t wb = AB * KB, wt = AT * KT;
    int64_t count = 0;
    for (int64_t b = 0; b < B; b++) {
        for (int64_t r = 0; r < R; r++) {
            const int64_t at = b * R + r;
            const double *bp = bp_all + at * wb, *br = br_all + at * wb;
            const double *tp = tp_all + at * wt;
            int64_t *bottom = changed_bottom + at * AB, *top = changed_top + at * AT;
            int64_t *algorithms = changed_algorithms + at * wb;
            if (D <= 0) {
                for (int64_t a = 0; a < AB; a++) {
                    count = compact_bottom(compact, count, bottom + a, algorithms + a * KB,
                                           bp + a * KB, br + a * KB, KB, 1);
                }
                for (int64_t a = 0; a < AT; a++) {
                    count = compact_top(compact, count, top + a, tp + a * KT, KT);
                }
                continue;
            }
            for (int64_t a = 0; a < AB; a++) {
                bottom[a] = -1;
            }
            if (dim[D_DERIVED]) { /* every top automaton is read by the series */
                for (int64_t a = 0; a < AT; a++) {
                    top[a] = -1;
                }
            } else { /* only the derivation's (hlsa_block_series) */
                for (int64_t d = 0; d < D; d++) {
                    const int64_t a = automata[at * D + d];
                    if (a >= 0) {
                        top[a] = -1;
                    }
                }
            }
            const int64_t x = believed[at];
            for (int64_t l = 0; l < L; l++) {
                if (applied[at * L + l] < 0) {
                    continue; /* not executed (padding, or after an abort) */
                }
                const int64_t a = event_automaton[tasks[at * L + l] * S + x];
                const int64_t alg = a * KB + applied[at * L + l];
                if (bottom[a] < 0) {
                    count = compact_bottom(compact, count, bottom + a, algorithms + a * KB,
                                           bp + a * KB, br + a * KB, KB, 0);
                }
                if (algorithms[alg] < 0) { /* its R changed (observe): the others' did not */
                    count = compact_algorithm(compact, count, algorithms + alg, br[alg]);
                }
            }
            for (int64_t d = 0; d < D; d++) {
                const int64_t a = automata[at * D + d];
                if (a >= 0 && top[a] < 0) {
                    count = compact_top(compact, count, top + a, tp + a * KT, KT);
                }
            }
        }
    }
    return count;
}


int hlsa_block_series(const int64_t *dim, void *const *ptr, int64_t *const *sums,
                      double *const *values)
{
    const int64_t B = dim[D_ROWS], R = dim[D_RUNS], AB = dim[D_AB], KB = dim[D_KB];
    const int64_t AT = dim[D_AT], KT = dim[D_KT], LP = dim[D_LP], L = dim[D_L], E = dim[D_E];
    const int64_t S = dim[D_S], NC = dim[D_NC], NN = dim[D_NN], P = dim[D_P];
    const int64_t steps = dim[D_STEPS], keys = dim[D_KEYS];
    const int regret = (int)dim[D_REGRET], all_direct = (int)dim[D_ALL_DIRECT];
    const int terms = (int)dim[D_TERMS];
    /* the sums numpy makes in order (its arrays' layout: statistics._sequential): derivation_terms'
     * three over the productions, each production's events' entropies, its events' costs */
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
    const int64_t *changed_bottom = ptr[K_CHANGED_BOTTOM], *changed_top = ptr[K_CHANGED_TOP];
    const int64_t *changed_algorithms = ptr[K_CHANGED_ALGORITHMS];
    const double *logs = ptr[K_COMPACT];
    double *event_r = ptr[K_EVENT_R], *event_c = ptr[K_EVENT_C], *event_h = ptr[K_EVENT_H];
    double *top_plogp = ptr[K_TOP_PLOGP], *binary_h = ptr[K_BINARY_H];
    int64_t *last_q = ptr[K_LAST_Q], *totals = ptr[K_TOTALS];
    const int64_t wl_bottom = local_at(LOCAL_P, AB, KB); /* after the last automaton's */
    /* whether the productions' R, C and J (5.3)/(5.5)/(5.23) are computed: not in the sparse
     * layout of the subset automata (hgdl/runtime/subset_series.py), which derives them from
     * the event estimates when they are read; then a top automaton is recomputed only when its
     * own row changed */
    const int derived = (int)dim[D_DERIVED];
    const int64_t touched_depth = dim[D_TOUCHED];
    const int64_t *touched_automata = ptr[K_TOUCHED_AUTOMATA];
    const int64_t wl = top_at(TOP_P, AT, KT, wl_bottom, derived); /* local values per run */
    double *production_r = ptr[K_PRODUCTION_R], *production_c = ptr[K_PRODUCTION_C];
    double *issued_reliability = ptr[K_ISSUED_RELIABILITY];
    if (!derived) { /* R, C, J are not computed: their sums or values cannot be given */
        for (int s = TOP_R; s <= TOP_J; s++) {
            if (sums[top_series[s]] != 0 || values[top_series[s]] != 0) {
                return NOT_DERIVED;
            }
        }
    }

    const int64_t wb = AB * KB, wt = AT * KT;
    int64_t widest = wb > wt ? wb : wt;
    int64_t other[] = {E, NC * P, keys * NC, S, L, LP, P, KB};
    for (int i = 0; i < 8; i++) {
        widest = other[i] > widest ? other[i] : widest;
    }
    /* scratch: v, row, h_bel, r_bel, h_r, r_r, p_r, choice, eq, mean, rel, mass, succeed,
     * flow, good */
    int64_t need = 2 * widest + 2 * E + 4 * P + 3 * NC + 2 * NC * NN + 2 * P + NN;
    double *scratch = malloc(sizeof(double) * (size_t)(need > 0 ? need : 1));
    if (scratch == 0) {
        return NO_MEMORY;
    }
    double *v = scratch, *row = v + widest, *h_bel = row + widest, *r_bel = h_bel + E;
    double *h_r = r_bel + E;
    double *r_r = h_r + P, *p_r = r_r + P, *choice = p_r + P, *eq = choice + P, *mean = eq + NC;
    double *rel = mean + NC, *mass = rel + NC, *succeed = mass + NC * NN;
    double *flow = succeed + NC * NN, *good = flow + P, *goes_on = good + P;

    /* the automata's own series whose per-run values are asked for (enum local, top_local) */
    int bottom_values[8], top_values[5], n_bottom_values = 0, n_top_values = 0;
    for (int s = 0; s < 8; s++) {
        if (values[local_series[s]] != 0) {
            bottom_values[n_bottom_values++] = s;
        }
    }
    for (int s = 0; s < 5; s++) {
        if (values[top_series[s]] != 0) {
            top_values[n_top_values++] = s;
        }
    }

    for (int64_t b = 0; b < B; b++) {
        for (int64_t r = 0; r < R; r++) {
            const int64_t at = b * R + r;
            if (r + PREFETCH_AHEAD < R) {
                /* a run's values lie in a score of arrays over every run, which the hardware's
                 * own prefetching does not foresee: the memory is asked for them a few runs
                 * ahead (their rows of the learning, kept and changed arrays) */
                const int64_t n = at + PREFETCH_AHEAD, q = r + PREFETCH_AHEAD;
                const int64_t vb = 8 * wb, vt = 8 * wt;
                prefetch_bytes(bp_all + n * wb, vb);
                prefetch_bytes(br_all + n * wb, vb);
                prefetch_bytes(bn_all + n * wb, vb);
                prefetch_bytes(bu_all + n * AB, 8 * AB);
                prefetch_bytes(event_r + q * AB, 8 * AB);
                prefetch_bytes(event_c + q * AB, 8 * AB);
                prefetch_bytes(event_h + q * AB, 8 * AB);
                prefetch_bytes(binary_h + q * wb, vb);
                if (derived) { /* every top automaton's row is read */
                    prefetch_bytes(tp_all + n * wt, vt);
                    prefetch_bytes(tr_all + n * wt, vt);
                    prefetch_bytes(tu_all + n * AT, 8 * AT);
                    prefetch_bytes(top_plogp + q * wt, vt);
                    prefetch_bytes(production_r + q * wt, vt);
                    prefetch_bytes(production_c + q * wt, vt);
                    prefetch_bytes(last_q + q * wl, 8 * wl);
                    prefetch_bytes(changed_top + n * AT, 8 * AT);
                } else { /* the top automata's rows are read where they changed only */
                    prefetch_bytes(last_q + q * wl, 8 * wl_bottom);
                }
                prefetch_bytes(changed_bottom + n * AB, 8 * AB);
                prefetch_bytes(changed_algorithms + n * wb, vb);
            }
            const double *bp = bp_all + at * wb, *br = br_all + at * wb;
            const double *tp = tp_all + at * wt, *tr = tr_all + at * wt;
            double *r_e = event_r + r * AB, *c_e = event_c + r * AB, *h_e = event_h + r * AB;
            double *hb = binary_h + r * wb;
            double *tplogp = top_plogp + r * wt;
            const int64_t *task = tasks_all + at * L;
            const int64_t x = believed_all[at], truth = true_all[at], issued = command_all[at];

            /* the bottom stage: p, R, J (5.19); (5.1)/(5.2); H(e|x) of Def. 5.3.11; n and
             * the updates; each automaton's own, moved into the totals when its row changed */
            const double *bn = bn_all + at * wb, *bu = bu_all + at * AB;
            int64_t *last = last_q + r * wl;
            for (int64_t a = 0; a < AB; a++) {
                const int64_t o = a * KB, from = changed_bottom[at * AB + a];
                if (from < 0) {
                    continue; /* the previous task run's row: its estimates are kept */
                }
                const int64_t *algorithms = changed_algorithms + at * wb + o;
                local_move(totals, last, local_at(LOCAL_P, a, KB), bp + o, KB, 0);
                for (int64_t i = 0; i < KB; i++) {
                    if (algorithms[i] < 0) {
                        continue; /* its R and n are the previous task run's: so is J */
                    }
                    const double j_i = 1.0 - br[o + i] + cost[o + i];
                    local_move(totals, last, local_at(LOCAL_R, a, KB) + i, br + o + i, 1, 0);
                    local_move(totals, last, local_at(LOCAL_J, a, KB) + i, &j_i, 1, 0);
                    local_move(totals, last, local_at(LOCAL_N, a, KB) + i, bn + o + i, 1, 1);
                }
                local_move(totals, last, local_at(LOCAL_U, a, KB), bu + a, 1, 1);
                const double *lbp = logs + from;
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = bp[o + i] * br[o + i];
                }
                r_e[a] = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = bp[o + i] * cost[o + i];
                }
                c_e[a] = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    row[i] = plogp(bp[o + i], lbp[i]);
                }
                double choosing = np_sum(row, KB);
                for (int64_t i = 0; i < KB; i++) {
                    const int64_t r_at = algorithms[i];
                    if (r_at >= 0) { /* R changed: its binary entropy, else the kept one */
                        double q = 1.0 - br[o + i];
                        hb[o + i] = -(plogp(br[o + i], logs[r_at]) + plogp(q, logs[r_at + 1]));
                    }
                    row[i] = bp[o + i] * hb[o + i];
                }
                h_e[a] = -choosing + np_sum(row, KB);
                local_move(totals, last, local_at(LOCAL_RE, a, KB), r_e + a, 1, 0);
                local_move(totals, last, local_at(LOCAL_CE, a, KB), c_e + a, 1, 0);
                local_move(totals, last, local_at(LOCAL_HE, a, KB), h_e + a, 1, 0);
            }
            /* the per-run values asked for */
            for (int i_s = 0; i_s < n_bottom_values; i_s++) {
                const int s = bottom_values[i_s], which = local_series[s];
                int64_t width = s < LOCAL_RE ? wb : AB;
                double *out = values[which] + at * width;
                const double *from = s == LOCAL_P ? bp : s == LOCAL_R ? br : s == LOCAL_N ? bn
                                   : s == LOCAL_U ? bu : s == LOCAL_RE ? r_e
                                   : s == LOCAL_CE ? c_e : s == LOCAL_HE ? h_e : 0;
                if (from == 0) { /* J */
                    for (int64_t i = 0; i < width; i++) {
                        out[i] = 1.0 - br[i] + cost[i];
                    }
                    continue;
                }
                for (int64_t i = 0; i < width; i++) {
                    out[i] = from[i];
                }
            }

            /* the top stage: p; (5.3)/(5.5); J (5.23): each automaton's own series, moved into
             * the totals when its row (p, R^, updates) or a row of the bottom automata it reads
             * changed; p and the updates only in the first case (else they are the previous
             * task run's, whose quantized values move nothing) */
            const double *tu = tu_all + at * AT;
            /* (kept only where they are asked for: one value per run else, never read) */
            double *r_p = production_r + (derived ? r * wt : r);
            double *c_p = production_c + (derived ? r * wt : r);
            /* without R, C, J only the automata whose own row changed are recomputed: when the
             * table kernel says which (the derivation's, listed), those of the list (one listed
             * twice moves nothing the second time), else every automaton */
            const int listed = !derived && touched_depth > 0;
            const int64_t n_top = listed ? touched_depth : AT;
            for (int64_t i_a = 0; i_a < n_top; i_a++) {
                const int64_t a = listed ? touched_automata[at * touched_depth + i_a] : i_a;
                if (a < 0) {
                    continue; /* past the derivation's end */
                }
                const int64_t from = changed_top[at * AT + a], o = a * KT;
                /* (K_TOP_EVENT_AUTOMATA is given only with D_DERIVED) */
                const int64_t *reads = derived ? top_event_automata + o * LP : 0;
                int redo = from >= 0;
                for (int64_t c = 0; derived && !redo && c < KT * LP; c++) {
                    redo = reads[c] >= 0 && changed_bottom[at * AB + reads[c]] >= 0;
                }
                if (!redo) {
                    continue; /* the previous task run's values */
                }
                if (from >= 0) {
                    for (int64_t k = 0; k < KT; k++) {
                        tplogp[o + k] = plogp(tp[o + k], logs[from + k]);
                    }
                    local_move(totals, last, top_at(TOP_P, a, KT, wl_bottom, derived), tp + o,
                               KT, 0);
                    local_move(totals, last, top_at(TOP_U, a, KT, wl_bottom, derived), tu + a,
                               1, 1);
                }
                if (!derived) {
                    continue;
                }
                for (int64_t k = 0; k < KT; k++) {
                    double terms[LP > 0 ? LP : 1];
                    int nonempty = 0;
                    const double product = padded_product(reads + k * LP, LP, r_e, c_e, terms,
                                                          &nonempty);
                    double reliability = nonempty ? product : empty[a];
                    if (all_direct || direct[a]) {
                        reliability = tr[o + k];
                    }
                    r_p[o + k] = reliability;
                    c_p[o + k] = sum_by(over_production_cost, terms, LP);
                    row[k] = 1.0 - reliability + c_p[o + k];
                }
                local_move(totals, last, top_at(TOP_R, a, KT, wl_bottom, derived), r_p + o, KT, 0);
                local_move(totals, last, top_at(TOP_C, a, KT, wl_bottom, derived), c_p + o, KT, 0);
                local_move(totals, last, top_at(TOP_J, a, KT, wl_bottom, derived), row, KT, 0);
            }
            for (int i_s = 0; i_s < n_top_values; i_s++) { /* the per-run values asked for */
                const int s = top_values[i_s], which = top_series[s];
                int64_t width = s < TOP_U ? wt : AT;
                double *out = values[which] + at * width;
                if (s == TOP_J) {
                    for (int64_t i = 0; i < width; i++) {
                        out[i] = 1.0 - r_p[i] + c_p[i];
                    }
                    continue;
                }
                const double *from = s == TOP_P ? tp : s == TOP_R ? r_p : s == TOP_C ? c_p : tu;
                for (int64_t i = 0; i < width; i++) {
                    out[i] = from[i];
                }
            }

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

            /* entropies in the believed state and the command terms, when asked for */
            if (terms) {
                /* entropies in the believed state (entropies.entropy_measures) */
                for (int64_t e = 0; e < E; e++) {
                    int64_t a = event_automaton[e * S + x];
                    h_bel[e] = h_e[a];
                    r_bel[e] = r_e[a];
                }
                emit(sums, values, EVENT_ENTROPY_BELIEVED, 0, b, r, R, h_bel, E);
                for (int64_t q = 0; q < P; q++) {
                    int nonempty = 0;
                    r_r[q] = padded_product(production_events + q * LP, LP, r_bel, h_bel, row,
                                            &nonempty);
                    h_r[q] = sum_by(over_production_entropy, row, LP);
                    int64_t a = subset_automaton[premise[q] * S + x];
                    int64_t where = a * KT + slot[q];
                    p_r[q] = a >= 0 ? tp[where] : 0.0;
                    choice[q] = -(a >= 0 ? tplogp[where] : 0.0);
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
                /* entropy._Settled's bound (settle_bound), computed at the first check */
                double per_step[3] = {0.0, 0.0, 0.0}, growth = 1.0;
                int bounded = 0;
                /* a production whose premise has no mass (nor success) adds exact zeros to
                 * every sum when the terms are finite: then skipped (active_step) */
                double probe = 0.0; /* x - x: 0 when x is finite, NaN at an infinity or NaN */
                for (int64_t q = 0; q < P; q++) {
                    probe += (p_r[q] - p_r[q]) + (r_r[q] - r_r[q]) + (h_r[q] - h_r[q])
                             + (choice[q] - choice[q]);
                }
                const int finite = probe == 0.0;
                for (int64_t step = 0; step < steps; step++) {
                    const int any = active_step(mass, succeed, p_r, r_r, h_r, choice, premise,
                                                following, NC, NN, P, finite, over_choice,
                                                over_flow, over_good, eq, mean, rel, flow, good,
                                                v, row);
                    if (!any) {
                        break; /* every further step adds exact zeros */
                    }
                    if (step % SETTLE_EVERY == SETTLE_EVERY - 1 && step + 1 < steps) {
                        if (!bounded) {
                            growth = settle_bound(p_r, r_r, h_r, choice, premise, following, NN, P,
                                                  goes_on, per_step);
                            bounded = 1;
                        }
                        if (settled(mass, succeed, NC, NN, growth, steps - step - 1, per_step, eq,
                                    mean, rel)) {
                            break; /* every further step adds less than half an ulp to every sum */
                        }
                    }
                }
                emit(sums, values, COMMAND_TASK_EQUIVOCATION, 0, b, r, R, eq, NC);
                emit(sums, values, COMMAND_MEAN_TASK_ENTROPY, 0, b, r, R, mean, NC);
                emit(sums, values, COMMAND_RELIABILITY, 0, b, r, R, rel, NC);
                issued_reliability[at] = rel[issued];
            }
            if (keys > 0) {
                emit_hot(sums, values, STATE_COMMAND_OCCUPANCY, b, r, R,
                         state_key[truth] * NC + issued, keys * NC);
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
                emit_hot(sums, values, TRUE_STATE_OCCUPANCY, b, r, R, truth, S);
            }
        }
        /* the bottom automata's own series: their totals after this task run of every run */
        for (int s = 0; s < 8; s++) {
            int64_t *sum = sums[local_series[s]];
            if (sum == 0) {
                continue;
            }
            const int64_t per = s < LOCAL_RE ? KB : 1; /* values of one automaton */
            for (int64_t a = 0; a < AB; a++) {
                const int64_t *from = totals + local_at(s, a, KB);
                for (int64_t j = 0; j < per; j++) {
                    sum[(b * AB + a) * per + j] = from[j];
                }
            }
        }
        for (int s = 0; s < 5; s++) { /* and the top automata's */
            int64_t *sum = sums[top_series[s]];
            if (sum == 0) {
                continue;
            }
            const int64_t per = s < TOP_U ? KT : 1;
            for (int64_t a = 0; a < AT; a++) {
                const int64_t *from = totals + top_at(s, a, KT, wl_bottom, derived);
                for (int64_t j = 0; j < per; j++) {
                    sum[(b * AT + a) * per + j] = from[j];
                }
            }
        }
    }
    free(scratch);
    return DONE;
}
