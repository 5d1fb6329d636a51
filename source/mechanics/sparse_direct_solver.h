// Private to the sources of mechanics::QuasiStaticSolver: its sparse direct
// solver (Amesos), complete where the solver's constructor and destructor
// are compiled.
#ifndef MYOCEM_SOURCE_MECHANICS_SPARSE_DIRECT_SOLVER_H
#define MYOCEM_SOURCE_MECHANICS_SPARSE_DIRECT_SOLVER_H

#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <Amesos.h>
#include <Amesos_BaseSolver.h>
#include <Epetra_LinearProblem.h>

#include <memory>
#include <stdexcept>
#include <string>

namespace myocem::mechanics
{
  /**
   * A sparse LU of the tangent (an Amesos package: MUMPS or KLU) that
   * keeps the symbolic analysis (ordering, elimination tree) of the
   * matrix's pattern and only refactorizes its values. deal.II's
   * TrilinosWrappers::SolverDirect analyzes the pattern anew at every
   * factorization; the tangent of the mixed u-p problem keeps its pattern
   * for the whole run (all couplings of the cells, whichever faces are
   * constrained), and the analysis is a large part of a factorization.
   */
  class SparseDirectSolver
  {
  public:
    explicit SparseDirectSolver(std::string package)
      : package(std::move(package))
    {}

    /// Forget the analysis: the matrix was rebuilt with another pattern.
    void reset_pattern()
    {
      solver.reset();
      analyzed = nullptr;
    }

    void factorize(const dealii::TrilinosWrappers::SparseMatrix &A)
    {
      const Epetra_CrsMatrix &matrix = A.trilinos_matrix();
      if (!solver || analyzed != &matrix)
        {
          problem.SetOperator(const_cast<Epetra_CrsMatrix *>(&matrix));
          Amesos factory;
          solver.reset(factory.Create(package.c_str(), problem));
          if (!solver)
            throw std::runtime_error("the Amesos package " + package + " is not available");
          check(solver->SymbolicFactorization(), "symbolic factorization");
          analyzed = &matrix;
        }
      check(solver->NumericFactorization(), "numeric factorization");
    }

    void solve(dealii::TrilinosWrappers::MPI::Vector &x, const dealii::TrilinosWrappers::MPI::Vector &b)
    {
      problem.SetLHS(&x.trilinos_vector());
      problem.SetRHS(const_cast<Epetra_MultiVector *>(static_cast<const Epetra_MultiVector *>(&b.trilinos_vector())));
      check(solver->Solve(), "solve");
    }

  private:
    void check(const int status, const char *what) const
    {
      if (status != 0)
        throw std::runtime_error(package + ": " + what + " failed (status " + std::to_string(status) + ")");
    }

    std::string                        package;
    Epetra_LinearProblem               problem;
    std::unique_ptr<Amesos_BaseSolver> solver;
    const Epetra_CrsMatrix            *analyzed = nullptr;
  };
} // namespace myocem::mechanics

#endif
