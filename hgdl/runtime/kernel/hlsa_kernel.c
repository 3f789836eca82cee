/* One task run of the execution algorithm (thesis 5.7) for every run of a lockstep group, for
 * table-driven machines whose two stages learn by the thesis's scheme.
 *
 * The same arithmetic as the numpy path (hgdl/runtime/lockstep.py, hlsa.py, schemes/thesis.py,
 * theory/estimators.py), operation for operation, so that results are bit-identical:
 *   step 4   random leftmost derivation, choice by inverse CDF (choose_by_cdf);
 *   step 5   choice by inverse CDF, table outcome u < R(a|x), reliability (6.10)/(7.2) with Fu's
 *            running mean (6.2.1), J of (5.19), delta of (5.22), p by (5.20) with gain 1/(k+1)
 *            and forgetting; abort on failure; cost spent;
 *   steps 6-7 direct observation of task success, production estimates (5.1)-(5.5), J of
 *            (5.23), delta of (5.26), p by (5.24).
 * Sums of numpy's np.sum are computed with numpy's pairwise summation (pairwise_sum below);
 * cumulative sums and products are sequential, as numpy's are.  Build with -ffp-contract=off.
 *
 * Arrays are C-contiguous; int64 for indices, double for reals, one byte for booleans.  The
 * learning state arrays are updated in place.  See hgdl/runtime/kernel/__init__.py for the
 * order of the dimensions and pointers.
 */
#include <stdint.h>
#include <math.h>

enum dimension {
    N_RUNS, N_STATES, POSITIONS, DERIVATION, PRODUCTION_WIDTH, BOTTOM_SIZE, BOTTOM_WIDTH,
    TOP_SIZE, TOP_WIDTH, UNIFORMS, CHOICE_AT, OUTCOME_AT, BOTTOM_ACCELERATES, TOP_ACCELERATES,
    CODE_BASE, /* the task codes' base (TaskCodes.encode's arithmetic numbering), 0: none */
    N_DIMENSIONS
};

enum pointer {
    /* the grammar and the tables */
    SUBSET_AUTOMATON, SUBSET_PRODUCTIONS, PRODUCTION_NEXT, PRODUCTION_EVENTS, START,
    EVENT_AUTOMATON, SINGLE_EVENT, ABORT, TABLE,
    /* the bottom stage's constants */
    B_ACTIONS, B_MASK, B_COST, B_INITIAL, B_PRIOR, B_CONFIDENCE, B_FORGET_R, B_FORGET_P,
    B_ACCELERATION,
    /* the top stage's constants */
    T_ACTIONS, T_MASK, T_INITIAL, T_PRIOR, T_CONFIDENCE, T_FORGET_R, T_FORGET_P, T_ACCELERATION,
    T_SUBSET, T_FIRST, T_EMPTY, T_DIRECT,
    /* the learning state, updated in place */
    B_P, B_RELIABILITY, B_MEAN, B_OBSERVATIONS, B_UPDATES,
    T_P, T_RELIABILITY, T_MEAN, T_OBSERVATIONS, T_UPDATES,
    /* this task run */
    U, ISSUED, BELIEVED, TRUE_STATE,
    TASKS, LENGTHS, AUTOMATA, SLOTS, APPLIED, MET, SPENT, EXECUTIONS, SCRATCH, T_READS, CODES,
    N_POINTERS
};

#include "hlsa_steps.h"

/* numpy's bit generator interface (numpy/random/bitgen.h) */
typedef struct {
    void *state;
    uint64_t (*next_uint64)(void *st);
    uint32_t (*next_uint32)(void *st);
    double (*next_double)(void *st);
    uint64_t (*next_raw)(void *st);
} bitgen_t;

/* The uniforms of a block of task runs: run r's rows (rows of size doubles) from its own bit
 * generator generators[r], what numpy's Generator.random(out=...) draws into them
 * (random_standard_uniform_fill: next_double, one after the other); row i of run r at
 * out + r * run_stride + i * row_stride. */
void hlsa_uniforms(int64_t n, int64_t rows, int64_t size, int64_t run_stride,
                   int64_t row_stride, bitgen_t *const *generators, double *out)
{
    for (int64_t r = 0; r < n; r++) {
        bitgen_t *g = generators[r];
        for (int64_t i = 0; i < rows; i++) {
            double *row = out + r * run_stride + i * row_stride;
            for (int64_t j = 0; j < size; j++) {
                row[j] = g->next_double(g->state);
            }
        }
    }
}

