// The compiled vector, matrix and LU kernels against SUNDIALS' own: the same
// numbers, bit for bit, on random data and on the special cases the serial
// vector treats apart (a = b, a = -b, a = +-1, outputs aliasing inputs); the
// LU solve, which multiplies where SUNDIALS divides, to within a few ulps.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "sundials_kernels.hpp"

namespace {

using namespace bcg::model;

struct Context {
  SUNContext context = nullptr;
  Context() { SUNContext_Create(nullptr, &context); }
  ~Context() { SUNContext_Free(&context); }
};

// A set of vectors with SUNDIALS' kernels and a twin set with the compiled ones.
class Twins {
 public:
  Twins(SUNContext context, sunindextype n, int count, unsigned seed) {
    std::mt19937_64 random(seed);
    std::uniform_real_distribution<double> value(-3.0, 3.0);
    N_Vector library = N_VNew_Serial(n, context), compiled = N_VNew_Serial(n, context);
    bcg::model::detail::use_compiled_vector_kernels(compiled);
    for (int k = 0; k < count; ++k) {
      library_.push_back(k == 0 ? library : N_VClone(library));
      compiled_.push_back(k == 0 ? compiled : N_VClone(compiled));
      for (sunindextype i = 0; i < n; ++i) {
        const double v = (i % 5 == 4) ? 0.5 : value(random);  // some entries repeat exactly
        NV_Ith_S(library_.back(), i) = v;
        NV_Ith_S(compiled_.back(), i) = v;
      }
    }
  }
  ~Twins() {
    for (auto* v : library_) N_VDestroy(v);
    for (auto* v : compiled_) N_VDestroy(v);
  }
  N_Vector* library() { return library_.data(); }
  N_Vector* compiled() { return compiled_.data(); }
  void expect_equal(const char* what) const {
    for (std::size_t k = 0; k < library_.size(); ++k)
      for (sunindextype i = 0; i < NV_LENGTH_S(library_[k]); ++i)
        ASSERT_EQ(NV_Ith_S(library_[k], i), NV_Ith_S(compiled_[k], i)) << what << ", vector " << k << "[" << i << "]";
  }

 private:
  std::vector<N_Vector> library_, compiled_;
};

TEST(ModelKernels, VectorOperationsEqualTheSerialVectorsBitForBit) {
  Context c;
  for (sunindextype n : {1, 7, 26, 101}) {
    Twins t(c.context, n, 4, static_cast<unsigned>(n));
    auto both = [&](const char* what, auto&& op) {
      op(t.library());
      op(t.compiled());
      t.expect_equal(what);
    };
    for (const auto& scalars : {std::pair{0.7, -1.3}, {1.0, 1.0}, {1.0, -1.0}, {-1.0, 1.0}, {0.3, 0.3}, {0.3, -0.3},
                                {1.0, 2.5}, {2.5, 1.0}, {-1.0, 2.5}, {2.5, -1.0}, {0.0, 1.7}}) {
      const double a = scalars.first, b = scalars.second;  // (clang 14 cannot capture structured bindings)
      both("linear sum", [&](N_Vector* v) { N_VLinearSum(a, v[0], b, v[1], v[2]); });
      both("linear sum into y", [&](N_Vector* v) { N_VLinearSum(a, v[0], b, v[1], v[1]); });
      both("linear sum into x", [&](N_Vector* v) { N_VLinearSum(a, v[0], b, v[1], v[0]); });
      both("scale", [&](N_Vector* v) { N_VScale(a, v[1], v[3]); });
      both("scale in place", [&](N_Vector* v) { N_VScale(b, v[2], v[2]); });
      both("add constant", [&](N_Vector* v) { N_VAddConst(v[0], a, v[3]); });
    }
    both("const", [&](N_Vector* v) { N_VConst(0.25, v[3]); });
    both("abs", [&](N_Vector* v) { N_VAbs(v[0], v[3]); });
    both("product", [&](N_Vector* v) { N_VProd(v[0], v[1], v[2]); });
    both("quotient", [&](N_Vector* v) { N_VDiv(v[2], v[1], v[3]); });
    both("inverse", [&](N_Vector* v) { N_VInv(v[1], v[3]); });
    double c3[] = {0.5, -1.0, 1.0, 2.25}, c1[] = {-0.75};
    both("linear combination", [&](N_Vector* v) { N_VLinearCombination(3, c3, v, v[3]); });
    both("linear combination into X[0]", [&](N_Vector* v) { N_VLinearCombination(4, c3, v, v[0]); });
    both("linear combination of one", [&](N_Vector* v) { N_VLinearCombination(1, c1, v, v[2]); });
    both("scale add multi", [&](N_Vector* v) { N_VScaleAddMulti(2, c3, v[0], v + 1, v + 2); });
    both("scale vector array", [&](N_Vector* v) { N_VScaleVectorArray(2, c3, v, v + 2); });
    EXPECT_EQ(N_VWrmsNorm(t.library()[0], t.library()[1]), N_VWrmsNorm(t.compiled()[0], t.compiled()[1]));
    EXPECT_EQ(N_VMaxNorm(t.library()[2]), N_VMaxNorm(t.compiled()[2]));
    EXPECT_EQ(N_VMin(t.library()[1]), N_VMin(t.compiled()[1]));
  }
}

TEST(ModelKernels, VectorClonesKeepTheCompiledKernels) {
  Context c;
  N_Vector v = N_VNew_Serial(4, c.context);
  bcg::model::detail::use_compiled_vector_kernels(v);
  N_Vector w = N_VClone(v);
  EXPECT_EQ(w->ops->nvlinearsum, v->ops->nvlinearsum);
  EXPECT_NE(w->ops->nvlinearsum, &N_VLinearSum_Serial);
  N_VDestroy(w);
  N_VDestroy(v);
}

// Fills A (n x n, column-major) and b with seeded values; `singular` empties column 2.
void fill_system(SUNMatrix A, N_Vector b, unsigned seed, bool singular) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  const sunindextype n = SUNDenseMatrix_Rows(A);
  for (sunindextype j = 0; j < n; ++j)
    for (sunindextype i = 0; i < n; ++i) SM_ELEMENT_D(A, i, j) = (i == j ? 0.01 : 0.0) + value(random);
  if (singular)
    for (sunindextype i = 0; i < n; ++i) SM_ELEMENT_D(A, i, 2) = 0.0;
  for (sunindextype i = 0; i < n; ++i) NV_Ith_S(b, i) = value(random);
}

