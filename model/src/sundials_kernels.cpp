#include "sundials_kernels.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <new>
#include <vector>

#include <sunmatrix/sunmatrix_dense.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace bcg::model::detail {
namespace {

// ---- vector kernels (the serial vector's definitions) ----

// An output may be one of the inputs (z = x), never a part of one: each
// element is read before it is written, so these loops are safe to
// vectorise, which GCC cannot prove alone. (Clang checks at run time, and
// warns about such a hint where it does not vectorise, as at -O1.)
#if defined(__GNUC__) && !defined(__clang__)
#define BCG_ELEMENTWISE _Pragma("GCC ivdep")
#else
#define BCG_ELEMENTWISE
#endif

// The kernels CVODE calls most (some twenty times a step) get an AVX2 clone,
// picked at load time where the processor has it: four lanes instead of two
// for the same element-wise arithmetic (no fused multiply-add), so the same
// results.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define BCG_WIDE_CLONE __attribute__((target_clones("avx2", "default")))
#else
#define BCG_WIDE_CLONE
#endif

// Kernels whose arithmetic is written as std::fma get a clone for processors
// with the instruction; elsewhere the C library computes the same result.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define BCG_FMA_CLONE __attribute__((target_clones("fma", "default")))
#else
#define BCG_FMA_CLONE
#endif

// Rows of a few entries: GCC's in-order vectorised sum costs more than it
// saves there.
#if defined(__GNUC__) && !defined(__clang__)
#define BCG_SCALAR_LOOPS __attribute__((optimize("no-tree-vectorize")))
#else
#define BCG_SCALAR_LOOPS
#endif

sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }
double* data(N_Vector v) { return NV_DATA_S(v); }