/* numpy's PCG64 (numpy/random/src/pcg64/pcg64.h: M. E. O'Neill's 128-bit LCG, multiplier
 * PCG_DEFAULT_MULTIPLIER_128, with the XSL-RR output), with numpy's bits, for the choice streams
 * while no numpy Generator of them exists (hgdl/runtime/streams.py: ChoiceStreams).  A run's
 * state is four uint64: the LCG's state (high, low), then its increment (high, low).  Only
 * where the compiler has a 128-bit integer (not 32-bit gcc or clang): elsewhere the library
 * has no hlsa_pcg64_* and the kernel draws through numpy's generators (hlsa_uniforms). */
#ifdef __SIZEOF_INT128__
typedef __uint128_t pcg128_t;
#define PCG64_MULTIPLIER (((pcg128_t)0x2360ED051FC65DA4ULL << 64) | 0x4385DF649FCCF645ULL)

static inline pcg128_t pcg64_load(const uint64_t *words)
{
    return ((pcg128_t)words[0] << 64) | words[1];
}

static inline void pcg64_store(uint64_t *words, pcg128_t value)
{
    words[0] = (uint64_t)(value >> 64);
    words[1] = (uint64_t)value;
}

/* The states numpy's PCG64(seed_sequence) starts from, for n runs: words (n, 4) are each run's
 * seed_sequence.generate_state(4, uint64); pcg64_set_seed(seed = w0 << 64 | w1,
 * inc = w2 << 64 | w3): state 0, increment 2 inc + 1, one step, state += seed, one step. */
void hlsa_pcg64_seed(int64_t n, const uint64_t *words, uint64_t *states)
{
    for (int64_t r = 0; r < n; r++) {
        const pcg128_t seed = pcg64_load(words + 4 * r);
        const pcg128_t inc = (pcg64_load(words + 4 * r + 2) << 1) | 1u;
        pcg128_t state = inc;  /* 0 * multiplier + inc */
        state += seed;
        state = state * PCG64_MULTIPLIER + inc;
        pcg64_store(states + 4 * r, state);
        pcg64_store(states + 4 * r + 2, inc);
    }
}

/* hlsa_uniforms from the runs' PCG64 states (hlsa_pcg64_seed), advanced in place: numpy's
 * next_double of PCG64, (next64 >> 11) * 2^-53, where next64 steps the LCG and returns
 * rotr64(high ^ low, state >> 122) of the new state. */
void hlsa_pcg64_uniforms(int64_t n, int64_t rows, int64_t size, int64_t run_stride,
                         int64_t row_stride, uint64_t *states, double *out)
{
    for (int64_t r = 0; r < n; r++) {
        pcg128_t state = pcg64_load(states + 4 * r);
        const pcg128_t inc = pcg64_load(states + 4 * r + 2);
        for (int64_t i = 0; i < rows; i++) {
            double *row = out + r * run_stride + i * row_stride;
            for (int64_t j = 0; j < size; j++) {
                state = state * PCG64_MULTIPLIER + inc;
                const uint64_t folded = (uint64_t)(state >> 64) ^ (uint64_t)state;
                const unsigned rotation = (unsigned)(state >> 122);
                const uint64_t next = (folded >> rotation) | (folded << ((-rotation) & 63u));
                row[j] = (double)(next >> 11) * (1.0 / 9007199254740992.0);
            }
        }
        pcg64_store(states + 4 * r, state);
    }
}
#endif /* __SIZEOF_INT128__ */

