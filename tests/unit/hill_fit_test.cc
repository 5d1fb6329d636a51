// Hill's kappa fitted with the velocity or the force as the response
// (studies/hill_fit.h): both recover the kappa of points on Hill's curve,
// each finds the least-squares minimum of its own misfit (checked against a
// dense scan), and they part where the forces near vmax are small, as in
// the whole-muscle curves of Fig. 7 (doc/paper_comparison.md).
#include <myocem/studies/hill_fit.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

using namespace myocem::studies;

namespace
{
  double hill_force(const double x, const double kappa) { return (1 - x) / (1 + x / kappa); }

  double misfit(const std::vector<double> &x, const std::vector<double> &F, const double kappa,
                const HillResidual residual)
  {
    double sum = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      {
        const double r = residual == HillResidual::velocity ? x[i] - (1 - F[i]) / (1 + F[i] / kappa)
                                                            : F[i] - hill_force(x[i], kappa);
        sum += r * r;
      }
    return sum;
  }

  /// The minimizer by a dense scan of log kappa (1e-3 to 1e3, 2e5 steps),
  /// refined by a finer scan around the best point: independent of the
  /// golden-section search.
  double scanned_kappa(const std::vector<double> &x, const std::vector<double> &F, const HillResidual residual)
  {
    double best = 0, best_misfit = 1e300;
    for (int pass = 0; pass < 2; ++pass)
      {
        const double lo = pass == 0 ? std::log(1e-3) : std::log(best) - 1e-3;
        const double hi = pass == 0 ? std::log(1e3) : std::log(best) + 1e-3;
        for (int k = 0; k <= 200000; ++k)
          {
            const double kappa = std::exp(lo + (hi - lo) * k / 200000);
            const double m     = misfit(x, F, kappa, residual);
            if (m < best_misfit)
              best_misfit = m, best = kappa;
          }
      }
    return best;
  }

  const std::vector<double> shortening{0.1, 0.3, 0.5, 0.7, 0.9};
} // namespace

TEST(HillFit, BothResidualsRecoverTheKappaOfPointsOnHillsCurve)
{
  for (const double kappa : {0.05, 0.241, 1.0})
    {
      std::vector<double> F;
      for (const double x : shortening)
        F.push_back(hill_force(x, kappa));
      EXPECT_NEAR(fit_hill_kappa(shortening, F, HillResidual::velocity), kappa, 1e-9 * kappa);
      EXPECT_NEAR(fit_hill_kappa(shortening, F, HillResidual::force), kappa, 1e-9 * kappa);
    }
}

TEST(HillFit, EachFitMinimizesItsOwnMisfit)
{
  // Fig. 7's whole-muscle points as myocem's default run gives them.
  const std::vector<double> F{0.7882, 0.3709, 0.07561, 0.02317, 0.01375};
  for (const auto residual : {HillResidual::velocity, HillResidual::force})
    {
      const double fitted = fit_hill_kappa(shortening, F, residual);
      EXPECT_NEAR(fitted, scanned_kappa(shortening, F, residual), 1e-6 * fitted);
      EXPECT_LE(misfit(shortening, F, fitted, residual), misfit(shortening, F, 1.01 * fitted, residual));
      EXPECT_LE(misfit(shortening, F, fitted, residual), misfit(shortening, F, 0.99 * fitted, residual));
    }
}

TEST(HillFit, SmallForcesNearVmaxPullOnlyTheVelocityFitDown)
{
  // Hill's curve of kappa = 0.241 with the forces from 0.5 vmax on at 0.6
  // of it (0.098, 0.046, 0.013 instead of 0.163, 0.077, 0.021), as
  // myocem's whole-muscle curve falls faster there: with the velocity as
  // the response each such point reads as "far below vmax" on a curve of
  // kappa 0.241 and pulls kappa down; with the force as the response they
  // are misfits of a few hundredths. (The fits give 0.146 and 0.217.)
  std::vector<double> F;
  for (const double x : shortening)
    F.push_back(hill_force(x, 0.241) * (x >= 0.5 ? 0.6 : 1.0));
  const double by_velocity = fit_hill_kappa(shortening, F, HillResidual::velocity);
  const double by_force    = fit_hill_kappa(shortening, F, HillResidual::force);
  EXPECT_NEAR(by_force, 0.241, 0.03);
  EXPECT_LT(by_velocity, 0.75 * by_force);
}

TEST(HillFit, RefusesMismatchedOrEmptyPoints)
{
  EXPECT_THROW(fit_hill_kappa({}, {}, HillResidual::force), std::invalid_argument);
  EXPECT_THROW(fit_hill_kappa({0.1, 0.2}, {0.5}, HillResidual::velocity), std::invalid_argument);
}