// z = a x + b y. The serial vector computes a (x + y) when a = b and
// a (x - y) when a = -b; every other case rounds as a x + b y.
BCG_WIDE_CLONE void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  const sunindextype n = length(z);
  const double *xd = data(x), *yd = data(y);
  double* zd = data(z);
  if (a == b) {
    BCG_ELEMENTWISE
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
  } else if (a == -b) {
    BCG_ELEMENTWISE
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
  } else {
    BCG_ELEMENTWISE
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

void constant(double c, N_Vector z) {
  const sunindextype n = length(z);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

void product(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = length(z);
  const double *xd = data(x), *yd = data(y);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}

void quotient(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = length(z);
  const double *xd = data(x), *yd = data(y);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] / yd[i];
}

BCG_WIDE_CLONE void scale(double c, N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

void absolute(N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
}

void inverse(N_Vector x, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}

void add_constant(N_Vector x, double b, N_Vector z) {
  const sunindextype n = length(z);
  const double* xd = data(x);
  double* zd = data(z);
  BCG_ELEMENTWISE
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}

double weighted_square_sum(N_Vector x, N_Vector w) {
  const sunindextype n = length(x);
  const double *xd = data(x), *wd = data(w);
  double sum = 0;
  for (sunindextype i = 0; i < n; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

double weighted_rms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(weighted_square_sum(x, w) / static_cast<double>(length(x)));
}

double max_norm(N_Vector x) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  double m = 0;
  for (sunindextype i = 0; i < n; ++i)
    if (std::abs(xd[i]) > m) m = std::abs(xd[i]);
  return m;
}

double minimum(N_Vector x) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  double m = xd[0];
  for (sunindextype i = 1; i < n; ++i)
    if (xd[i] < m) m = xd[i];
  return m;
}

// z = sum c_k X_k, accumulated in k order as the generic fallback does
// (scale by c_0, then add c_k X_k one vector at a time).
BCG_WIDE_CLONE int linear_combination(int count, double* c, N_Vector* X, N_Vector z) {
  const sunindextype n = length(z);
  double* zd = data(z);
  bool z_is_a_later_term = false;
  for (int k = 1; k < count; ++k) z_is_a_later_term = z_is_a_later_term || X[k] == z;
  if (!z_is_a_later_term) {  // one pass per vector
    scale(c[0], X[0], z);
    for (int k = 1; k < count; ++k) {
      const double* xd = data(X[k]);
      const double ck = c[k];
      BCG_ELEMENTWISE
      for (sunindextype i = 0; i < n; ++i) zd[i] = zd[i] + ck * xd[i];
    }
    return 0;
  }
  // Element by element (no allocation: this is called from C).
  std::array<const double*, 64> columns;
  if (count > static_cast<int>(columns.size())) return -1;  // CVODE combines at most 13 vectors
  for (int k = 0; k < count; ++k) columns[static_cast<std::size_t>(k)] = data(X[k]);
  for (sunindextype i = 0; i < n; ++i) {
    double sum = c[0] * columns[0][i];
    for (int k = 1; k < count; ++k) sum += c[k] * columns[static_cast<std::size_t>(k)][i];
    zd[i] = sum;
  }
  return 0;
}

// Z_k = a_k x + Y_k.
BCG_WIDE_CLONE int scale_add_multi(int count, double* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const sunindextype n = length(x);
  const double* xd = data(x);
  for (int k = 0; k < count; ++k) {
    const double* yd = data(Y[k]);
    double* zd = data(Z[k]);
    BCG_ELEMENTWISE
    for (sunindextype i = 0; i < n; ++i) zd[i] = a[k] * xd[i] + yd[i];
  }
  return 0;
}

// Z_k = c_k X_k.
int scale_vector_array(int count, double* c, N_Vector* X, N_Vector* Z) {
  for (int k = 0; k < count; ++k) scale(c[k], X[k], Z[k]);
  return 0;
}

// ---- dense matrix kernels ----

sunindextype entries(SUNMatrix A) { return SUNDenseMatrix_Rows(A) * SUNDenseMatrix_Columns(A); }

int zero_matrix(SUNMatrix A) {
  double* a = SUNDenseMatrix_Data(A);
  std::fill(a, a + entries(A), 0.0);
  return 0;
}

int copy_matrix(SUNMatrix A, SUNMatrix B) {
  if (SUNDenseMatrix_Rows(A) != SUNDenseMatrix_Rows(B) || SUNDenseMatrix_Columns(A) != SUNDenseMatrix_Columns(B))
    return SUNMAT_ILL_INPUT;
  const double* a = SUNDenseMatrix_Data(A);
  double* b = SUNDenseMatrix_Data(B);
  std::copy(a, a + entries(A), b);
  return 0;
}

// A = c A + I.
BCG_WIDE_CLONE int scale_add_identity(double c, SUNMatrix A) {
  const sunindextype rows = SUNDenseMatrix_Rows(A), columns = SUNDenseMatrix_Columns(A);
  double* a = SUNDenseMatrix_Data(A);
  for (sunindextype j = 0; j < columns; ++j) {
    double* column = a + j * rows;
    for (sunindextype i = 0; i < rows; ++i) column[i] *= c;
    if (j < rows) column[j] += 1.0;
  }
  return 0;
}

SUNMatrix clone_matrix(SUNMatrix A) {
  SUNMatrix B = SUNMatClone_Dense(A);
  if (B) use_compiled_matrix_kernels(B);
  return B;
}

// ---- dense LU ----

// For up to 64 unknowns the factorization tracks each column's non-zero rows
// as a bit set, so it visits only the entries the circuit's sparsity leaves
// (its LU holds about 120 of 676); larger systems take the dense scan. The
// factors' non-zeros are then copied out by row, so that substitution keeps
// each running sum in a register. Entries known to be zero are skipped, which
// leaves every sum as it was, and each row receives its terms in the order the
// column-oriented algorithm gives them, so the factors are SUNDIALS' own, bit
// for bit.
using RowSet = std::uint64_t;
constexpr sunindextype max_tracked_rows = 64;
sunindextype first_index(RowSet set) { return static_cast<sunindextype>(std::countr_zero(set)); }

struct LuContent {
  std::vector<sunindextype> pivots;
  std::vector<RowSet> patterns, row_patterns;              // non-zero rows of each column, columns of each row
  std::vector<sunindextype> candidates;                    // scratch for the dense scan
  std::vector<sunindextype> lower_start, lower_columns;    // L's row i: lower_columns[lower_start[i] ..], ascending
  std::vector<sunindextype> upper_start, upper_columns;    // U's row i right of the diagonal, descending
  std::vector<double> lower_values, upper_values, inverse_diagonal;  // 1 / U's diagonal, from the factorization
  sunindextype last_flag = 0;

  explicit LuContent(std::size_t n)
      : pivots(n), patterns(n), row_patterns(n), candidates(n), lower_start(n + 1), lower_columns(n * n),
        upper_start(n + 1), upper_columns(n * n), lower_values(n * n), upper_values(n * n), inverse_diagonal(n) {}

  // From the tracked patterns: L's row i gets column j < i where column j
  // holds row i; U's row i gets column j > i likewise.
  void copy_tracked_factors(const double* a, sunindextype n) {
    std::fill(lower_start.begin(), lower_start.end(), 0);
    std::fill(upper_start.begin(), upper_start.end(), 0);
    for (sunindextype j = 0; j < n; ++j)
      for (RowSet m = patterns[j]; m != 0; m &= m - 1) {
        const sunindextype i = first_index(m);
        if (i > j) ++lower_start[i + 1];
        if (i < j) ++upper_start[i + 1];
      }
    for (sunindextype i = 0; i < n; ++i) {
      lower_start[i + 1] += lower_start[i];
      upper_start[i + 1] += upper_start[i];
    }
    std::vector<sunindextype>& next = candidates;  // fill position per row
    std::copy(lower_start.begin(), lower_start.begin() + n, next.begin());
    for (sunindextype j = 0; j < n; ++j)
      for (RowSet m = patterns[j] & (~RowSet(0) << j << 1); m != 0; m &= m - 1) {
        const sunindextype i = first_index(m), at = next[i]++;
        lower_columns[at] = j;
        lower_values[at] = a[j * n + i];
      }
    std::copy(upper_start.begin(), upper_start.begin() + n, next.begin());
    for (sunindextype j = n - 1; j > 0; --j)
      for (RowSet m = patterns[j] & ~(~RowSet(0) << j); m != 0; m &= m - 1) {
        const sunindextype i = first_index(m), at = next[i]++;
        upper_columns[at] = j;
        upper_values[at] = a[j * n + i];
      }
  }

  // From the dense factors: every non-zero.
  void copy_dense_factors(const double* a, sunindextype n) {
    sunindextype lower = 0, upper = 0;
    for (sunindextype i = 0; i < n; ++i) {
      lower_start[i] = lower;
      for (sunindextype j = 0; j < i; ++j) {
        const double v = a[j * n + i];
        lower_columns[lower] = j;
        lower_values[lower] = v;
        lower += v != 0.0;
      }
      upper_start[i] = upper;
      for (sunindextype j = n - 1; j > i; --j) {
        const double v = a[j * n + i];
        upper_columns[upper] = j;
        upper_values[upper] = v;
        upper += v != 0.0;
      }
    }
    lower_start[n] = lower;
    upper_start[n] = upper;
  }
};

LuContent& content(SUNLinearSolver S) { return *static_cast<LuContent*>(S->content); }

// The rows where column[i] != 0 (NaN included), two at a time where SSE2 is there.
RowSet non_zero_rows(const double* column, sunindextype n) {
  RowSet rows = 0;
  sunindextype i = 0;
#if defined(__SSE2__)
  const __m128d zero = _mm_setzero_pd();
  for (; i + 2 <= n; i += 2)
    rows |= RowSet(_mm_movemask_pd(_mm_cmpneq_pd(_mm_loadu_pd(column + i), zero))) << i;
#endif
  for (; i < n; ++i) rows |= RowSet(column[i] != 0.0) << i;
  return rows;
}

// Column-oriented LU with partial pivoting, in place: L (unit) below the
// diagonal, U on and above it (SUNDIALS' dense algorithm), for n <= 64.
// Returns 0, or k + 1 if column k has no pivot. The patterns may hold entries
// that cancelled to zero, never miss a non-zero; so the pivot, searched among
// them in ascending rows with the same strict comparison, is the row the
// dense search picks, and an update by a zero changes nothing.
sunindextype factor_tracked(double* a, sunindextype n, LuContent& lu) {
  sunindextype* pivots = lu.pivots.data();
  RowSet* pattern = lu.patterns.data();         // by column: its rows
  RowSet* row_pattern = lu.row_patterns.data();  // by row: its columns
  std::fill(row_pattern, row_pattern + n, RowSet(0));
  for (sunindextype j = 0; j < n; ++j) {
    pattern[j] = non_zero_rows(a + j * n, n);
    for (RowSet m = pattern[j]; m != 0; m &= m - 1) row_pattern[first_index(m)] |= RowSet(1) << j;
  }
  for (sunindextype k = 0; k < n; ++k) {
    double* column_k = a + k * n;
    sunindextype pivot = k;
    for (RowSet m = pattern[k] & (~RowSet(0) << k); m != 0; m &= m - 1) {
      const sunindextype i = first_index(m);
      if (std::abs(column_k[i]) > std::abs(column_k[pivot])) pivot = i;
    }
    pivots[k] = pivot;
    if (column_k[pivot] == 0.0) return k + 1;
    if (pivot != k) {
      const RowSet both = (RowSet(1) << k) | (RowSet(1) << pivot);
      for (RowSet m = row_pattern[k] | row_pattern[pivot]; m != 0; m &= m - 1) {
        const sunindextype j = first_index(m);
        std::swap(a[j * n + pivot], a[j * n + k]);
        const RowSet held = pattern[j] & both;
        if (held != both) pattern[j] ^= both;  // only one of the two is held: it moves
      }
      std::swap(row_pattern[k], row_pattern[pivot]);
    }
    const RowSet later = ~RowSet(0) << k << 1;  // rows or columns after k
    const RowSet below = pattern[k] & later, right = row_pattern[k] & later;
    const double multiplier = 1.0 / column_k[k];
    lu.inverse_diagonal[k] = multiplier;  // column k's pivot is U's diagonal entry
    for (RowSet m = below; m != 0; m &= m - 1) column_k[first_index(m)] *= multiplier;
    for (RowSet c = right; c != 0; c &= c - 1) {
      const sunindextype j = first_index(c);
      double* column_j = a + j * n;
      pattern[j] |= below;
      const double a_kj = column_j[k];
      if (a_kj == 0.0) continue;  // as the dense algorithm: nothing to subtract
      for (RowSet m = below; m != 0; m &= m - 1) {
        const sunindextype i = first_index(m);
        column_j[i] -= a_kj * column_k[i];
      }
    }
    for (RowSet m = below; m != 0; m &= m - 1) row_pattern[first_index(m)] |= right;
  }
  lu.copy_tracked_factors(a, n);
  return 0;
}

// The same for any n, scanning each column for its non-zeros.
sunindextype factor_dense(double* a, sunindextype n, LuContent& lu) {
  sunindextype* pivots = lu.pivots.data();
  sunindextype* rows = lu.candidates.data();
  for (sunindextype k = 0; k < n; ++k) {
    double* column_k = a + k * n;
    sunindextype count = 0;
    for (sunindextype i = k; i < n; ++i) {
      rows[count] = i;
      count += column_k[i] != 0.0;
    }
    sunindextype pivot = k;
    for (sunindextype r = 0; r < count; ++r)
      if (std::abs(column_k[rows[r]]) > std::abs(column_k[pivot])) pivot = rows[r];
    pivots[k] = pivot;
    if (column_k[pivot] == 0.0) return k + 1;
    if (pivot != k)
      for (sunindextype j = 0; j < n; ++j) std::swap(a[j * n + pivot], a[j * n + k]);
    // Below the diagonal, only the candidates can be non-zero; after the
    // swap row `pivot` holds the old diagonal entry, which may be zero.
    const double multiplier = 1.0 / column_k[k];
    lu.inverse_diagonal[k] = multiplier;
    sunindextype below = 0;
    for (sunindextype r = 0; r < count; ++r) {
      const sunindextype i = rows[r];
      rows[below] = i;
      below += i > k && column_k[i] != 0.0;
    }
    for (sunindextype r = 0; r < below; ++r) column_k[rows[r]] *= multiplier;
    for (sunindextype j = k + 1; j < n; ++j) {
      double* column_j = a + j * n;
      const double a_kj = column_j[k];
      if (a_kj != 0.0)
        for (sunindextype r = 0; r < below; ++r) column_j[rows[r]] -= a_kj * column_k[rows[r]];
    }
  }
  lu.copy_dense_factors(a, n);
  return 0;
}

sunindextype factor(double* a, sunindextype n, LuContent& lu) {
  return n <= max_tracked_rows ? factor_tracked(a, n, lu) : factor_dense(a, n, lu);
}

// Solves (LU) x = P b in place in b, one row at a time. Each unknown waits
// for the ones before it, so latency decides: each term is one fused
// multiply-add, and back-substitution multiplies by U's inverted diagonal
// where SUNDIALS divides. The solution moves by an ulp or two (1e-15
// relative in the tests), the same on every processor: the clone for those
// without FMA gets std::fma's exact rounding from the C library.
BCG_SCALAR_LOOPS BCG_FMA_CLONE void substitute(const LuContent& lu, sunindextype n, double* b) {
  const sunindextype* pivots = lu.pivots.data();
  for (sunindextype k = 0; k < n; ++k)
    if (pivots[k] != k) std::swap(b[k], b[pivots[k]]);
  const sunindextype* columns = lu.lower_columns.data();
  const double* values = lu.lower_values.data();
  for (sunindextype i = 1; i < n; ++i) {
    double sum = b[i];
    for (sunindextype r = lu.lower_start[i]; r < lu.lower_start[i + 1]; ++r) sum = std::fma(-values[r], b[columns[r]], sum);
    b[i] = sum;
  }
  columns = lu.upper_columns.data();
  values = lu.upper_values.data();
  for (sunindextype i = n - 1; i >= 0; --i) {
    double sum = b[i];
    for (sunindextype r = lu.upper_start[i]; r < lu.upper_start[i + 1]; ++r) sum = std::fma(-values[r], b[columns[r]], sum);
    b[i] = sum * lu.inverse_diagonal[i];
  }
}

SUNLinearSolver_Type lu_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID lu_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int lu_initialize(SUNLinearSolver S) {
  content(S).last_flag = 0;
  return SUNLS_SUCCESS;
}

int lu_setup(SUNLinearSolver S, SUNMatrix A) {
  auto& c = content(S);
  const sunindextype n = SUNDenseMatrix_Rows(A);
  if (SUNDenseMatrix_Columns(A) != n || static_cast<sunindextype>(c.pivots.size()) != n)
    return c.last_flag = SUNLS_ILL_INPUT;
  c.last_flag = factor(SUNDenseMatrix_Data(A), n, c);
  return c.last_flag > 0 ? SUNLS_LUFACT_FAIL : SUNLS_SUCCESS;
}

int lu_solve(SUNLinearSolver S, SUNMatrix A, N_Vector x, N_Vector b, double) {
  auto& c = content(S);
  const sunindextype n = SUNDenseMatrix_Rows(A);
  if (length(x) != n || length(b) != n) return c.last_flag = SUNLS_ILL_INPUT;
  if (x != b) std::copy(data(b), data(b) + n, data(x));
  substitute(c, n, data(x));
  return c.last_flag = SUNLS_SUCCESS;
}

sunindextype lu_last_flag(SUNLinearSolver S) { return content(S).last_flag; }

int lu_free(SUNLinearSolver S) {
  if (!S) return SUNLS_SUCCESS;
  delete static_cast<LuContent*>(S->content);
  S->content = nullptr;
  SUNLinSolFreeEmpty(S);
  return SUNLS_SUCCESS;
}

}  // namespace