int hlsa_task_run(const int64_t *dim, void *const *ptr)
{
    const int64_t n = dim[N_RUNS], S = dim[N_STATES], L = dim[POSITIONS], D = dim[DERIVATION];
    const int64_t LP = dim[PRODUCTION_WIDTH], AB = dim[BOTTOM_SIZE], KB = dim[BOTTOM_WIDTH];
    const int64_t AT = dim[TOP_SIZE], KT = dim[TOP_WIDTH], US = dim[UNIFORMS];
    const int64_t choice_at = dim[CHOICE_AT], outcome_at = dim[OUTCOME_AT];
    const int b_means = (int)dim[BOTTOM_ACCELERATES], t_means = (int)dim[TOP_ACCELERATES];
    const int64_t code_base = dim[CODE_BASE];

    const int64_t *subset_automaton = ptr[SUBSET_AUTOMATON];
    const int64_t *subset_productions = ptr[SUBSET_PRODUCTIONS];
    const int64_t *production_next = ptr[PRODUCTION_NEXT];
    const int64_t *production_events = ptr[PRODUCTION_EVENTS];
    const int64_t *start = ptr[START];
    const int64_t *event_automaton = ptr[EVENT_AUTOMATON];
    const uint8_t *single_event = ptr[SINGLE_EVENT];
    const uint8_t *abort_event = ptr[ABORT];
    const double *table = ptr[TABLE]; /* R(a|x) of each bottom automaton x algorithm slot */

    const int64_t *b_actions = ptr[B_ACTIONS];
    const uint8_t *b_mask = ptr[B_MASK];
    const double *b_cost = ptr[B_COST], *b_initial = ptr[B_INITIAL], *b_prior = ptr[B_PRIOR];
    const double *b_confidence = ptr[B_CONFIDENCE];
    const double *b_forget_r = ptr[B_FORGET_R], *b_forget_p = ptr[B_FORGET_P];
    const uint8_t *b_acceleration = ptr[B_ACCELERATION];

    const int64_t *t_actions = ptr[T_ACTIONS];
    const uint8_t *t_mask = ptr[T_MASK];
    const double *t_initial = ptr[T_INITIAL], *t_prior = ptr[T_PRIOR];
    const double *t_confidence = ptr[T_CONFIDENCE];
    const double *t_forget_r = ptr[T_FORGET_R], *t_forget_p = ptr[T_FORGET_P];
    const uint8_t *t_acceleration = ptr[T_ACCELERATION];
    /* each top automaton's subset and first full state: its productions' event automata are
     * their events' in that state (made into T_READS for the automaton updated, KT x LP) */
    const int64_t *t_subset = ptr[T_SUBSET], *t_first = ptr[T_FIRST];
    int64_t *t_reads = ptr[T_READS];
    const double *t_empty = ptr[T_EMPTY];
    const uint8_t *t_direct = ptr[T_DIRECT];

    double *b_p = ptr[B_P], *b_rel = ptr[B_RELIABILITY], *b_mean = ptr[B_MEAN];
    double *b_obs = ptr[B_OBSERVATIONS], *b_upd = ptr[B_UPDATES];
    double *t_p = ptr[T_P], *t_rel = ptr[T_RELIABILITY], *t_mean = ptr[T_MEAN];
    double *t_obs = ptr[T_OBSERVATIONS], *t_upd = ptr[T_UPDATES];

    const double *u_all = ptr[U];
    const int64_t *issued = ptr[ISSUED], *believed = ptr[BELIEVED], *true_state = ptr[TRUE_STATE];
    int64_t *tasks = ptr[TASKS], *lengths = ptr[LENGTHS], *automata = ptr[AUTOMATA];
    int64_t *slots = ptr[SLOTS], *applied = ptr[APPLIED], *executions = ptr[EXECUTIONS];
    uint8_t *met = ptr[MET];
    int64_t *codes = ptr[CODES];
    double *spent = ptr[SPENT];
    /* scratch: KB + 2 LP + KT doubles */
    double *scratch = ptr[SCRATCH];
    double *row = scratch, *r_ev = scratch + KB, *c_ev = scratch + KB + LP;
    double *j = scratch + KB + 2 * LP;

    /* step 4: the derivation of every run first (it reads no state the positions update); a
     * derivation past the row's head of choice_at steps and outcome_at - choice_at positions
     * returns 1 with nothing updated (the numpy path runs that task run) */
    for (int64_t r = 0; r < n; r++) {
        const double *u = u_all + r * US;
        const int64_t x = believed[r];
        int64_t *task = tasks + r * L;
        int64_t length = 0;
        int64_t nt = start[issued[r]];
        for (int64_t d = 0; d < D; d++) {
            automata[r * D + d] = -1;
            slots[r * D + d] = -1;
        }
        for (int64_t l = 0; l < L; l++) {
            task[l] = -1;
            applied[r * L + l] = -1;
        }
        for (int64_t d = 0; d < D && nt >= 0; d++) {
            if (d >= choice_at) {
                return 1;
            }
            int64_t a = subset_automaton[nt * S + x];
            int64_t k = choose_by_cdf(t_p + (r * AT + a) * KT, KT, u[d], t_actions[a]);
            int64_t pid = subset_productions[nt * KT + k];
            automata[r * D + d] = a;
            slots[r * D + d] = k;
            for (int64_t c = 0; c < LP; c++) {
                int64_t e = production_events[pid * LP + c];
                if (e >= 0) { /* counted past L too: such a task is past the head */
                    if (length < L) {
                        task[length] = e;
                    }
                    length++;
                }
            }
            nt = production_next[pid];
        }
        lengths[r] = length;
        if (length > outcome_at - choice_at) {
            return 1;
        }
        if (code_base) { /* the task's code: sum of (event + 1) base^position (exact) */
            int64_t code = 0, weight = 1;
            for (int64_t l = 0; l < length && l < L; l++) {
                code += (task[l] + 1) * weight;
                weight *= code_base;
            }
            codes[r] = code;
        }
    }
    for (int64_t r = 0; r < n; r++) {
        const double *u = u_all + r * US;
        const int64_t x = believed[r];
        const int64_t *task = tasks + r * L;
        const int64_t length = lengths[r];
        /* step 5: choose, execute, observe, reinforce, position by position */
        uint8_t success = 1, alive = 1;
        double cost = 0.0;
        for (int64_t l = 0; l < length && alive; l++) {
            int64_t e = task[l];
            int64_t a = event_automaton[e * S + x];
            int64_t at = (r * AB + a) * KB;
            int64_t alg = single_event[e] ? 0 : choose_by_cdf(b_p + at, KB, u[choice_at + l],
                                                               b_actions[a]);
            applied[r * L + l] = alg;
            executions[e * KB + alg] += 1;
            uint8_t y = u[outcome_at + l]
                < table[event_automaton[e * S + true_state[r]] * KB + alg];
            observe(b_rel, b_mean, b_obs, at + alg, y ? 1.0 : 0.0, b_means, b_acceleration[a],
                    b_prior[a * KB + alg], b_confidence[a * KB + alg], b_forget_r[a]);
            reinforce_event(b_p + at, b_rel + at, b_cost + a * KB, b_mask + a * KB,
                            b_initial + a * KB, b_upd + r * AB + a, b_actions[a], KB,
                            b_forget_p[a], row);
            cost += b_cost[a * KB + alg];
            success &= y;
            if (abort_event[e]) {
                alive &= y;
            }
        }
        met[r] = success;
        spent[r] = cost;
    }

    /* steps 6-7, depth by depth as the numpy path (a depth whose automata all have a single
     * production only counts its updates) */
    for (int64_t d = 0; d < D; d++) {
        int any = 0, all_single = 1;
        for (int64_t r = 0; r < n; r++) {
            int64_t a = automata[r * D + d];
            if (a >= 0) {
                any = 1;
                all_single &= t_actions[a] == 1;
            }
        }
        if (!any) {
            break;
        }
        for (int64_t r = 0; r < n; r++) {
            int64_t a = automata[r * D + d];
            if (a < 0) {
                continue;
            }
            int64_t at = (r * AT + a) * KT;
            int64_t k_slot = slots[r * D + d];
            if (t_direct[a]) {
                observe(t_rel, t_mean, t_obs, at + k_slot, met[r] ? 1.0 : 0.0, t_means,
                        t_acceleration[a], t_prior[a * KT + k_slot],
                        t_confidence[a * KT + k_slot], t_forget_r[a]);
            }
            if (all_single) {
                t_upd[r * AT + a] = t_upd[r * AT + a] + 1;
                continue;
            }
            for (int64_t s = 0; s < KT; s++) {
                const int64_t pid = subset_productions[t_subset[a] * KT + s];
                for (int64_t l = 0; l < LP; l++) {
                    const int64_t e = pid >= 0 ? production_events[pid * LP + l] : -1;
                    t_reads[s * LP + l] = e >= 0 ? event_automaton[e * S + t_first[a]] : -1;
                }
            }
            production_costs(j, t_reads, KT, LP, b_p + r * AB * KB,
                             b_rel + r * AB * KB, b_cost, KB, t_empty[a],
                             t_direct[a] ? t_rel + at : NULL, row, r_ev, c_ev);
            double k = t_upd[r * AT + a];
            if (t_actions[a] == 1) {
                for (int64_t s = 0; s < KT; s++) {
                    t_p[at + s] = t_initial[a * KT + s];
                }
            } else {
                reinforce(t_p + at, j, t_mask + a * KT, t_initial + a * KT, KT, k, t_forget_p[a]);
            }
            t_upd[r * AT + a] = k + 1;
        }
    }
    return 0;
}
