#include <myocem/base/input_error.h>
#include <myocem/mechanics/material_points.h>

#include <deal.II/base/mpi.h>
#include <deal.II/matrix_free/fe_point_evaluation.h>

#include <algorithm>
#include <sstream>

namespace myocem::mechanics
{
  using namespace dealii;

  MaterialPoints::MaterialPoints(const QuasiStaticSolver &s, const std::vector<Point<3>> &points)
    : solver(s)
    , cache(1e-8, /*enforce_unique_mapping=*/true)
    , n_points(points.size())
  {
    cache.reinit(points, solver.get_triangulation(), mapping);
    if (!cache.all_points_found())
      {
        // Name one missing point of this rank (the check is global).
        std::ostringstream message;
        message << "a material point lies outside the 3D body";
        const auto &ptr = cache.get_point_ptrs();
        for (std::size_t i = 0; i + 1 < ptr.size(); ++i)
          if (ptr[i + 1] == ptr[i])
            {
              message << ", e.g. (" << points[i] << ") cm";
              break;
            }
        throw RunError(message.str() + "; fibers and mesh must cover the same muscle");
      }
    // Who evaluates which point: every rank answers with its own number.
    const double        rank = Utilities::MPI::this_mpi_process(solver.get_triangulation().get_communicator());
    std::size_t         evaluated_here = 0;
    std::vector<double> evaluated_by, buffer;
    cache.evaluate_and_process<double>(evaluated_by, buffer,
                                       [&](const ArrayView<double> &values, const auto &cell_data) {
                                         evaluated_here = cell_data.reference_point_values.size();
                                         for (auto &v : values)
                                           v = rank;
                                       });
    const std::size_t own = std::count(evaluated_by.begin(), evaluated_by.end(), rank);
    n_for_others          = evaluated_here - own;
    n_elsewhere           = n_points - own;
  }

  std::vector<MaterialPoints::Kinematics> MaterialPoints::evaluate() const
  {
    // The 12 numbers u, Grad u of each point, evaluated where the cell lives.
    using Packed               = Tensor<1, 12>;
    const auto &dof_handler    = solver.get_dof_handler();
    const auto &vector         = solver.current_solution();
    const auto  evaluate_cells = [&](const ArrayView<Packed> &values, const auto &cell_data) {
      FEPointEvaluation<3, 3> evaluator(mapping, dof_handler.get_fe(), update_values | update_gradients, 0);
      std::vector<double>     dof_values(dof_handler.get_fe().n_dofs_per_cell());
      for (unsigned c = 0; c < cell_data.cells.size(); ++c)
        {
          const typename DoFHandler<3>::active_cell_iterator cell(&solver.get_triangulation(),
                                                                  cell_data.cells[c].first,
                                                                  cell_data.cells[c].second, &dof_handler);
          const unsigned begin = cell_data.reference_point_ptrs[c], end = cell_data.reference_point_ptrs[c + 1];
          const ArrayView<const Point<3>> unit_points(cell_data.reference_point_values.data() + begin, end - begin);
          cell->get_dof_values(vector, dof_values.begin(), dof_values.end());
          evaluator.reinit(cell, unit_points);
          evaluator.evaluate(dof_values, EvaluationFlags::values | EvaluationFlags::gradients);
          for (unsigned q = 0; q < unit_points.size(); ++q)
            {
              const auto u = evaluator.get_value(q);
              const auto g = evaluator.get_gradient(q);
              Packed     packed;
              for (unsigned a = 0; a < 3; ++a)
                {
                  packed[a] = u[a];
                  for (unsigned b = 0; b < 3; ++b)
                    packed[3 + 3 * a + b] = g[a][b];
                }
              values[begin + q] = packed;
            }
        }
    };
    std::vector<Packed> output, buffer;
    cache.evaluate_and_process<Packed>(output, buffer, evaluate_cells);
    AssertDimension(output.size(), n_points);
    std::vector<Kinematics> result(n_points);
    for (std::size_t i = 0; i < n_points; ++i)
      for (unsigned a = 0; a < 3; ++a)
        {
          result[i].u[a] = output[i][a];
          for (unsigned b = 0; b < 3; ++b)
            result[i].F[a][b] = (a == b ? 1.0 : 0.0) + output[i][3 + 3 * a + b];
        }
    return result;
  }
} // namespace myocem::mechanics
