#include "sundials_kernels.hpp"

#include <array>
#include <cmath>
#include <memory>
#include <new>
#include <vector>

#include <sunmatrix/sunmatrix_dense.h>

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

sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }
double* data(N_Vector v) { return NV_DATA_S(v); }

// z = a x + b y. The serial vector computes a (x + y) when a = b and
// a (x - y) when a = -b; every other case rounds as a x + b y.
void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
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

void scale(double c, N_Vector x, N_Vector z) {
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
int linear_combination(int count, double* c, N_Vector* X, N_Vector z) {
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
int scale_add_multi(int count, double* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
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
  for (sunindextype i = 0, n = entries(A); i < n; ++i) a[i] = 0.0;
  return 0;
}

int copy_matrix(SUNMatrix A, SUNMatrix B) {
  if (SUNDenseMatrix_Rows(A) != SUNDenseMatrix_Rows(B) || SUNDenseMatrix_Columns(A) != SUNDenseMatrix_Columns(B))
    return SUNMAT_ILL_INPUT;
  const double* a = SUNDenseMatrix_Data(A);
  double* b = SUNDenseMatrix_Data(B);
  for (sunindextype i = 0, n = entries(A); i < n; ++i) b[i] = a[i];
  return 0;
}

// A = c A + I.
int scale_add_identity(double c, SUNMatrix A) {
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

// The factors' non-zeros by column, so that substitution skips the exact
// zeros (the circuit's LU holds about 140 of 676 entries); skipping a zero
// term leaves every sum as it was.
struct LuContent {
  std::vector<sunindextype> pivots;
  std::vector<sunindextype> below;                    // scratch: a column's non-zero rows under the diagonal
  std::vector<sunindextype> lower_start, lower_rows;  // L's column k: lower_rows[lower_start[k] ..]
  std::vector<sunindextype> upper_start, upper_rows;  // U's column k above the diagonal, likewise
  sunindextype last_flag = 0;

  explicit LuContent(std::size_t n)
      : pivots(n), below(n), lower_start(n + 1), lower_rows(n * n), upper_start(n + 1), upper_rows(n * n) {}

  void find_patterns(const double* a, sunindextype n) {
    sunindextype lower = 0, upper = 0;
    for (sunindextype k = 0; k < n; ++k) {
      const double* column = a + k * n;
      lower_start[k] = lower;
      upper_start[k] = upper;
      for (sunindextype i = 0; i < k; ++i)
        if (column[i] != 0.0) upper_rows[upper++] = i;
      for (sunindextype i = k + 1; i < n; ++i)
        if (column[i] != 0.0) lower_rows[lower++] = i;
    }
    lower_start[n] = lower;
    upper_start[n] = upper;
  }
};

LuContent& content(SUNLinearSolver S) { return *static_cast<LuContent*>(S->content); }

// Column-oriented LU with partial pivoting, in place: L (unit) below the
// diagonal, U on and above it (SUNDIALS' dense algorithm). Returns 0, or
// k + 1 if column k has no pivot.
sunindextype factor(double* a, sunindextype n, LuContent& lu) {
  sunindextype* pivots = lu.pivots.data();
  for (sunindextype k = 0; k < n; ++k) {
    double* column_k = a + k * n;
    sunindextype pivot = k;
    for (sunindextype i = k + 1; i < n; ++i)
      if (std::abs(column_k[i]) > std::abs(column_k[pivot])) pivot = i;
    pivots[k] = pivot;
    if (column_k[pivot] == 0.0) return k + 1;
    if (pivot != k)
      for (sunindextype j = 0; j < n; ++j) std::swap(a[j * n + pivot], a[j * n + k]);
    const double multiplier = 1.0 / column_k[k];
    sunindextype* below = lu.below.data();
    sunindextype count = 0;
    for (sunindextype i = k + 1; i < n; ++i)
      if (column_k[i] != 0.0) {
        column_k[i] *= multiplier;
        below[count++] = i;
      }
    for (sunindextype j = k + 1; j < n; ++j) {
      double* column_j = a + j * n;
      const double a_kj = column_j[k];
      if (a_kj != 0.0)
        for (sunindextype r = 0; r < count; ++r) column_j[below[r]] -= a_kj * column_k[below[r]];
    }
  }
  lu.find_patterns(a, n);
  return 0;
}

// Solves (LU) x = P b in place in b.
void substitute(const double* a, sunindextype n, const LuContent& lu, double* b) {
  const sunindextype* pivots = lu.pivots.data();
  for (sunindextype k = 0; k < n; ++k)
    if (pivots[k] != k) std::swap(b[k], b[pivots[k]]);
  const sunindextype *lower = lu.lower_rows.data(), *lower_start = lu.lower_start.data();
  for (sunindextype k = 0; k + 1 < n; ++k) {
    const double* column_k = a + k * n;
    const double bk = b[k];
    for (sunindextype r = lower_start[k]; r < lower_start[k + 1]; ++r) b[lower[r]] -= column_k[lower[r]] * bk;
  }
  const sunindextype *upper = lu.upper_rows.data(), *upper_start = lu.upper_start.data();
  for (sunindextype k = n - 1; k > 0; --k) {
    const double* column_k = a + k * n;
    b[k] /= column_k[k];
    const double bk = b[k];
    for (sunindextype r = upper_start[k]; r < upper_start[k + 1]; ++r) b[upper[r]] -= column_k[upper[r]] * bk;
  }
  b[0] /= a[0];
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
  if (x != b) N_VScale(1.0, b, x);
  substitute(SUNDenseMatrix_Data(A), n, c, data(x));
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
