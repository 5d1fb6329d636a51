#ifndef MYOCEM_COUPLING_FIBER_TO_TISSUE_H
#define MYOCEM_COUPLING_FIBER_TO_TISSUE_H

#include <myocem/fibers/fiber_set.h>

#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>

#include <functional>

#include <vector>

namespace myocem::coupling
{
  /**
   * Homogenization of a fiber field (the active stress gamma) onto the 3D
   * quadrature points, independent of the 3D mesh: the value at a material
   * point X is
   *
   *   g(X) = sum_f w_f g_f(s_f(X)) / sum_f w_f,   w_f = 1 / (d_f^2 + eps^2),
   *
   * over the k fibers nearest to X, where s_f(X) is the point of fiber f
   * (in the reference configuration) closest to X, d_f its distance, and
   * g_f(s) the fiber's field interpolated linearly between its nodes. It
   * depends only on X and the fibers, so every quadrature point gets a
   * value however fine the mesh and wherever the fibers lie (on faces, in
   * cells without fiber points); inside a regular fiber grid with k = 4 it
   * is an inverse-distance interpolation between the four surrounding
   * fibers, outside it extends the outermost fibers' values.
   *
   * Built once from the reference geometry; apply() is a sparse product.
   * Node values are indexed globally: fiber after fiber, in the order given.
   */
  class FiberToTissue
  {
  public:
    FiberToTissue(const std::vector<fibers::Fiber> &fibers, const std::vector<dealii::Point<3>> &points,
                  unsigned n_nearest = 4, double eps_cm = 1e-4);

    /// Values at the points from values at all fiber nodes (global order).
    void apply(const std::vector<double> &node_values, std::vector<double> &point_values) const;

    std::size_t n_nodes() const { return total_nodes; }
    std::size_t n_points() const { return row_start.size() - 1; }

  private:
    std::vector<std::size_t> row_start;
    std::vector<std::size_t> columns;
    std::vector<double>      weights;
    std::size_t              total_nodes = 0;
  };
  /// a0(X): the unit tangent of the fiber segment nearest to X in the
  /// reference configuration (node order gives the sense), for the 3D
  /// material's fiber direction.
  std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)>
  nearest_fiber_direction(const std::vector<fibers::Fiber> &fibers);
} // namespace myocem::coupling

#endif