void use_compiled_vector_kernels(N_Vector v) {
  auto* ops = v->ops;
  ops->nvlinearsum = linear_sum;
  ops->nvconst = constant;
  ops->nvprod = product;
  ops->nvdiv = quotient;
  ops->nvscale = scale;
  ops->nvabs = absolute;
  ops->nvinv = inverse;
  ops->nvaddconst = add_constant;
  ops->nvwrmsnorm = weighted_rms_norm;
  ops->nvwsqrsumlocal = weighted_square_sum;
  ops->nvmaxnorm = max_norm;
  ops->nvmaxnormlocal = max_norm;
  ops->nvmin = minimum;
  ops->nvminlocal = minimum;
  ops->nvlinearcombination = linear_combination;
  ops->nvscaleaddmulti = scale_add_multi;
  ops->nvscalevectorarray = scale_vector_array;
}

void use_compiled_matrix_kernels(SUNMatrix dense) {
  auto* ops = dense->ops;
  ops->clone = clone_matrix;
  ops->zero = zero_matrix;
  ops->copy = copy_matrix;
  ops->scaleaddi = scale_add_identity;
}

SUNLinearSolver dense_lu_solver(SUNMatrix dense, SUNContext context) {
  SUNLinearSolver S = SUNLinSolNewEmpty(context);
  if (!S) return nullptr;
  try {
    auto lu = std::make_unique<LuContent>(static_cast<std::size_t>(SUNDenseMatrix_Rows(dense)));
    S->content = lu.release();
  } catch (const std::bad_alloc&) {
    SUNLinSolFreeEmpty(S);
    return nullptr;
  }
  S->ops->gettype = lu_type;
  S->ops->getid = lu_id;
  S->ops->initialize = lu_initialize;
  S->ops->setup = lu_setup;
  S->ops->solve = lu_solve;
  S->ops->lastflag = lu_last_flag;
  S->ops->free = lu_free;
  return S;
}

}  // namespace bcg::model::detail
