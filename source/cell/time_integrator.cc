#include <myocem/base/input_error.h>
#include <myocem/cell/time_integrator.h>

#include <cmath>

namespace myocem::cell
{
  std::string TimeIntegrator::scheme_names()
  {
    return "explicit euler|heun|rush larsen";
  }

  TimeIntegrator::Scheme TimeIntegrator::parse_scheme(const std::string &name)
  {
    if (name == "explicit euler")
      return Scheme::explicit_euler;
    if (name == "heun")
      return Scheme::heun;
    if (name == "rush larsen")
      return Scheme::rush_larsen;
    throw InputError("unknown time integration scheme '" + name + "'; known: " + scheme_names());
  }

  unsigned TimeIntegrator::order(const Scheme scheme)
  {
    return scheme == Scheme::heun ? 2 : 1;
  }

  TimeIntegrator::TimeIntegrator(const CellModel &model, const Scheme scheme, const std::size_t n_cells)
    : model(model)
    , scheme(scheme)
    , ld(((n_cells + 7) / 8) * 8)
    , k1(model.n_states() * ld)
    , k2(model.n_states() * ld)
    , y_stage(scheme == Scheme::heun ? model.n_states() * ld : 0)
  {}

  void TimeIntegrator::step(CellBatch &batch, const double t, const double dt)
  {
    const GeneratedModel &m      = model.kernels();
    const std::size_t     n      = batch.n_cells();
    const std::size_t     stride = batch.ld();
    const std::size_t     total  = m.n_states * stride;
    const double         *p      = model.parameters().data();
    double *MYOCEM_RESTRICT y    = batch.y();
    double *MYOCEM_RESTRICT a    = k1.data();
    double *MYOCEM_RESTRICT b    = k2.data();

    switch (scheme)
      {
        case Scheme::explicit_euler:
          m.rhs(n, t, y, stride, p, batch.inputs(), a);
#pragma omp simd
          for (std::size_t i = 0; i < total; ++i)
            y[i] += dt * a[i];
          break;

        case Scheme::heun:
          {
            double *MYOCEM_RESTRICT ys = y_stage.data();
            m.rhs(n, t, y, stride, p, batch.inputs(), a);
#pragma omp simd
            for (std::size_t i = 0; i < total; ++i)
              ys[i] = y[i] + dt * a[i];
            m.rhs(n, t + dt, ys, stride, p, batch.inputs(), b);
#pragma omp simd
            for (std::size_t i = 0; i < total; ++i)
              y[i] += 0.5 * dt * (a[i] + b[i]);
            break;
          }

        case Scheme::rush_larsen:
          m.rhs_and_diagonal(n, t, y, stride, p, batch.inputs(), a, b);
#pragma omp simd
          for (std::size_t i = 0; i < total; ++i)
            {
              // y + f (exp(J dt) - 1) / J, written with expm1 and a guard for
              // J -> 0, where it tends to the Euler step y + f dt.
              const double z     = b[i] * dt;
              const bool   small = std::fabs(z) < 1e-8;
              const double phi   = small ? 1.0 + 0.5 * z : std::expm1(z) / (small ? 1.0 : z);
              y[i] += dt * a[i] * phi;
            }
          break;
      }
  }
} // namespace myocem::cell
