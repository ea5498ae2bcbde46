// Compiled replacements for the arithmetic kernels of SUNDIALS' serial vector,
// dense matrix and dense linear solver. Debian 12 ships SUNDIALS 6.4.1 built
// without optimisation, and for the circuit's 26 unknowns these kernels were
// most of a simulation's time. Each does the same arithmetic in the same
// order as the one it replaces, so results are unchanged, bit for bit; the
// one exception is the LU solve, which multiplies by the inverse of U's
// diagonal where SUNDIALS divides and fuses each multiply-add (the factors
// themselves are unchanged).
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

namespace bcg::model::detail {

/// Installs the kernels on a serial vector; the vectors CVODE clones from it
/// inherit them.
void use_compiled_vector_kernels(N_Vector v);

/// Installs zero, copy and A = cA + I on a dense matrix and on its clones
/// (CVODE clones the matrix to keep the Jacobian).
void use_compiled_matrix_kernels(SUNMatrix dense);

/// A direct solver for a dense matrix: LU with partial pivoting, factored in
/// place, as SUNLinSol_Dense does, but visiting only the entries that can be
/// non-zero (for up to 64 unknowns). Null if out of memory.
SUNLinearSolver dense_lu_solver(SUNMatrix dense, SUNContext context);

}  // namespace bcg::model::detail