// Factors a column-major n x n matrix with SUNDIALS' dense solver and ours
// and solves with b = (0.25, 1.25, ...); returns SUNDIALS' row swaps.
int expect_same_lu(sunindextype n, const std::vector<double>& matrix, const std::string& label) {
  Context c;
  SUNMatrix A1 = SUNDenseMatrix(n, n, c.context), A2 = SUNDenseMatrix(n, n, c.context);
  N_Vector b = N_VNew_Serial(n, c.context), x1 = N_VClone(b), x2 = N_VClone(b);
  std::copy(matrix.begin(), matrix.end(), SUNDenseMatrix_Data(A1));
  SUNMatCopy(A1, A2);
  for (sunindextype i = 0; i < n; ++i) NV_Ith_S(b, i) = static_cast<double>(i % 7) + 0.25;
  SUNLinearSolver library = SUNLinSol_Dense(b, A1, c.context);
  SUNLinearSolver compiled = bcg::model::detail::dense_lu_solver(A2, c.context);
  if (!compiled) {
    ADD_FAILURE() << "no solver";
    return 0;
  }
  EXPECT_EQ(SUNLinSolGetType(compiled), SUNLINEARSOLVER_DIRECT);
  const int library_flag = SUNLinSolSetup(library, A1), compiled_flag = SUNLinSolSetup(compiled, A2);
  EXPECT_EQ(compiled_flag, library_flag) << label;
  for (sunindextype i = 0; i < n * n; ++i)
    EXPECT_EQ(SUNDenseMatrix_Data(A1)[i], SUNDenseMatrix_Data(A2)[i]) << label << ", LU entry " << i;
  int swaps = 0;
  const sunindextype* pivots = static_cast<SUNLinearSolverContent_Dense>(library->content)->pivots;
  for (sunindextype k = 0; k < n; ++k) swaps += pivots[k] != k;
  if (library_flag == 0 && compiled_flag == 0) {
    EXPECT_EQ(SUNLinSolSolve(library, A1, x1, b, 0.0), SUNLS_SUCCESS);
    EXPECT_EQ(SUNLinSolSolve(compiled, A2, x2, b, 0.0), SUNLS_SUCCESS);
    // Same factors; the solve multiplies by U's inverted diagonal where
    // SUNDIALS divides, so each unknown may move by a few ulps of the largest.
    double largest = 0, worst = 0;
    for (sunindextype i = 0; i < n; ++i) {
      largest = std::max(largest, std::abs(NV_Ith_S(x1, i)));
      worst = std::max(worst, std::abs(NV_Ith_S(x1, i) - NV_Ith_S(x2, i)));
    }
    EXPECT_LE(worst, 16 * std::numeric_limits<double>::epsilon() * largest) << label;
    // In place (x = b), as a solver may be called: the same numbers.
    N_Vector x3 = N_VClone(b);
    N_VScale(1.0, b, x3);
    EXPECT_EQ(SUNLinSolSolve(compiled, A2, x3, x3, 0.0), SUNLS_SUCCESS);
    for (sunindextype i = 0; i < n; ++i) EXPECT_EQ(NV_Ith_S(x2, i), NV_Ith_S(x3, i)) << label << ", in place x[" << i << "]";
    N_VDestroy(x3);
  }
  SUNLinSolFree(library);
  SUNLinSolFree(compiled);
  N_VDestroy(x2);
  N_VDestroy(x1);
  N_VDestroy(b);
  SUNMatDestroy(A2);
  SUNMatDestroy(A1);
  return swaps;
}

