#include <myocem/mechanics/tendon_material.h>

#include <deal.II/base/parameter_handler.h>

#include <cmath>

namespace myocem::mechanics
{
  void TendonMaterial::declare_parameters(dealii::ParameterHandler &prm)
  {
    prm.declare_entry("Shear modulus", "50", dealii::Patterns::Double(0),
                      "G, kPa (G1 = G2 of Blemker et al. 2005): the isotropic neo-Hookean matrix.");
    prm.declare_entry("L1", "2700", dealii::Patterns::Double(0), "Scale of the exponential fiber stress, kPa.");
    prm.declare_entry("L2", "46.4", dealii::Patterns::Double(0), "Exponent of the fiber stress.");
    prm.declare_entry("Linear stretch", "1.03", dealii::Patterns::Double(1),
                      "lambda*: the fiber stress is linear in the stretch beyond it.");
  }

  void TendonMaterial::parse_parameters(dealii::ParameterHandler &prm)
  {
    shear       = prm.get_double("Shear modulus");
    L1          = prm.get_double("L1");
    L2          = prm.get_double("L2");
    lambda_star = prm.get_double("Linear stretch");
  }

  namespace
  {
    /// σ(λ) for any number type (λ > 1 branch choice on its value).
    template <typename Number>
    Number tendon_fiber_stress(const Number &lambda, const double lambda_value, const double L1, const double L2,
                               const double lambda_star)
    {
      using std::exp;
      if (lambda_value <= 1)
        return Number(0.0);
      if (lambda_value < lambda_star)
        return L1 * (exp(L2 * (lambda - 1.0)) - 1.0);
      const double at    = L1 * (std::exp(L2 * (lambda_star - 1)) - 1);
      const double slope = L1 * L2 * std::exp(L2 * (lambda_star - 1));
      return at + slope * (lambda - lambda_star);
    }
  } // namespace

  double TendonMaterial::fiber_stress(const double lambda) const
  {
    return tendon_fiber_stress(lambda, lambda, L1, L2, lambda_star);
  }

  template <typename Number>
  dealii::Tensor<2, 3, Number> TendonMaterial::stress_of(const dealii::Tensor<2, 3, Number> &C,
                                                         const dealii::Tensor<1, 3>         &a0) const
  {
    using std::sqrt;
    Number I4 = 0;
    for (unsigned i = 0; i < 3; ++i)
      for (unsigned j = 0; j < 3; ++j)
        I4 += a0[i] * C[i][j] * a0[j];
    const Number lambda = sqrt(I4);
    const Number fiber  = tendon_fiber_stress(lambda, value_of(lambda), L1, L2, lambda_star) / I4;
    dealii::Tensor<2, 3, Number> S;
    for (unsigned i = 0; i < 3; ++i)
      for (unsigned j = 0; j < 3; ++j)
        S[i][j] = (i == j ? Number(shear) : Number(0.0)) + fiber * a0[i] * a0[j];
    return S;
  }

  dealii::Tensor<2, 3, ADNumber> TendonMaterial::stress(const dealii::Tensor<2, 3, ADNumber> &C,
                                                        const dealii::Tensor<1, 3> &a0, const ADNumber &) const
  {
    return stress_of(C, a0);
  }

  dealii::Tensor<2, 3> TendonMaterial::stress_value(const dealii::Tensor<2, 3> &C, const dealii::Tensor<1, 3> &a0,
                                                    double) const
  {
    return stress_of(C, a0);
  }

  double TendonMaterial::uniaxial_nominal_stress(const double l) const
  {
    // Incompressible uniaxial stretch along a0: P11 = G (l - 1/l^2) + sigma(l)/l.
    return shear * (l - 1 / (l * l)) + fiber_stress(l) / l;
  }

  MYOCEM_REGISTER_MATERIAL(TendonMaterial, "tendon",
                           "passive tendon: neo-Hookean matrix and the exponential-linear fiber law of Blemker et "
                           "al. 2005 (G = 50 kPa, L1 = 2700 kPa, L2 = 46.4, lambda* = 1.03)")
} // namespace myocem::mechanics
