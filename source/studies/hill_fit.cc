#include <myocem/studies/hill_fit.h>

#include <cmath>
#include <stdexcept>

namespace myocem::studies
{
  double fit_hill_kappa(const std::vector<double> &x, const std::vector<double> &F, const HillResidual residual)
  {
    if (x.empty() || x.size() != F.size())
      throw std::invalid_argument("fit_hill_kappa: needs as many forces as velocities, at least one");
    const auto misfit = [&](const double log_kappa) {
      const double kappa = std::exp(log_kappa);
      double       sum   = 0;
      for (std::size_t i = 0; i < x.size(); ++i)
        {
          const double r = residual == HillResidual::velocity ? x[i] - (1 - F[i]) / (1 + F[i] / kappa)
                                                              : F[i] - (1 - x[i]) / (1 + x[i] / kappa);
          sum += r * r;
        }
      return sum;
    };
    double       a = std::log(1e-3), b = std::log(1e3);
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    for (int i = 0; i < 200 && b - a > 1e-12; ++i)
      {
        const double c = b - g * (b - a), d = a + g * (b - a);
        if (misfit(c) < misfit(d))
          b = d;
        else
          a = c;
      }
    return std::exp(0.5 * (a + b));
  }
} // namespace myocem::studies
