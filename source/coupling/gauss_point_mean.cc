#include <myocem/coupling/gauss_point_mean.h>
#include <myocem/fibers/fiber_catalog.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/quadrature.h>
#include <deal.II/fe/mapping.h>
#include <deal.II/fe/mapping_q1.h>

#include <algorithm>
#include <limits>

namespace myocem::coupling
{
  namespace
  {
    /// Unit coordinates this close to a face count as on it.
    constexpr double on_face = 1e-9;

    /// Whether a node at unit coordinates @p xi of @p cell belongs to it:
    /// inside, on its faces xi_d = 0, and on its faces xi_d = 1 only where
    /// no other cell is across (the neighbour takes the node there, at its
    /// xi_d = 0).
    template <typename Cell>
    bool belongs_to(const Cell &cell, const dealii::Point<3> &xi)
    {
      for (unsigned d = 0; d < 3; ++d)
        {
          if (xi[d] < -on_face || xi[d] > 1 + on_face)
            return false;
          if (xi[d] >= 1 - on_face && !cell->face(2 * d + 1)->at_boundary())
            return false;
        }
      return true;
    }

    /// The quadrature point nearest to @p xi in unit coordinates, the first
    /// of equally near ones.
    unsigned nearest_quadrature_point(const dealii::Quadrature<3> &quadrature, const dealii::Point<3> &xi)
    {
      unsigned best          = 0;
      double   best_distance = std::numeric_limits<double>::max();
      for (unsigned q = 0; q < quadrature.size(); ++q)
        {
          const double d = xi.distance_square(quadrature.point(q));
          if (d < best_distance)
            {
              best          = q;
              best_distance = d;
            }
        }
      return best;
    }
  } // namespace

  std::unique_ptr<FiberToTissue> gauss_point_mean(const fibers::FiberCatalog       &catalog,
                                                  const mechanics::QuasiStaticSolver &solver)
  {
    const dealii::MappingQ1<3>   mapping;
    const auto                  &quadrature = solver.get_cell_quadrature();
    const std::size_t            n_q        = quadrature.size();
    std::vector<std::vector<std::pair<std::size_t, double>>> rows(solver.quadrature_points().size());
    std::size_t                  first_row      = 0; // of the current cell
    std::size_t                  geometry_bytes = 0;
    for (const auto &cell : solver.get_triangulation().active_cell_iterators())
      if (cell->is_locally_owned())
        {
          // The pieces of the fibers that pass through the cell's box.
          auto [lo, hi] = cell->bounding_box().get_boundary_points();
          const double margin = on_face * cell->diameter();
          for (unsigned d = 0; d < 3; ++d)
            {
              lo[d] -= margin;
              hi[d] += margin;
            }
          const dealii::BoundingBox<3> box(std::make_pair(lo, hi));
          const auto                   pieces = catalog.pieces(box);
          geometry_bytes                      = std::max(geometry_bytes, fibers::piece_bytes(pieces));
          for (const auto &piece : pieces)
            for (std::size_t i = 0; i < piece.nodes.size(); ++i)
              {
                const dealii::Point<3> x(piece.nodes[i][0], piece.nodes[i][1], piece.nodes[i][2]);
                if (!box.point_inside(x))
                  continue;
                dealii::Point<3> xi;
                try
                  {
                    xi = mapping.transform_real_to_unit_cell(cell, x);
                  }
                catch (const typename dealii::Mapping<3>::ExcTransformationFailed &)
                  {
                    continue; // far outside a distorted cell: not in it
                  }
                if (belongs_to(cell, xi))
                  rows[first_row + nearest_quadrature_point(quadrature, xi)].emplace_back(piece.first_global + i, 1.0);
              }
          first_row += n_q;
        }
    // The mean over each point's nodes, summed in the order of the global
    // node numbers whatever the order of the pieces.
    for (auto &row : rows)
      {
        std::sort(row.begin(), row.end());
        for (auto &entry : row)
          entry.second = 1.0 / row.size();
      }
    return FiberToTissue::from_rows(rows, catalog.n_nodes(), geometry_bytes);
  }
} // namespace myocem::coupling