TEST(ModelKernels, DenseLuFactorsEqualSundialsBitForBitAndSolutionsWithinUlps) {
  for (sunindextype n : {1, 2, 5, 26, 40, 64, 70}) {  // 70: beyond the tracked patterns' 64 rows
    std::mt19937_64 random(static_cast<unsigned>(n));
    std::uniform_real_distribution<double> value(-1.0, 1.0);
    std::vector<double> matrix(static_cast<std::size_t>(n * n));
    for (sunindextype j = 0; j < n; ++j)
      for (sunindextype i = 0; i < n; ++i) matrix[static_cast<std::size_t>(j * n + i)] = (i == j ? 0.01 : 0.0) + value(random);
    expect_same_lu(n, matrix, "dense, n = " + std::to_string(n));
  }
}

// Sparse systems, where our factorization follows each column's non-zeros:
// rows swapped by pivoting, and entries the structure holds that cancel to an
// exact zero, must still give SUNDIALS' factors, bit for bit, and its solution.
TEST(ModelKernels, SparseLuWithPivotingAndCancellationEqualsSundials) {
  // Rows 0 and 1 agree in column 1, so eliminating column 0 leaves an exact
  // zero on the diagonal of row 1 and column 1 must pivot to row 2.
  const std::vector<double> cancelling = {1, 1, 0, /**/ 1, 1, 1, /**/ 0, 1, 1};  // columns
  EXPECT_EQ(expect_same_lu(3, cancelling, "3 x 3 cancellation"), 1);
  int swaps = 0;
  for (sunindextype n : {3, 8, 26, 64}) {
    for (unsigned seed = 1; seed <= 60; ++seed) {
      std::mt19937_64 random(seed * 977 + static_cast<unsigned>(n));
      std::uniform_int_distribution<int> small(-3, 3);  // small integers: exact cancellations are common
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      const double density = 3.0 / static_cast<double>(n);
      std::vector<double> matrix(static_cast<std::size_t>(n * n), 0.0);
      for (sunindextype j = 0; j < n; ++j)
        for (sunindextype i = 0; i < n; ++i)
          if (i == j || unit(random) < density) matrix[static_cast<std::size_t>(j * n + i)] = small(random);
      swaps += expect_same_lu(n, matrix, "n = " + std::to_string(n) + ", seed " + std::to_string(seed));
    }
  }
  EXPECT_GT(swaps, 100);  // the cases exercise row swaps
}

TEST(ModelKernels, SingularMatrixIsARecoverableFailureAtTheSameColumn) {
  Context c;
  const sunindextype n = 6;
  SUNMatrix A1 = SUNDenseMatrix(n, n, c.context), A2 = SUNDenseMatrix(n, n, c.context);
  N_Vector b = N_VNew_Serial(n, c.context);
  fill_system(A1, b, 3, true);
  SUNMatCopy(A1, A2);
  SUNLinearSolver library = SUNLinSol_Dense(b, A1, c.context);
  SUNLinearSolver compiled = bcg::model::detail::dense_lu_solver(A2, c.context);
  const int library_flag = SUNLinSolSetup(library, A1), compiled_flag = SUNLinSolSetup(compiled, A2);
  EXPECT_EQ(compiled_flag, library_flag);
  EXPECT_GT(compiled_flag, 0);  // positive: CVODE retries with a smaller step
  EXPECT_EQ(SUNLinSolLastFlag(compiled), 3);  // 1-based column with no pivot
  EXPECT_EQ(SUNLinSolLastFlag(compiled), SUNLinSolLastFlag(library));
  SUNLinSolFree(library);
  SUNLinSolFree(compiled);
  N_VDestroy(b);
  SUNMatDestroy(A2);
  SUNMatDestroy(A1);
}

TEST(ModelKernels, MatrixKernelsEqualTheDenseMatricesAndSurviveCloning) {
  Context c;
  const sunindextype n = 26;
  SUNMatrix library = SUNDenseMatrix(n, n, c.context), compiled = SUNDenseMatrix(n, n, c.context);
  N_Vector b = N_VNew_Serial(n, c.context);
  fill_system(library, b, 11, false);
  SUNMatCopy(library, compiled);
  bcg::model::detail::use_compiled_matrix_kernels(compiled);
  SUNMatrix clone = SUNMatClone(compiled);
  EXPECT_EQ(clone->ops->scaleaddi, compiled->ops->scaleaddi);
  ASSERT_EQ(SUNMatCopy(compiled, clone), 0);
  ASSERT_EQ(SUNMatScaleAddI(-0.37, library), 0);
  ASSERT_EQ(SUNMatScaleAddI(-0.37, clone), 0);
  for (sunindextype i = 0; i < n * n; ++i) ASSERT_EQ(SUNDenseMatrix_Data(library)[i], SUNDenseMatrix_Data(clone)[i]);
  ASSERT_EQ(SUNMatZero(clone), 0);
  for (sunindextype i = 0; i < n * n; ++i) ASSERT_EQ(SUNDenseMatrix_Data(clone)[i], 0.0);
  SUNMatDestroy(clone);
  N_VDestroy(b);
  SUNMatDestroy(compiled);
  SUNMatDestroy(library);
}

}  // namespace
