#ifndef MYOCEM_COUPLING_FIBER_TO_TISSUE_H
#define MYOCEM_COUPLING_FIBER_TO_TISSUE_H

#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/fiber_set.h>

#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>

#include <functional>
#include <memory>
#include <utility>
#include <vector>

namespace myocem::coupling
{
  /// How FiberToTissue finds the k nearest fibers of a point.
  enum class NearestFiberSearch
  {
    /// An R-tree of boxes around runs of fiber segments, nearest first:
    /// the fibers near the point alone are looked at.
    boxes,
    /// Every fiber for every point (for tests and benchmarks).
    exhaustive
  };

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
   * The nearest fibers of a point are found in an R-tree of boxes around
   * runs of fiber segments, so that the set-up costs about the same per
   * point however many fibers the muscle has.
   * Nodes are numbered globally, fiber after fiber in the order given; a
   * rank's points need only the few nodes of the fibers near them
   * (needed_nodes()), and apply() takes the values of those alone, so that
   * no rank holds a field over all nodes of the muscle (NodeExchange brings
   * them from their owners).
   */
  class FiberToTissue
  {
  public:
    /// Both searches give the same nearest fibers, ties for the k-th place
    /// included, and so the same rows up to the rounding of their sums.
    FiberToTissue(const std::vector<fibers::Fiber> &fibers, const std::vector<dealii::Point<3>> &points,
                  unsigned n_nearest = 4, double eps_cm = 1e-4,
                  NearestFiberSearch search = NearestFiberSearch::boxes);
    /// The same from pieces of fibers (their nodes numbered globally by
    /// FiberPiece::first_global, @p n_all_nodes in all): the k nearest
    /// among the fibers these pieces belong to.
    FiberToTissue(const std::vector<fibers::FiberPiece> &pieces, std::size_t n_all_nodes,
                  const std::vector<dealii::Point<3>> &points, unsigned n_nearest = 4, double eps_cm = 1e-4,
                  NearestFiberSearch search = NearestFiberSearch::boxes);
    /// The rows of all fibers of @p catalog from the pieces near @p points
    /// alone, cube by cube (cubes of 4 fiber spacings): the margin around a
    /// cube's points grows until every point's k-th nearest fiber lies
    /// within it, so that no farther fiber could be nearer. A rank needs
    /// only the fibers near its own points, one cube's at a time
    /// (setup_geometry_bytes(): the most a cube held).
    static std::unique_ptr<FiberToTissue> from_nearby_pieces(const fibers::FiberCatalog         &catalog,
                                                             const std::vector<dealii::Point<3>> &points,
                                                             unsigned n_nearest = 4, double eps_cm = 1e-4);

    /// Rows given as (global node, weight) per point (the Gauss point mean
    /// of gauss_point_mean() builds them), @p n_all_nodes nodes in all.
    static std::unique_ptr<FiberToTissue>
    from_rows(const std::vector<std::vector<std::pair<std::size_t, double>>> &rows, std::size_t n_all_nodes,
              std::size_t setup_geometry_bytes);

    /// Values at the points from the values at the needed nodes, in the
    /// order of needed_nodes().
    void apply(const std::vector<double> &needed_values, std::vector<double> &point_values) const;
    /// The same from values at all fiber nodes (global order): for tests
    /// and small problems.
    void apply_to_all_nodes(const std::vector<double> &node_values, std::vector<double> &point_values) const;

    /// The global numbers of the nodes that the points interpolate from, ascending.
    const std::vector<std::size_t> &needed_nodes() const { return nodes; }
    std::size_t                     n_nodes() const { return total_nodes; }
    std::size_t                     n_points() const { return row_start.size() - 1; }
    /// The points whose row is empty (their value is 0).
    std::size_t                     n_points_without_nodes() const;
    /// The global numbers of the nodes in point @p point's row, in the
    /// row's order (for tests).
    std::vector<std::size_t>        row_nodes(std::size_t point) const;
    /// The entries of all rows (with the Gauss point mean, where every node
    /// is in one row at most: the nodes that reach a point).
    std::size_t                     n_entries() const { return columns.size(); }
    std::size_t                     memory_consumption() const;
    /// The largest distance, over the points, to the farthest of their k
    /// nearest fibers (infinite where a point found fewer than k), cm.
    double farthest_nearest_fiber() const { return farthest; }
    /// Bytes of the fiber pieces it was built from, held during the set-up
    /// only (from_nearby_pieces(): the most one cube held).
    std::size_t setup_geometry_bytes() const { return geometry_bytes; }

  private:
    /// Columns from global node numbers to positions in the needed nodes.
    void renumber_columns();
    /// The matrix from rows of (global node, weight), renumbered.
    void set_rows(const std::vector<std::vector<std::pair<std::size_t, double>>> &rows);

    std::vector<std::size_t> row_start;
    std::vector<std::size_t> columns; ///< positions in nodes
    std::vector<double>      weights;
    std::vector<std::size_t> nodes;
    std::size_t              total_nodes = 0;
    double                   farthest    = 0;
    std::size_t              geometry_bytes = 0;
  };
  /// a0(X): the unit tangent of the fiber segment nearest to X in the
  /// reference configuration (node order gives the sense), for the 3D
  /// material's fiber direction.
  std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)>
  nearest_fiber_direction(const std::vector<fibers::Fiber> &fibers);
  /// The same from the fibers of @p catalog near each point: a few cubes of
  /// space at a time hold the pieces of the fibers near them (the points
  /// of a mesh come cell after cell), so that a rank looks only at the
  /// fibers near its own cells. Exact: a cube's margin grows until the
  /// nearest segment lies within it.
  /// If @p peak_bytes is given, it keeps the most bytes of fiber pieces
  /// the cubes held at once.
  std::function<dealii::Tensor<1, 3>(const dealii::Point<3> &)>
  nearest_fiber_direction(std::shared_ptr<const fibers::FiberCatalog> catalog,
                          std::shared_ptr<std::size_t>                peak_bytes = nullptr);
} // namespace myocem::coupling

#endif
