// A user's material: incompressible neo-Hookean tissue with the paper's
// active stress along the fibers,
//   S = mu I + lambda_f^-1 Pmax gamma a0 x a0   (the solver adds -p J C^-1),
// registered as "neo hookean" with its parameters in `subsection neo hookean`.
#include <myocem/mechanics/material.h>

#include <deal.II/base/parameter_handler.h>

#include <cmath>

namespace example
{
  using myocem::mechanics::ADNumber;

  class NeoHookean : public myocem::mechanics::Material
  {
  public:
    static void declare_parameters(dealii::ParameterHandler &prm)
    {
      prm.declare_entry("Shear modulus", "7.254", dealii::Patterns::Double(0), "mu, kPa.");
      prm.declare_entry("Maximum active stress", "73", dealii::Patterns::Double(0), "Pmax, kPa.");
    }

    void parse_parameters(dealii::ParameterHandler &prm)
    {
      mu    = prm.get_double("Shear modulus");
      p_max = prm.get_double("Maximum active stress");
    }

    dealii::Tensor<2, 3, ADNumber> stress(const dealii::Tensor<2, 3, ADNumber> &C, const dealii::Tensor<1, 3> &a0,
                                          const ADNumber &gamma) const override
    {
      using std::sqrt;
      ADNumber I4 = 0;
      for (unsigned i = 0; i < 3; ++i)
        for (unsigned j = 0; j < 3; ++j)
          I4 += a0[i] * C[i][j] * a0[j];
      const ADNumber                 active = p_max * gamma / sqrt(I4);
      dealii::Tensor<2, 3, ADNumber> S;
      for (unsigned i = 0; i < 3; ++i)
        for (unsigned j = 0; j < 3; ++j)
          S[i][j] = (i == j ? ADNumber(mu) : ADNumber(0.0)) + active * a0[i] * a0[j];
      return S;
    }

    double reference_pressure() const override { return mu; }
    double shear_modulus() const override { return mu; }

  private:
    double mu = 7.254, p_max = 73;
  };

  MYOCEM_REGISTER_MATERIAL(NeoHookean, "neo hookean", "an example plugin: incompressible neo-Hookean with active stress")
} // namespace example
