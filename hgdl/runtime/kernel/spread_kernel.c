/* The spread over runs of a gathered series, the part numpy spends its time on
 * (hgdl/runtime/spread.py): for every iteration i and slice c of values (its, n, w),
 * C-contiguous,
 *
 *   std[i, c] = values[i, :, c].std() with the bits of numpy's values.std(axis=1): mean =
 *               sum / n, then sum((v - mean)^2) / n and its square root, each sum over the
 *               runs in numpy's order for the array's shape: for w = 1 numpy's pairwise
 *               summation of the contiguous run axis added to the identity +0.0, for w > 1 in
 *               run order (numpy adds the rows of a middle axis one after another);
 *   kind[i, c] = what the quantiles of the slice need (enum kind): none (every quantile is
 *               written here: the value itself where every run holds the same value other
 *               than -0.0), a sort (the slice is copied to the next row of rows, (slices, n);
 *               spread.py sorts the rows with numpy and interpolates), or numpy's np.quantile
 *               (the slice holds both -0.0 and +0.0: which zero numpy's partition puts at an
 *               order statistic is numpy's).
 *
 * Returns the number of rows written, or -1 as soon as a std is not finite (a value is not, or
 * the squares overflow): spread.py then reduces the block with numpy (NaN payloads, the
 * quantiles of infinities).  Build with -ffp-contract=off: every product and sum rounded as
 * numpy rounds it, and -fno-strict-aliasing: the values are read as doubles and as their bits.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

enum kind { QUANTILES_WRITTEN, SORT, NUMPY_QUANTILE, N_KINDS };

/* numpy's pairwise summation (pairwise_sum), as the kernel's */
#include "hlsa_steps.h"

