#include <myocem/base/input_error.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/function.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_renumbering.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/numerics/vector_tools.h>

#include <deal.II/numerics/data_out.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <ostream>

namespace myocem::mechanics
{
  using namespace dealii;

  namespace
  {

    const FEValuesExtractors::Vector displacement(0);
    const FEValuesExtractors::Scalar pressure(3);
    const Tensor<1, 3>               fiber_direction({1.0, 0.0, 0.0});

    // Boundary ids of the colorized box: 0 x = 0, 1 x = L, 2 y = 0, 3 y = W, 4 z = 0, 5 z = H.
    ComponentMask component(const unsigned c)
    {
      std::vector<bool> mask(4, false);
      mask[c] = true;
      return ComponentMask(mask);
    }
  } // namespace

  QuasiStaticSolver::QuasiStaticSolver(const Material &m, const Parameters &p)
    : material(m)
    , parameters(p)
    , fe(FE_Q<3>(2), 3, FE_Q<3>(1), 1)
    , dof_handler(triangulation)
  {
    setup();
  }

  void QuasiStaticSolver::setup()
  {
    GridGenerator::subdivided_hyper_rectangle(triangulation,
                                              {parameters.cells_x, parameters.cells_y, parameters.cells_z},
                                              Point<3>(0, 0, 0),
                                              Point<3>(parameters.length, parameters.width, parameters.height),
                                              /*colorize=*/true);
    dof_handler.distribute_dofs(fe);
    DoFRenumbering::component_wise(dof_handler);
    make_constraints(0);
    DynamicSparsityPattern dsp(dof_handler.n_dofs());
    DoFTools::make_sparsity_pattern(dof_handler, dsp, constraints, false);
    sparsity.copy_from(dsp);
    tangent.reinit(sparsity);
    solution.reinit(dof_handler.n_dofs());
    residual.reinit(dof_handler.n_dofs());
    update.reinit(dof_handler.n_dofs());
    unconstrained_residual.reinit(dof_handler.n_dofs());
    // Reference x of the dofs of u_x, for the predictor of each load step.
    std::vector<Point<3>> support(dof_handler.n_dofs());
    DoFTools::map_dofs_to_support_points(MappingQ1<3>(), dof_handler, support);
    const IndexSet axial = DoFTools::extract_dofs(dof_handler, component(0));
    x_of_axial_dofs.assign(dof_handler.n_dofs(), std::nan(""));
    for (const auto i : axial)
      x_of_axial_dofs[i] = support[i][0];
    // The stress-free reference state has p = p0, not 0.
    const IndexSet pressure_dofs = DoFTools::extract_dofs(dof_handler, component(3));
    for (const auto i : pressure_dofs)
      solution[i] = material.reference_pressure();
  }

  void QuasiStaticSolver::make_constraints(const double end_displacement)
  {
    // The solution takes the prescribed values; the Newton updates are
    // constrained to zero on the same dofs.
    std::map<types::global_dof_index, double> values;
    VectorTools::interpolate_boundary_values(dof_handler, 0, Functions::ZeroFunction<3>(4), values, component(0));
    VectorTools::interpolate_boundary_values(dof_handler, 1, Functions::ConstantFunction<3>(end_displacement, 4),
                                             values, component(0));
    if (parameters.clamped_ends)
      for (const unsigned face : {0u, 1u})
        for (const unsigned c : {1u, 2u})
          VectorTools::interpolate_boundary_values(dof_handler, face, Functions::ZeroFunction<3>(4), values,
                                                   component(c));
    else
      {
        VectorTools::interpolate_boundary_values(dof_handler, 2, Functions::ZeroFunction<3>(4), values, component(1));
        VectorTools::interpolate_boundary_values(dof_handler, 4, Functions::ZeroFunction<3>(4), values, component(2));
      }
    constraints.clear();
    for (const auto &[dof, value] : values)
      {
        constraints.add_line(dof);
        if (solution.size() == dof_handler.n_dofs())
          solution[dof] = value;
      }
    constraints.close();
  }

