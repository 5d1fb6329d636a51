#ifndef MYOCEM_STUDIES_HILL_FIT_H
#define MYOCEM_STUDIES_HILL_FIT_H

// Hill's force-velocity relation (Heidlauf & Roehrle 2014, eq. 10),
//   v / vmax = (1 - F) / (1 + F / kappa),   F = force / isometric force,
// fitted to the shortening points of a force-velocity study. The paper
// fits kappa "in a least-squares sense" without saying in which variable;
// the two readings weigh the points very differently where F is small
// (doc/paper_comparison.md, "How kappa is fitted"), so the studies report
// both.

#include <vector>

namespace myocem::studies
{
  /// The variable whose squared misfits the fit sums.
  enum class HillResidual
  {
    /// x_i - (1 - F_i) / (1 + F_i / kappa): the velocity as the response,
    /// as in an isotonic experiment (the force clamped, the velocity
    /// measured).
    velocity,
    /// F_i - (1 - x_i) / (1 + x_i / kappa): the force as the response, as
    /// in the paper's studies (the velocity prescribed, the force computed).
    force
  };

  /// kappa minimizing the sum of squared @p residual misfits over the points
  /// (x_i = v / vmax in [0, 1], F_i), by golden-section search over log
  /// kappa in [1e-3, 1e3] (to a relative 1e-12). Throws std::invalid_argument
  /// if the vectors differ in length or are empty.
  double fit_hill_kappa(const std::vector<double> &x, const std::vector<double> &F, HillResidual residual);
} // namespace myocem::studies

#endif