static inline uint64_t bits(double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

#define NEGATIVE_ZERO_BITS 0x8000000000000000ULL

/* the quantiles of a slice none of whose values differs from first (its bits), if they are
 * first itself (not -0.0: numpy's interpolation gives +0.0 there): 1 when written */
static int constant_quantiles(uint64_t differs, double first, double *q, int64_t qstride,
                              int nq)
{
    if (differs || bits(first) == NEGATIVE_ZERO_BITS) {
        return 0;
    }
    for (int k = 0; k < nq; k++) {
        q[k * qstride] = first;
    }
    return 1;
}

/* sum[c] = +0.0 + plane[0, c] + plane[1, c] + ... in run order, differs[c] the OR of every
 * value's bits XOR the first's, and least[c] the least |value|, for plane (n, w) */
static void column_sums(const double *restrict plane, const uint64_t *restrict words, int64_t n,
                        int64_t w, double *restrict sum, uint64_t *restrict differs,
                        double *restrict least)
{
    for (int64_t c = 0; c < w; c++) {
        sum[c] = 0.0;
        differs[c] = 0;
        least[c] = INFINITY;
    }
    for (int64_t r = 0; r < n; r++) {
        const double *restrict row = plane + r * w;
        const uint64_t *restrict row_words = words + r * w;
        for (int64_t c = 0; c < w; c++) {
            double magnitude = fabs(row[c]);
            sum[c] += row[c];
            differs[c] |= row_words[c] ^ words[c];
            least[c] = magnitude < least[c] ? magnitude : least[c];
        }
    }
}

/* column_sums' differs and least of one contiguous slice a[0..n) */
static void row_scan(const double *restrict a, const uint64_t *restrict words, int64_t n,
                     uint64_t *differs, double *least)
{
    uint64_t differ = 0;
    double smallest = INFINITY;
    for (int64_t r = 0; r < n; r++) {
        double magnitude = fabs(a[r]);
        differ |= words[r] ^ words[0];
        smallest = magnitude < smallest ? magnitude : smallest;
    }
    *differs = differ;
    *least = smallest;
}

/* whether column c of plane (n, w) holds both -0.0 and +0.0 */
static int mixed_zeros(const uint64_t *words, int64_t n, int64_t w, int64_t c)
{
    int negative = 0, positive = 0;
    for (int64_t r = 0; r < n; r++) {
        negative |= words[r * w + c] == NEGATIVE_ZERO_BITS;
        positive |= words[r * w + c] == 0;
    }
    return negative && positive;
}

/* sum[c] = +0.0 + (plane[0, c] - mean[c])^2 + ... in run order */
static void column_squares(const double *restrict plane, int64_t n, int64_t w,
                           const double *restrict mean, double *restrict sum)
{
    for (int64_t c = 0; c < w; c++) {
        sum[c] = 0.0;
    }
    for (int64_t r = 0; r < n; r++) {
        const double *restrict row = plane + r * w;
        for (int64_t c = 0; c < w; c++) {
            double d = row[c] - mean[c];
            sum[c] += d * d;
        }
    }
}

/* to[r] = column[r * w] for r < n */
static void copy_column(const double *restrict column, int64_t n, int64_t w,
                        double *restrict to)
{
    for (int64_t r = 0; r < n; r++) {
        to[r] = column[r * w];
    }
}

/* values (its, n, w); std (its, w); quantile k of (i, c) at q[k * qstride + i * w + c]; kind
 * (its, w); rows (its * w, n) at most; scratch: 3 * w doubles; work: 2 * w words.  Returns the rows
 * written, or -1 (and nothing reliable written) when some value is not finite. */
int64_t spread_scan(const double *restrict values, int64_t its, int64_t n, int64_t w,
                    double *restrict std, double *restrict q, int64_t qstride, int nq,
                    uint8_t *restrict kind, double *restrict rows, double *restrict scratch,
                    uint64_t *restrict work)
{
    double count = (double)n;
    double *sum = scratch, *mean = scratch + w, *least = scratch + 2 * w;
    uint64_t *differs = work, *sorted = work + w;
    int64_t written = 0;
    for (int64_t i = 0; i < its; i++) {
        const double *restrict plane = values + i * n * w;
        const uint64_t *restrict words = (const uint64_t *)plane; /* -fno-strict-aliasing */
        double *std_i = std + i * w, *q_i = q + i * w;
        uint8_t *kind_i = kind + i * w;
        if (w == 1) { /* numpy's pairwise sums over the contiguous runs */
            row_scan(plane, words, n, differs, least);
            double mu = (0.0 + pairwise_sum(plane, n)) / count;
            double *squares = rows + written * n; /* the row, before the copy, as scratch */
            for (int64_t r = 0; r < n; r++) {
                double d = plane[r] - mu;
                squares[r] = d * d;
            }
            std_i[0] = sqrt((0.0 + pairwise_sum(squares, n)) / count);
        } else {
            column_sums(plane, words, n, w, sum, differs, least);
            for (int64_t c = 0; c < w; c++) {
                mean[c] = sum[c] / count;
            }
            column_squares(plane, n, w, mean, sum);
            for (int64_t c = 0; c < w; c++) {
                std_i[c] = sqrt(sum[c] / count);
            }
        }
        int64_t varying = 0;
        for (int64_t c = 0; c < w; c++) {
            if (!isfinite(std_i[c])) {  /* a value is not finite (or the squares overflow) */
                return -1;
            }
            if (constant_quantiles(differs[c], plane[c], q_i + c, qstride, nq)) {
                kind_i[c] = QUANTILES_WRITTEN;
            } else if (least[c] == 0.0 && mixed_zeros(words, n, w, c)) {
                kind_i[c] = NUMPY_QUANTILE;
            } else {
                kind_i[c] = SORT;
                sorted[varying++] = (uint64_t)c;
            }
        }
        double *to = rows + written * n; /* the varying slices as rows, in one pass */
        if (w == 1 && varying) {
            memcpy(to, plane, (size_t)n * sizeof *to);
        } else {
            for (int64_t j = 0; j < varying; j++) { /* (the plane stays in the cache) */
                copy_column(plane + sorted[j], n, w, to + j * n);
            }
        }
        written += varying;
    }
    return written;
}