  void QuasiStaticSolver::assemble(const bool with_matrix)
  {
    std::unique_ptr<TimerOutput::Scope> scope;
    if (timer)
      scope = std::make_unique<TimerOutput::Scope>(*timer, with_matrix ? "assemble tangent" : "assemble residual");
    const QGauss<3>    quadrature(3);
    FEValues<3>        fe_values(fe, quadrature, update_values | update_gradients | update_JxW_values);
    const unsigned     n_dofs = fe.n_dofs_per_cell(), n_q = quadrature.size();
    FullMatrix<double> cell_matrix(n_dofs, n_dofs);
    Vector<double>     cell_residual(n_dofs);
    std::vector<types::global_dof_index> dof_indices(n_dofs);
    if (with_matrix)
      tangent = 0;
    residual               = 0;
    unconstrained_residual = 0;
    // Shape data by dof: its component, and the gradient (u) or value (p).
    std::vector<unsigned>     comp(n_dofs);
    std::vector<Tensor<1, 3>> grad(n_dofs);
    std::vector<double>       value(n_dofs);
    std::vector<Tensor<2, 3>> grad_u(n_q), B(n_dofs);
    std::vector<double>       p(n_q);
    for (unsigned i = 0; i < n_dofs; ++i)
      comp[i] = fe.system_to_component_index(i).first;
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        fe_values.reinit(cell);
        cell->get_dof_indices(dof_indices);
        fe_values[displacement].get_function_gradients(solution, grad_u);
        fe_values[pressure].get_function_values(solution, p);
        cell_residual = 0;
        cell_matrix   = 0;
        for (unsigned q = 0; q < n_q; ++q)
          {
            // P(F) = F (S(C) - p J C^-1) at the point, with dP/dF by automatic
            // differentiation over the nine components of F (the tangent is
            // then contracted with the shape gradients here, not differentiated
            // through all dofs of the cell).
            Tensor<2, 3, ADNumber> F;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                {
                  const double v = (a == b ? 1.0 : 0.0) + grad_u[q][a][b];
                  F[a][b]        = with_matrix ? ADNumber(9, 3 * a + b, v) : ADNumber(v);
                }
            const Tensor<2, 3, ADNumber> C    = transpose(F) * F;
            const ADNumber               J    = determinant(F);
            const ADNumber               pJ   = p[q] * J;
            const Tensor<2, 3, ADNumber> Cinv = invert(C);
            const Tensor<2, 3, ADNumber> S    = material.stress(C, fiber_direction, active) - pJ * Cinv;
            const Tensor<2, 3, ADNumber> P_ad = F * S;
            Tensor<2, 3>                 P, F_value;
            Tensor<4, 3>                 A; // dP_ab / dF_cd
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                {
                  P[a][b]       = P_ad[a][b].val();
                  F_value[a][b] = F[a][b].val();
                  if (with_matrix)
                    for (unsigned c = 0; c < 3; ++c)
                      for (unsigned d = 0; d < 3; ++d)
                        A[a][b][c][d] = P_ad[a][b].dx(3 * c + d);
                }
            const double       j      = J.val();
            const Tensor<2, 3> JFinvT = j * transpose(invert(F_value)); // d J / d F
            const double       dx     = fe_values.JxW(q);
            for (unsigned i = 0; i < n_dofs; ++i)
              if (comp[i] < 3)
                grad[i] = fe_values.shape_grad_component(i, q, comp[i]);
              else
                value[i] = fe_values.shape_value_component(i, q, 3);
            for (unsigned i = 0; i < n_dofs; ++i)
              cell_residual[i] += (comp[i] < 3 ? grad[i] * P[comp[i]] : -(j - 1.0) * value[i]) * dx;
            if (!with_matrix)
              continue;
            // B_j = A : grad(phi_j), for each displacement dof j.
            for (unsigned jd = 0; jd < n_dofs; ++jd)
              if (comp[jd] < 3)
                for (unsigned a = 0; a < 3; ++a)
                  for (unsigned b = 0; b < 3; ++b)
                    {
                      double sum = 0;
                      for (unsigned d = 0; d < 3; ++d)
                        sum += A[a][b][comp[jd]][d] * grad[jd][d];
                      B[jd][a][b] = sum;
                    }
            for (unsigned i = 0; i < n_dofs; ++i)
              for (unsigned jd = 0; jd < n_dofs; ++jd)
                {
                  double k = 0;
                  if (comp[i] < 3 && comp[jd] < 3)
                    k = grad[i] * B[jd][comp[i]];
                  else if (comp[i] < 3) // d R_u / d p = -J F^-T : grad(phi)
                    k = -(grad[i] * JFinvT[comp[i]]) * value[jd];
                  else if (comp[jd] < 3) // d R_p / d u = -(J F^-T : grad(phi)) phi_p
                    k = -(grad[jd] * JFinvT[comp[jd]]) * value[i];
                  cell_matrix(i, jd) += k * dx;
                }
          }
        for (unsigned i = 0; i < n_dofs; ++i)
          unconstrained_residual[dof_indices[i]] += cell_residual[i];
        if (with_matrix)
          constraints.distribute_local_to_global(cell_matrix, cell_residual, dof_indices, tangent, residual);
        else
          constraints.distribute_local_to_global(cell_residual, dof_indices, residual);
      }
  }

  double QuasiStaticSolver::residual_norm() const
  {
    return residual.l2_norm();
  }

  unsigned QuasiStaticSolver::solve_stretch(const double target, std::ostream *log)
  {
    // Predictor: the axial displacement grows linearly along the fibers, as
    // in a homogeneous stretch; Newton corrects the rest.
    for (std::size_t i = 0; i < x_of_axial_dofs.size(); ++i)
      if (!std::isnan(x_of_axial_dofs[i]))
        solution[i] += (target - lambda) * x_of_axial_dofs[i];
    lambda = target;
    make_constraints((target - 1.0) * parameters.length);
    assemble(false);
    const double r0 = residual_norm();
    double       r  = r0;
    if (log)
      *log << "    lambda = " << target << ": |R| = " << r;
    // The factorization is kept while it still reduces the residual by a
    // factor of 10 per iteration (a modified Newton step costs a solve, not a
    // factorization); otherwise the current tangent is factorized.
    SparseDirectUMFPACK direct;
    bool                factorized = false;
    double              reduction  = 1;
    for (unsigned it = 0; it < parameters.max_newton_iterations; ++it)
      {
        if (r <= parameters.newton_tolerance * std::max(r0, 1.0))
          {
            if (log)
              *log << "  (" << it << " Newton iterations)" << std::endl;
            return it;
          }
        if (!factorized || !parameters.reuse_factorization || reduction > 0.1)
          {
            assemble(true);
            std::unique_ptr<TimerOutput::Scope> scope;
            if (timer)
              scope = std::make_unique<TimerOutput::Scope>(*timer, "factorize");
            direct.initialize(tangent);
            factorized = true;
          }
        Vector<double> rhs(residual);
        rhs *= -1.0;
        {
          std::unique_ptr<TimerOutput::Scope> scope;
          if (timer)
            scope = std::make_unique<TimerOutput::Scope>(*timer, "solve");
          direct.vmult(update, rhs);
        }
        constraints.distribute(update);
        // Backtracking on |R|: full Newton steps near the solution.
        const Vector<double> start(solution);
        double               step = 1.0, trial = 0;
        for (unsigned k = 0; k < 10; ++k, step *= 0.5)
          {
            solution = start;
            solution.add(step, update);
            assemble(false);
            trial = residual_norm();
            if (std::isfinite(trial) && trial < (1 - 1e-4 * step) * r)
              break;
          }
        reduction = trial / r;
        r         = trial;
        if (log)
          *log << " " << r;
      }
    throw RunError("Newton did not converge at stretch " + std::to_string(target) + " (|R| = " +
                   std::to_string(r) + " after " + std::to_string(parameters.max_newton_iterations) +
                   " iterations)");
  }

  double QuasiStaticSolver::face_reaction(const unsigned boundary_id) const
  {
    double sum = 0;
    for (const auto i : DoFTools::extract_boundary_dofs(dof_handler, component(0), {types::boundary_id(boundary_id)}))
      sum += unconstrained_residual[i];
    return sum;
  }

  double QuasiStaticSolver::reaction_force() const
  {
    return face_reaction(1);
  }

  double QuasiStaticSolver::reaction_force_at_start() const
  {
    return face_reaction(0);
  }

  void QuasiStaticSolver::write_vtu(const std::string &filename) const
  {
    const QGauss<3>           quadrature(3);
    FEValues<3>               fe_values(fe, quadrature, update_gradients | update_values);
    std::vector<Tensor<2, 3>> grad_u(quadrature.size());
    std::vector<double>       p(quadrature.size());
    const unsigned            n_cells = triangulation.n_active_cells();
    Vector<double>            J(n_cells), fiber_stretch(n_cells), gamma(n_cells);
    std::vector<Vector<double>> cauchy(6, Vector<double>(n_cells));
    const unsigned             pairs[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        fe_values.reinit(cell);
        fe_values[displacement].get_function_gradients(solution, grad_u);
        fe_values[pressure].get_function_values(solution, p);
        const unsigned c = cell->active_cell_index();
        for (unsigned q = 0; q < quadrature.size(); ++q)
          {
            const Tensor<2, 3> F = unit_symmetric_tensor<3>() + grad_u[q];
            const double       j = determinant(F);
            Tensor<2, 3, ADNumber> C_ad;
            const Tensor<2, 3>     C = transpose(F) * F;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                C_ad[a][b] = C[a][b];
            const Tensor<2, 3, ADNumber> S_ad = material.stress(C_ad, fiber_direction, active);
            Tensor<2, 3>                 S;
            for (unsigned a = 0; a < 3; ++a)
              for (unsigned b = 0; b < 3; ++b)
                S[a][b] = Differentiation::AD::ADNumberTraits<ADNumber>::get_scalar_value(S_ad[a][b]);
            S -= p[q] * j * invert(C);
            const Tensor<2, 3> sigma = F * S * transpose(F) / j;
            J[c] += j / quadrature.size();
            fiber_stretch[c] += std::sqrt(fiber_direction * (C * fiber_direction)) / quadrature.size();
            for (unsigned k = 0; k < 6; ++k)
              cauchy[k][c] += sigma[pairs[k][0]][pairs[k][1]] / quadrature.size();
          }
        gamma[c] = active;
      }
    DataOut<3> out;
    out.attach_dof_handler(dof_handler);
    std::vector<std::string> names{"u", "u", "u", "p_kPa"};
    std::vector<DataComponentInterpretation::DataComponentInterpretation> kinds(
      3, DataComponentInterpretation::component_is_part_of_vector);
    kinds.push_back(DataComponentInterpretation::component_is_scalar);
    out.add_data_vector(solution, names, DataOut<3>::type_dof_data, kinds);
    out.add_data_vector(J, "J");
    out.add_data_vector(fiber_stretch, "fiber_stretch");
    out.add_data_vector(gamma, "gamma");
    const char *const labels[6] = {"cauchy_xx_kPa", "cauchy_yy_kPa", "cauchy_zz_kPa",
                                   "cauchy_xy_kPa", "cauchy_xz_kPa", "cauchy_yz_kPa"};
    for (unsigned k = 0; k < 6; ++k)
      out.add_data_vector(cauchy[k], labels[k]);
    out.build_patches(2);
    std::ofstream file(filename + ".tmp");
    out.write_vtu(file);
    file.close();
    std::filesystem::rename(filename + ".tmp", filename);
  }

  double QuasiStaticSolver::max_volume_change() const
  {
    const QGauss<3>          quadrature(3);
    FEValues<3>              fe_values(fe, quadrature, update_gradients);
    std::vector<Tensor<2, 3>> grad_u(quadrature.size());
    double                   worst = 0;
    for (const auto &cell : dof_handler.active_cell_iterators())
      {
        fe_values.reinit(cell);
        fe_values[displacement].get_function_gradients(solution, grad_u);
        for (const auto &g : grad_u)
          worst = std::max(worst, std::fabs(determinant(unit_symmetric_tensor<3>() + g) - 1.0));
      }
    return worst;
  }
} // namespace myocem::mechanics
