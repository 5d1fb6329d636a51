#ifndef MYOCEM_CELL_TIME_INTEGRATOR_H
#define MYOCEM_CELL_TIME_INTEGRATOR_H

#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>

#include <string>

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
   *    Hodgkin–Huxley form and stable for any stiff diagonal term.
   */
  class TimeIntegrator
  {
  public:
    enum class Scheme
    {
      explicit_euler,
      heun,
      rush_larsen
    };

    /// "explicit euler|heun|rush larsen"
    static std::string scheme_names();
    static Scheme      parse_scheme(const std::string &name);
    static unsigned    order(Scheme scheme);

    TimeIntegrator(const CellModel &model, Scheme scheme, std::size_t n_cells);

    /// Advances @p batch from @p t to @p t + @p dt (inputs held constant).
    void step(CellBatch &batch, double t, double dt);

  private:
    const CellModel &model;
    Scheme           scheme;
    std::size_t      ld;
    AlignedArray     k1, k2, y_stage;
  };
} // namespace myocem::cell

#endif
