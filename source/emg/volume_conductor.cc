#include <myocem/base/input_error.h>
#include <myocem/emg/volume_conductor.h>

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/fe/mapping_q1_eulerian.h>
#include <deal.II/numerics/rtree.h>
#include <deal.II/numerics/vector_tools_evaluate.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace myocem::emg
{
  namespace
  {
    /// Calls @p f(cell, vertex) once for each vertex of this rank's cells
    /// whose first degree of freedom in @p dofs this rank owns.
    template <typename F>
    void for_each_own_vertex(const dealii::DoFHandler<3> &dofs, F f)
    {
      const auto        owned = dofs.locally_owned_dofs();
      std::vector<bool> seen(owned.n_elements(), false);
      for (const auto &cell : dofs.active_cell_iterators())
        if (cell->is_locally_owned())
          for (const unsigned v : cell->vertex_indices())
            {
              const auto first = cell->vertex_dof_index(v, 0);
              if (!owned.is_element(first) || seen[owned.index_within_set(first)])
                continue;
              seen[owned.index_within_set(first)] = true;
              f(cell, v);
            }
    }

    /// Steps of at most @p h covering @p length in whole cells.
    std::vector<double> steps(const double length, const double h)
    {
      const unsigned n = std::max(1u, static_cast<unsigned>(std::ceil(length / h - 1e-9)));
      return std::vector<double>(n, length / n);
    }
  } // namespace

  void make_conductor_mesh(dealii::parallel::distributed::Triangulation<3> &tria, const std::array<double, 3> &box,
                           const double fat_cm, const double cell_cm)
  {
    std::vector<std::vector<double>> step_sizes(3);
    step_sizes[0] = steps(box[0], cell_cm);
    for (unsigned d = 1; d < 3; ++d)
      {
        const auto fat    = fat_cm > 0 ? steps(fat_cm, cell_cm) : std::vector<double>();
        const auto muscle = steps(box[d], cell_cm);
        step_sizes[d]     = fat;
        step_sizes[d].insert(step_sizes[d].end(), muscle.begin(), muscle.end());
        step_sizes[d].insert(step_sizes[d].end(), fat.begin(), fat.end());
      }
    dealii::GridGenerator::subdivided_hyper_rectangle(tria, step_sizes, dealii::Point<3>(0, -fat_cm, -fat_cm),
                                                      dealii::Point<3>(box[0], box[1] + fat_cm, box[2] + fat_cm));
    const double eps = 1e-9 * std::max({box[0], box[1], box[2]});
    for (const auto &cell : tria.active_cell_iterators())
      {
        const auto c      = cell->center();
        const bool inside = c[1] > 0 && c[1] < box[1] && c[2] > 0 && c[2] < box[2];
        cell->set_material_id(inside ? Material::muscle : Material::fat);
        for (const unsigned f : cell->face_indices())
          if (cell->face(f)->at_boundary())
            {
              const auto x = cell->face(f)->center();
              cell->face(f)->set_boundary_id(std::fabs(x[0]) < eps || std::fabs(x[0] - box[0]) < eps ? 0 : 1);
            }
      }
  }

  VolumeConductor::VolumeConductor(const dealii::parallel::distributed::Triangulation<3> &tria,
                                   const Conductivities &s, const dealii::Tensor<1, 3> &fiber_direction,
                                   const dealii::Point<3> &ground, const double relative_tolerance)
    : comm(tria.get_communicator())
    , sigma(s)
    , a0(fiber_direction / fiber_direction.norm())
    , tolerance(relative_tolerance)
    , fe(1)
    , dofs(tria)
    , vector_fe(dealii::FE_Q<3>(1), 3)
    , vector_dofs(tria)
  {
    dofs.distribute_dofs(fe);
    owned = dofs.locally_owned_dofs();
    dealii::DoFTools::extract_locally_relevant_dofs(dofs, relevant);

    // The grounded vertex: every rank that sees it constrains it.
    constraints.reinit(relevant);
    const double eps   = 1e-9 * (1 + ground.norm());
    bool         found = false;
    for (const auto &cell : dofs.active_cell_iterators())
      if (!cell->is_artificial())
        for (const unsigned v : cell->vertex_indices())
          if (cell->vertex(v).distance(ground) < eps)
            {
              const auto dof = cell->vertex_dof_index(v, 0);
              if (!constraints.is_constrained(dof))
                constraints.add_line(dof);
              found = true;
            }
    if (dealii::Utilities::MPI::max(int(found), comm) == 0)
      throw RunError("the grounded point of the volume conductor is not a vertex of its mesh");
    constraints.close();
    setup_system();
    assemble();
  }

  VolumeConductor::~VolumeConductor() = default;

  dealii::Tensor<2, 3> VolumeConductor::conductivity(const unsigned char material, const bool intracellular_only) const
  {
    const auto identity = dealii::unit_symmetric_tensor<3>();
    const auto aa       = dealii::outer_product(a0, a0);
    if (material == Material::fat)
      return intracellular_only ? dealii::Tensor<2, 3>() : dealii::Tensor<2, 3>(sigma.fat * identity);
    const double along  = sigma.intracellular_along + (intracellular_only ? 0 : sigma.extracellular_along);
    const double across = sigma.intracellular_across + (intracellular_only ? 0 : sigma.extracellular_across);
    return across * dealii::Tensor<2, 3>(identity) + (along - across) * aa;
  }

  void VolumeConductor::setup_system()
  {
    const unsigned                     rank = dealii::Utilities::MPI::this_mpi_process(comm);
    dealii::TrilinosWrappers::SparsityPattern pattern(owned, owned, relevant, comm);
    dealii::DoFTools::make_sparsity_pattern(dofs, pattern, constraints, true, rank);
    pattern.compress();
    system.reinit(pattern);
    intracellular.reinit(pattern);
    rhs.reinit(owned, comm);
    solution.reinit(owned, comm);
    ghosted.reinit(owned, relevant, comm);

    // This rank's own vertices, for a displacement of the mesh.
    vector_dofs.distribute_dofs(vector_fe);
    for_each_own_vertex(vector_dofs, [&](const auto &cell, const unsigned v) {
      vertices.push_back(cell->vertex(v));
      vertex_dofs.push_back({cell->vertex_dof_index(v, 0), cell->vertex_dof_index(v, 1), cell->vertex_dof_index(v, 2)});
    });
  }

  void VolumeConductor::deform(const std::vector<dealii::Tensor<1, 3>> &u)
  {
    dealii::IndexSet vector_relevant;
    dealii::DoFTools::extract_locally_relevant_dofs(vector_dofs, vector_relevant);
    dealii::TrilinosWrappers::MPI::Vector owned_u(vector_dofs.locally_owned_dofs(), comm);
    for (std::size_t i = 0; i < vertices.size(); ++i)
      for (unsigned d = 0; d < 3; ++d)
        owned_u[vertex_dofs[i][d]] = u[i][d];
    owned_u.compress(dealii::VectorOperation::insert);
    displacement.reinit(vector_dofs.locally_owned_dofs(), vector_relevant, comm);
    displacement = owned_u;
    system        = 0;
    intracellular = 0;
    assemble();
  }

  dealii::Point<3> VolumeConductor::current_position(const dealii::DoFHandler<3>::active_cell_iterator &cell,
                                                     const unsigned face, const unsigned vertex) const
  {
    dealii::Point<3> x = cell->face(face)->vertex(vertex);
    if (displacement.size() > 0)
      {
        const typename dealii::DoFHandler<3>::active_cell_iterator vcell(&dofs.get_triangulation(), cell->level(),
                                                                         cell->index(), &vector_dofs);
        for (unsigned d = 0; d < 3; ++d)
          x[d] += displacement[vcell->face(face)->vertex_dof_index(vertex, d)];
      }
    return x;
  }

  void VolumeConductor::assemble()
  {
    const dealii::QGauss<3> quadrature(2);
    const auto              flags = dealii::update_gradients | dealii::update_JxW_values;
    const dealii::MappingQ1<3> reference_mapping;
    std::unique_ptr<dealii::MappingQ1Eulerian<3, dealii::TrilinosWrappers::MPI::Vector>> moved;
    if (displacement.size() > 0)
      moved = std::make_unique<dealii::MappingQ1Eulerian<3, dealii::TrilinosWrappers::MPI::Vector>>(vector_dofs,
                                                                                                  displacement);
    dealii::FEValues<3> values(moved ? static_cast<const dealii::Mapping<3> &>(*moved) : reference_mapping, fe,
                               quadrature, flags);
    const unsigned             n = fe.n_dofs_per_cell();
    dealii::FullMatrix<double> total(n, n), inner(n, n);
    std::vector<dealii::types::global_dof_index> indices(n);
    for (const auto &cell : dofs.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          values.reinit(cell);
          const auto s_total = conductivity(cell->material_id(), false);
          const auto s_inner = conductivity(cell->material_id(), true);
          total              = 0;
          inner              = 0;
          for (unsigned q = 0; q < quadrature.size(); ++q)
            for (unsigned i = 0; i < n; ++i)
              {
                const auto gi = values.shape_grad(i, q) * values.JxW(q);
                for (unsigned j = 0; j < n; ++j)
                  {
                    const auto &gj = values.shape_grad(j, q);
                    total(i, j) += gi * (s_total * gj);
                    inner(i, j) += gi * (s_inner * gj);
                  }
              }
          cell->get_dof_indices(indices);
          constraints.distribute_local_to_global(total, indices, system);
          intracellular.add(indices, inner);
        }
    system.compress(dealii::VectorOperation::add);
    intracellular.compress(dealii::VectorOperation::add);

    // Anisotropic, but smooth coefficients: a plain smoothed-aggregation
    // AMG set up once serves every solve.
    dealii::TrilinosWrappers::PreconditionAMG::AdditionalData data;
    data.elliptic              = true;
    data.higher_order_elements = false;
    data.smoother_sweeps       = 2;
    data.aggregation_threshold = 0.02;
    amg.initialize(system, data);
  }

  std::unique_ptr<dealii::Utilities::MPI::RemotePointEvaluation<3>>
  VolumeConductor::locate(const std::vector<dealii::Point<3>> &points, const char *what) const
  {
    // Each point to one cell only (a node on a face between cells adds its
    // current once), found on whichever rank owns that cell.
    auto located = std::make_unique<dealii::Utilities::MPI::RemotePointEvaluation<3>>(1e-8, true);
    located->reinit(points, dofs.get_triangulation(), reference_mapping);
    std::size_t missing = points.size();
    for (std::size_t i = 0; i < points.size() && missing == points.size(); ++i)
      if (!located->point_found(i))
        missing = i;
    // Every rank throws, so that none waits in a collective call.
    const bool somewhere = dealii::Utilities::MPI::max(missing < points.size() ? 1 : 0, comm) > 0;
    if (missing < points.size())
      {
        std::ostringstream message;
        message << what << ' ' << missing << " at (" << points[missing] << ") cm lies outside the volume conductor";
        throw RunError(message.str());
      }
    if (somewhere)
      throw RunError(std::string("a ") + what + " of another rank lies outside the volume conductor");
    return located;
  }

  void VolumeConductor::set_line_sources(const std::vector<dealii::Point<3>> &points)
  {
    line_sources = locate(points, "source point");
  }

  std::vector<dealii::Point<3>> VolumeConductor::own_vertices() const
  {
    std::vector<dealii::Point<3>> points;
    for_each_own_vertex(dofs, [&](const auto &cell, const unsigned v) { points.push_back(cell->vertex(v)); });
    return points;
  }

  void VolumeConductor::set_bidomain_sources(const std::vector<std::size_t> &source)
  {
    nearest_source.clear();
    std::size_t i = 0;
    for_each_own_vertex(dofs, [&](const auto &cell, const unsigned v) {
      nearest_source.emplace_back(cell->vertex_dof_index(v, 0), source.at(i++));
    });
  }

  void VolumeConductor::set_probe_points(const std::vector<dealii::Point<3>> &points)
  {
    probes = locate(points, "electrode");
  }

  void VolumeConductor::solve_line_sources(const std::vector<double> &current_uA)
  {
    rhs              = 0;
    const unsigned n = fe.n_dofs_per_cell();
    dealii::Vector<double>                       local(n);
    std::vector<dealii::types::global_dof_index> indices(n);
    std::vector<double>                          buffer;
    // On the owner of each cell: the currents of the points in it, from
    // whichever rank's fibers they come.
    const auto add_currents = [&](const dealii::ArrayView<const double>                               &currents,
                                  const dealii::Utilities::MPI::RemotePointEvaluation<3>::CellData &cells) {
      for (unsigned c = 0; c < cells.cells.size(); ++c)
        {
          const dealii::DoFHandler<3>::active_cell_iterator cell(&dofs.get_triangulation(), cells.cells[c].first,
                                                                 cells.cells[c].second, &dofs);
          local = 0;
          for (unsigned q = cells.reference_point_ptrs[c]; q < cells.reference_point_ptrs[c + 1]; ++q)
            for (unsigned j = 0; j < n; ++j)
              local[j] += currents[q] * fe.shape_value(j, cells.reference_point_values[q]);
          cell->get_dof_indices(indices);
          constraints.distribute_local_to_global(local, indices, rhs);
        }
    };
    line_sources->process_and_evaluate<double>(current_uA, buffer, add_currents);
    rhs.compress(dealii::VectorOperation::add);
    solve();
  }

  void VolumeConductor::solve_bidomain(const std::vector<double> &vm_mV)
  {
    // Vm at each vertex: that of the nearest source point. sigma_i has no
    // part across the fibers, so only Vm along them matters, and each fiber
    // gives its Vm to the tube of tissue nearest to it: its share of the
    // cross-section, whatever the mesh's resolution against the fibers'.
    dealii::TrilinosWrappers::MPI::Vector vm(owned, comm);
    for (const auto &[dof, k] : nearest_source)
      vm[dof] = vm_mV[k];
    vm.compress(dealii::VectorOperation::insert);
    intracellular.vmult(rhs, vm);
    rhs *= -1.0;
    for (const auto &line : constraints.get_lines())
      if (owned.is_element(line.index))
        rhs[line.index] = 0;
    rhs.compress(dealii::VectorOperation::insert);
    solve();
  }

  void VolumeConductor::solve()
  {
    const double norm = rhs.l2_norm();
    iterations        = 0;
    if (norm == 0)
      solution = 0;
    else
      {
        // Starts from the last phi_e: consecutive outputs differ little.
        dealii::SolverControl                                 control(2000, tolerance * norm);
        dealii::SolverCG<dealii::TrilinosWrappers::MPI::Vector> cg(control);
        try
          {
            cg.solve(system, solution, rhs, amg);
          }
        catch (const std::exception &)
          {
            std::ostringstream message;
            message << "the extracellular potential did not converge in " << control.last_step()
                    << " CG iterations (residual " << control.last_value() << " against " << control.tolerance()
                    << ")";
            throw NumericalFailure(message.str());
          }
        iterations = control.last_step();
      }
    constraints.distribute(solution);
    ghosted = solution;
  }

  std::vector<double> VolumeConductor::probe_values() const
  {
    // Every rank asked for every electrode: phi_e at all of them on every rank.
    return dealii::VectorTools::point_values<1>(*probes, dofs, ghosted);
  }
} // namespace myocem::emg
