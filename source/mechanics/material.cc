#include <myocem/mechanics/material.h>

#include <deal.II/base/parameter_handler.h>

#include <cmath>

namespace myocem::mechanics
{
  void TransverselyIsotropicMuscle::declare_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Material");
    prm.declare_entry("c10", "6.352e-10", dealii::Patterns::Double(0), "First Mooney-Rivlin parameter, kPa.");
    prm.declare_entry("c01", "3.627", dealii::Patterns::Double(0), "Second Mooney-Rivlin parameter, kPa.");
    prm.declare_entry("b1", "2.756e-5", dealii::Patterns::Double(0), "First anisotropy parameter, kPa.");
    prm.declare_entry("d1", "43.373", dealii::Patterns::Double(0), "Second anisotropy parameter (exponent).");
    prm.declare_entry("Maximum active stress", "73", dealii::Patterns::Double(0),
                      "Pmax, kPa (73 kPa = 7.3 N/cm^2).");
    prm.leave_subsection();
  }

  void TransverselyIsotropicMuscle::parse_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Material");
    c10   = prm.get_double("c10");
    c01   = prm.get_double("c01");
    b1    = prm.get_double("b1");
    d1    = prm.get_double("d1");
    p_max = prm.get_double("Maximum active stress");
    prm.leave_subsection();
  }

  dealii::Tensor<2, 3, ADNumber> TransverselyIsotropicMuscle::stress(const dealii::Tensor<2, 3, ADNumber> &C,
                                                                     const dealii::Tensor<1, 3> &a0,
                                                                     const ADNumber             &gamma) const
  {
    using std::pow;
    using std::sqrt;
    const ADNumber I1 = dealii::trace(C);
    ADNumber       I4 = 0;
    for (unsigned i = 0; i < 3; ++i)
      for (unsigned j = 0; j < 3; ++j)
        I4 += a0[i] * C[i][j] * a0[j];
    const ADNumber lambda = sqrt(I4);
    const ADNumber fiber  = b1 * (pow(lambda, d1 - 2.0) - 1.0 / I4) + p_max * gamma / lambda;
    dealii::Tensor<2, 3, ADNumber> S;
    for (unsigned i = 0; i < 3; ++i)
      for (unsigned j = 0; j < 3; ++j)
        S[i][j] = (i == j ? 2 * c10 + 2 * c01 * I1 : ADNumber(0.0)) - 2 * c01 * C[i][j] + fiber * a0[i] * a0[j];
    return S;
  }

  double TransverselyIsotropicMuscle::uniaxial_nominal_stress(const double l) const
  {
    return 2 * c10 * (l - 1 / (l * l)) + 2 * c01 * (1 - 1 / (l * l * l)) + b1 * (std::pow(l, d1 - 1) - 1 / l);
  }
} // namespace myocem::mechanics
