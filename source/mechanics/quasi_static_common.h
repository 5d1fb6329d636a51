// Private to the sources of mechanics::QuasiStaticSolver, which is one
// class in four translation units (as ASPECT splits its Simulator):
//   quasi_static_solver.cc    parameters, set-up, constraints, state, queries
//   quasi_static_assembly.cc  residual, tangent, pressure mass, active stress
//   quasi_static_newton.cc    linear solvers and Newton's method
//   quasi_static_output.cc    the body as VTU
// This header holds what they share: the extractors, the quadratures and
// small helpers.
#ifndef MYOCEM_SOURCE_MECHANICS_QUASI_STATIC_COMMON_H
#define MYOCEM_SOURCE_MECHANICS_QUASI_STATIC_COMMON_H

#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/timer.h>
#include <deal.II/fe/component_mask.h>
#include <deal.II/fe/fe_values_extractors.h>

#include <memory>
#include <vector>

namespace myocem::mechanics::internal
{
  inline const dealii::FEValuesExtractors::Vector displacement(0);
  inline const dealii::FEValuesExtractors::Scalar pressure(3);
  inline const dealii::QGauss<3>                  cell_quadrature(3);
  inline const dealii::QGauss<2>                  face_quadrature(3);

  /// The mask of component @p c of (u_x, u_y, u_z, p).
  inline dealii::ComponentMask component(const unsigned c)
  {
    std::vector<bool> mask(4, false);
    mask[c] = true;
    return dealii::ComponentMask(mask);
  }

} // namespace myocem::mechanics::internal

#endif
