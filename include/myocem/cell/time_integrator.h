#ifndef MYOCEM_CELL_TIME_INTEGRATOR_H
#define MYOCEM_CELL_TIME_INTEGRATOR_H

#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>

#include <limits>
#include <string>
#include <vector>

namespace myocem::cell
{
  /**
   * Fixed-step integrators for a batch of cells. All scratch memory is
   * allocated once in the constructor; a step makes one or two calls of a
   * generated kernel over the whole batch and then updates the states in
   * vectorized loops: no allocation, no virtual call per cell or step.
   *
   *  - explicit Euler (order 1),
   *  - Heun, the explicit trapezoidal rule (order 2),
   *  - Rush–Larsen type (generalized Rush–Larsen, order 1): every state is
   *    advanced by the exact solution of its linearization in itself,
   *    y + f/J (exp(J dt) - 1) with J = df_k/dy_k from the generated
   *    diagonal-Jacobian kernel; exact for gating variables of the
   *    Hodgkin–Huxley form and stable for any stiff diagonal term,
   *  - semi-implicit (order 2): the two-stage Rosenbrock–W method ROS2
   *    (Verwer, Spee, Blom & Hundsdorfer 1999, gamma = 1 + 1/sqrt 2) with
   *    W = I - gamma dt J~, where J~ is the exact Jacobian block of the
   *    model's implicit states (role map key `implicit`: for the Shorten
   *    models the Ca of myoplasm and SR in both compartments and Ca-ATP)
   *    and the diagonal of the Jacobian for all other states. The block
   *    is factorized once per step (Gaussian elimination without
   *    pivoting: W of an exchange system is column diagonally dominant)
   *    and used for both stages. One call of the Jacobian kernel and one
   *    of the right-hand side per step; see doc/verification.md for why
   *    the block is needed.
   */
  class TimeIntegrator
  {
  public:
    enum class Scheme
    {
      explicit_euler,
      heun,
      rush_larsen,
      semi_implicit
    };

    /// "explicit euler|heun|rush larsen"
    static std::string scheme_names();
    static Scheme      parse_scheme(const std::string &name);
    /// The name parse_scheme() takes ("semi implicit", ...).
    static std::string scheme_name(Scheme scheme);
    static unsigned    order(Scheme scheme);

    /// Which block of the Jacobian the semi-implicit scheme treats
    /// implicitly: the model's `implicit` states, or those plus its
    /// `adaptive implicit` ones (for the long steps of adaptive 0D steps).
    enum class Block
    {
      ordinary,
      adaptive
    };

    TimeIntegrator(const CellModel &model, Scheme scheme, std::size_t n_cells, Block block = Block::ordinary);

    /// Advances @p batch from @p t to @p t + @p dt (inputs held constant).
    void step(CellBatch &batch, double t, double dt);

    /// Weights of the local error estimate: state k of a cell is measured
    /// against absolute[k] + relative |y_k|.
    struct ErrorWeights
    {
      std::vector<double> absolute; ///< per state, in the state's unit
      double              relative = 1e-3;
    };
    /// One semi-implicit step of cell q by its own @p dt[q] (ms), with the
    /// embedded error estimate: @p error[q] is the largest weighted local
    /// error over the states of cell q (1: at the tolerance). A cell whose
    /// error exceeds 1 with a step longer than @p shortest_rejected keeps
    /// its state (the step is rejected); the others are advanced.
    void step_with_error(CellBatch &batch, double t, const double *dt, const ErrorWeights &weights, double *error,
                         double shortest_rejected = std::numeric_limits<double>::infinity());
    /// The same for the cells [@p first, @p first + @p count) of @p batch
    /// only, in place (dt[q] and error[q] for cell first + q): a run of
    /// neighbouring cells stepped without copying them out.
    void step_with_error(CellBatch &batch, std::size_t first, std::size_t count, double t, const double *dt,
                         const ErrorWeights &weights, double *error,
                         double shortest_rejected = std::numeric_limits<double>::infinity());

    /// Bytes of the scratch arrays (sized once for the largest batch).
    std::size_t memory_consumption() const
    {
      std::size_t n = 0;
      for (const AlignedArray *a : {&k1, &k2, &jacobian, &block, &y_stage, &dt_cells, &dt_update})
        n += a->size();
      return sizeof(*this) + sizeof(double) * n;
    }

  private:
    const CellModel &model;
    Scheme           scheme;
    unsigned             n_block;
    const unsigned      *block_states;
    const unsigned char *block_pattern;
    RhsJacobianKernel    block_kernel;
    BlockFactorKernel    factor_kernel; ///< the generated elimination, or null: the planned one
    BlockSolveKernel     solve_kernel;
    std::size_t      ld;
    AlignedArray     k1, k2, jacobian, block, y_stage, dt_cells, dt_update;

    /// ROS2 with a step per cell on @p n cells at @p y (state k of cell q at
    /// y[k * stride + q]); the error estimate into @p error if not null.
    /// With @p error: the estimate weighted by @p weights, and a cell whose
    /// error exceeds 1 with a step longer than @p rejecting_above keeps its state.
    void rosenbrock(std::size_t n, std::size_t stride, double *y, const double *inputs, double t, const double *dt,
                    const ErrorWeights *weights, double *error, double rejecting_above);

    /**
     * The sparse LU factorization of the implicit block of W, planned once
     * from the block's structural pattern (with fill-in): each operation is
     * one vectorized pass over the cells, a[q] -= b[q] * c[q] or a[q] /= b[q]
     * on block entries (or, in the solves, on state arrays).
     */
    struct Operation
    {
      unsigned target, left, right; // right == none: division target /= left
    };
    static constexpr unsigned none = ~0u;
    std::vector<unsigned char> in_block;      // per state: a row of the block?
    std::vector<unsigned>  kernel_entries;  // written by the kernel: W = I - c J there
    std::vector<unsigned>  unit_entries;    // diagonal entries the kernel leaves: W = 1
    std::vector<unsigned>  fill_entries;    // fill-in: W = 0 before the factorization
    std::vector<Operation> factorization;   // on block entries
    std::vector<Operation> forward, backward; // solves: targets/lefts are states, rights entries

    void plan_factorization();

  public:
    /// The pivot order of the block's elimination: greedy minimum fill on
    /// the structural @p pattern (mi x mi, row-major, diagonal set).
    static std::vector<unsigned> elimination_order(const std::vector<bool> &pattern, unsigned mi);

    /// Operations of the planned factorization and of one solve, and the
    /// fill-in entries (for the benchmarks and the documentation).
    std::size_t factorization_operations() const { return factorization.size(); }
    std::size_t solve_operations() const { return forward.size() + backward.size(); }
    std::size_t fill_in() const { return fill_entries.size(); }

    /// Uses the elimination planned here (one vectorized pass over the
    /// batch per operation) instead of the model's generated one, as for a
    /// model without it: for the tests and benchmarks that compare them.
    void use_planned_elimination()
    {
      factor_kernel = nullptr;
      solve_kernel  = nullptr;
    }

  private:

    /// Solves with the factorized block for the block's rows of the states'
    /// arrays @p v, in place (semi-implicit scheme).
    void solve_block(double *v, std::size_t n_cells, std::size_t stride) const;
  };
} // namespace myocem::cell

#endif
