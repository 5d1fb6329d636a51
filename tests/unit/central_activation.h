// The non-homogeneous active state of the 3D solver's preconditioner tests:
// the 12 cm cuboid stretched (by default to 1.1), then a γ that peaks at its
// centre.
#ifndef MYOCEM_TESTS_UNIT_CENTRAL_ACTIVATION_H
#define MYOCEM_TESTS_UNIT_CENTRAL_ACTIVATION_H

#include <myocem/mechanics/quasi_static_solver.h>

#include <cmath>
#include <functional>
#include <initializer_list>

/// γ rising linearly from 0 at the ends to @p peak at the centre (x = 6 cm).
inline std::function<double(const dealii::Point<3> &)> central_gamma(const double peak)
{
  return [peak](const dealii::Point<3> &x) { return peak * (1 - std::fabs(x[0] - 6.0) / 6.0); };
}

/// Stretched to @p stretch, then γ peaking at the centre at each of
/// @p peaks in turn, a load step each (by default 1.1, then 0.5 and 1).
inline void stretch_and_activate_centre(myocem::mechanics::QuasiStaticSolver &solver, const double stretch = 1.1,
                                        const std::initializer_list<double> peaks = {0.5, 1.0})
{
  solver.solve_stretch(stretch);
  for (const double gamma : peaks)
    {
      solver.set_active_stress(central_gamma(gamma));
      solver.solve_stretch(stretch);
    }
}

#endif
